"""The PX4 parameters the simulated vehicle knows: one declarative table, PX4 names and defaults.

Defaults are PX4's (multicopter). Ranges are the ones PX4 documents; a value outside its range
is refused (the vehicle answers PARAM_SET with the old value). The set is fixed while running
and listed in name order, which gives each parameter its ``param_index``.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from dataclasses import dataclass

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


PX4_PARAM_DEFS: tuple[Px4ParamDef, ...] = tuple(
    sorted(
        (
            _f("BAT_CRIT_THR", 0.07, 0.05, 0.25, "critical battery level (fraction)"),
            _f("BAT_EMERGEN_THR", 0.05, 0.03, 0.1, "emergency battery level (fraction)"),
            _f("BAT_LOW_THR", 0.15, 0.12, 0.5, "low battery level (fraction)"),
            _f("COM_DISARM_LAND", 2.0, -1.0, 20.0, "s after landing to auto-disarm (<= 0 off)"),
            _f("COM_DISARM_PRFLT", 10.0, -1.0, 20.0, "s after arming without take-off (<= 0 off)"),
            _i("COM_LOW_BAT_ACT", 0, 0, 3, "0 warn, 1 return, 2 land, 3 return then land"),
            _i("COM_OBL_RC_ACT", 0, 0, 5, "offboard loss: 0 pos, 1 alt, 2 stab, 3 RTL, 4 land, 5 hold"),
            _i("COM_RC_OVERRIDE", 1, 0, 3, "sticks take over: bit 0 in auto modes, bit 1 in offboard"),
            _f("COM_OF_LOSS_T", 1.0, 0.0, 60.0, "s without offboard setpoints = offboard lost"),
            _f("COM_SPOOLUP_TIME", 1.0, 0.0, 5.0, "s of motor spool-up after arming"),
            _f("LNDMC_XY_VEL_MAX", 1.5, 0.0, 10.0, "m/s horizontal speed below which landed"),
            _f("LNDMC_Z_VEL_MAX", 0.25, 0.0, 5.0, "m/s vertical speed below which landed"),
            _f("MIS_TAKEOFF_ALT", 2.5, 0.0, 80.0, "m take-off altitude above home"),
            _f("MPC_ACC_DOWN_MAX", 3.0, 2.0, 15.0, "m/s^2 max downward acceleration"),
            _f("MPC_ACC_HOR", 3.0, 2.0, 15.0, "m/s^2 max horizontal acceleration"),
            _f("MPC_ACC_UP_MAX", 4.0, 2.0, 15.0, "m/s^2 max upward acceleration"),
            _f("MPC_LAND_ALT1", 10.0, 0.0, 122.0, "m above which AUTO descends at full speed"),
            _f("MPC_LAND_ALT2", 5.0, 0.0, 122.0, "m below which AUTO descends at land speed"),
            _f("MPC_LAND_SPEED", 0.7, 0.2, 4.0, "m/s landing descent speed"),
            _f("MPC_TKO_RAMP_T", 3.0, 0.0, 5.0, "s take-off velocity ramp"),
            _f("MPC_TKO_SPEED", 1.5, 1.0, 5.0, "m/s AUTO take-off climb speed"),
            _f("MPC_XY_CRUISE", 5.0, 3.0, 20.0, "m/s horizontal speed in AUTO modes"),
            _f("MPC_XY_P", 0.95, 0.0, 2.0, "1/s horizontal position gain"),
            _f("MPC_XY_VEL_MAX", 12.0, 0.0, 20.0, "m/s max horizontal speed"),
            _f("MPC_XY_VEL_P_ACC", 1.8, 1.2, 5.0, "1/s horizontal velocity gain"),
            _f("MPC_YAWRAUTO_MAX", 45.0, 5.0, 360.0, "deg/s max yaw rate"),
            _f("MPC_Z_P", 1.0, 0.0, 1.5, "1/s vertical position gain"),
            _f("MPC_Z_VEL_MAX_DN", 1.5, 0.5, 4.0, "m/s max descent speed"),
            _f("MPC_Z_VEL_MAX_UP", 3.0, 0.5, 8.0, "m/s max climb speed"),
            _f("MPC_Z_VEL_P_ACC", 4.0, 2.0, 15.0, "1/s vertical velocity gain"),
            _i("NAV_RCL_ACT", 2, 0, 6, "RC loss: 1 hold, 2 return, 3 land (used when no RC)"),
            _i("RTL_CONE_ANG", 45, 0, 90, "deg half-angle of the return altitude cone (0 off)"),
            _f("RTL_DESCEND_ALT", 30.0, 2.0, 100.0, "m above home to descend to before landing"),
            _f("RTL_LAND_DELAY", 0.0, -1.0, 300.0, "s to hover before landing (-1 forever)"),
            _f("RTL_RETURN_ALT", 60.0, 0.0, 150.0, "m above home to return at"),
        ),
        key=lambda d: d.name,
    )
)

PX4_PARAM_INDEX: dict[str, int] = {d.name: i for i, d in enumerate(PX4_PARAM_DEFS)}


class Px4ParamSet:
    """The current values of :data:`PX4_PARAM_DEFS` (ints stay ints, floats are float32-rounded)."""

    def __init__(self, overrides: Mapping[str, float] | None = None) -> None:
        self._values: dict[str, float] = {d.name: _normalise(d, d.default) for d in PX4_PARAM_DEFS}
        self.version = 0
        for name, value in (overrides or {}).items():
            if not self.set(name, value):
                d = self.definition(name)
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
        """Set ``name``; False (value kept) when it is not finite, not whole for an int, or out of range."""
        d = self.definition(name)
        value = float(value)
        if not math.isfinite(value) or (d.is_int and value != round(value)):
            return False
        if not d.minimum <= value <= d.maximum:
            return False
        self._values[name] = _normalise(d, value)
        self.version += 1
        return True

    def as_dict(self) -> dict[str, float]:
        return dict(self._values)


def _normalise(d: Px4ParamDef, value: float) -> float:
    if d.is_int:
        return float(int(round(value)))
    return struct.unpack("<f", struct.pack("<f", value))[0]
