"""The PX4 parameters the simulated vehicle serves: all 888 of a fresh PX4 SITL (SIH) vehicle.

The table (``px4_sitl_params.json``, written by :mod:`panodock.harness.px4.make_param_table` from a
real instance and PX4's metadata) gives names, types, the live defaults the SIH airframe leaves
(e.g. COM_LOW_BAT_ACT 3, RTL_RETURN_ALT 30) and documented ranges. The :data:`MODELLED` ones drive
the simulated vehicle. As PX4 does, a value outside the documented range is stored (PX4 does not
range-check PARAM_SET); only :class:`Px4ParamSet` overrides given at construction are checked.
The set is fixed while running and listed in name order, PX4's ``param_index`` order.
"""

from __future__ import annotations

import json
import math
import struct
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from panodock.params.wire import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32


@dataclass(frozen=True)
class Px4ParamDef:
    """One PX4 parameter: name (at most 16 characters), MAVLink type, default, range, meaning."""

    name: str
    param_type: int
    default: float
    minimum: float
    maximum: float
    description: str

    @property
    def is_int(self) -> bool:
        return self.param_type == MAV_PARAM_TYPE_INT32


def _f(name: str, default: float, lo: float, hi: float, text: str) -> Px4ParamDef:
    return Px4ParamDef(name, MAV_PARAM_TYPE_REAL32, default, lo, hi, text)


def _i(name: str, default: int, lo: int, hi: int, text: str) -> Px4ParamDef:
    return Px4ParamDef(name, MAV_PARAM_TYPE_INT32, float(default), float(lo), float(hi), text)


TABLE = Path(__file__).with_name("px4_sitl_params.json")  # written by make_param_table.py

# What the simulated vehicle models (drives behaviour); the rest are served and stored only.
MODELLED = frozenset({
    "BAT_CRIT_THR", "BAT_EMERGEN_THR", "BAT_LOW_THR", "COM_DISARM_LAND", "COM_DISARM_PRFLT", "COM_FAIL_ACT_T", "COM_LOW_BAT_ACT",
    "COM_OBL_RC_ACT", "COM_OF_LOSS_T", "COM_RC_OVERRIDE", "COM_SPOOLUP_TIME", "LNDMC_XY_VEL_MAX", "LNDMC_Z_VEL_MAX",
    "MIS_TAKEOFF_ALT", "MPC_ACC_DOWN_MAX", "MPC_ACC_HOR", "MPC_ACC_UP_MAX", "MPC_LAND_ALT1", "MPC_LAND_ALT2",
    "MPC_LAND_SPEED", "MPC_TKO_RAMP_T", "MPC_TKO_SPEED", "MPC_XY_CRUISE", "MPC_XY_P", "MPC_XY_VEL_MAX",
    "MPC_XY_VEL_P_ACC", "MPC_YAWRAUTO_MAX", "MPC_Z_P", "MPC_Z_VEL_MAX_DN", "MPC_Z_VEL_MAX_UP", "MPC_Z_VEL_P_ACC",
    "NAV_RCL_ACT", "RTL_CONE_ANG", "RTL_DESCEND_ALT", "RTL_LAND_DELAY", "RTL_RETURN_ALT",
})


def _load_table(path: Path = TABLE) -> tuple[Px4ParamDef, ...]:
    rows = json.loads(path.read_text())["parameters"]
    defs = []
    for r in rows:
        kind = MAV_PARAM_TYPE_INT32 if r["type"] == "Int32" else MAV_PARAM_TYPE_REAL32
        lo = -math.inf if r.get("min") is None else float(r["min"])
        hi = math.inf if r.get("max") is None else float(r["max"])
        defs.append(Px4ParamDef(r["name"], kind, float(r["value"]), lo, hi, r.get("description", "")))
    return tuple(sorted(defs, key=lambda d: d.name))  # PX4's param_index order: by name


PX4_PARAM_DEFS: tuple[Px4ParamDef, ...] = _load_table()
missing = MODELLED - {d.name for d in PX4_PARAM_DEFS}
if missing:  # pragma: no cover - the table and the model must agree
    raise RuntimeError(f"{TABLE.name} lacks modelled parameters {sorted(missing)}")

PX4_PARAM_INDEX: dict[str, int] = {d.name: i for i, d in enumerate(PX4_PARAM_DEFS)}


class Px4ParamSet:
    """The current values of :data:`PX4_PARAM_DEFS` (ints stay ints, floats are float32-rounded)."""

    def __init__(self, overrides: Mapping[str, float] | None = None) -> None:
        self._values: dict[str, float] = {d.name: _normalise(d, d.default) for d in PX4_PARAM_DEFS}
        self.version = 0
        for name, value in (overrides or {}).items():
            d = self.definition(name)
            if not (d.minimum <= float(value) <= d.maximum) or not self.set(name, value):
                raise ValueError(
                    f"PX4 parameter {name}={value!r} is outside [{d.minimum:g}, {d.maximum:g}]"
                )

    @staticmethod
    def definition(name: str) -> Px4ParamDef:
        """The definition of ``name``; ValueError for a name the vehicle does not have."""
        try:
            return PX4_PARAM_DEFS[PX4_PARAM_INDEX[name]]
        except KeyError:
            raise ValueError(f"unknown PX4 parameter {name!r}") from None

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def get(self, name: str) -> float:
        """The value of ``name`` (ValueError when unknown)."""
        self.definition(name)
        return self._values[name]

    def set(self, name: str, value: float) -> bool:
        """Set ``name``; False (value kept) when it is not finite or not whole for an int.

        Out-of-range values are stored, as PX4 stores them.
        """
        d = self.definition(name)
        value = float(value)
        if not math.isfinite(value) or (d.is_int and value != round(value)):
            return False
        self._values[name] = _normalise(d, value)
        self.version += 1
        return True

    def as_dict(self) -> dict[str, float]:
        return dict(self._values)

    def hash_check(self) -> int:
        """The value of PX4's ``_HASH_CHECK`` pseudo-parameter: a CRC32 over names and values, so a
        ground station can tell whether its cached parameter list is still current."""
        crc = 0
        for d in PX4_PARAM_DEFS:
            crc = zlib.crc32(d.name.encode("ascii"), crc)
            value = self._values[d.name]
            packed = struct.pack("<i", int(value)) if d.is_int else struct.pack("<f", value)
            crc = zlib.crc32(packed, crc)
        return crc


def _normalise(d: Px4ParamDef, value: float) -> float:
    if d.is_int:
        return float(int(round(value)))
    return struct.unpack("<f", struct.pack("<f", value))[0]
