"""How parameter values travel in PARAM_VALUE / PARAM_SET, the way PX4 sends them.

PX4 uses MAV_PARAM_TYPE_REAL32 and MAV_PARAM_TYPE_INT32 only; an int32 travels bytewise in the
float field (its four bytes reinterpreted as an IEEE-754 float), not converted numerically.
"""

from __future__ import annotations

import struct

MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9
PARAM_ID_LEN = 16


def encode_value(value: float | int, param_type: int) -> float:
    """The float that carries ``value`` on the wire for ``param_type``."""
    if param_type == MAV_PARAM_TYPE_INT32:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    if param_type == MAV_PARAM_TYPE_REAL32:
        return float(value)
    raise ValueError(f"unsupported MAV_PARAM_TYPE {param_type} (PX4 uses 6 = INT32 and 9 = REAL32)")


def decode_value(wire: float, param_type: int) -> float | int:
    """The value that the wire float ``wire`` carries for ``param_type``."""
    if param_type == MAV_PARAM_TYPE_INT32:
        return struct.unpack("<i", struct.pack("<f", wire))[0]
    if param_type == MAV_PARAM_TYPE_REAL32:
        return struct.unpack("<f", struct.pack("<f", wire))[0]
    raise ValueError(f"unsupported MAV_PARAM_TYPE {param_type} (PX4 uses 6 = INT32 and 9 = REAL32)")


def decode_param_id(raw: str | bytes) -> str:
    """A parameter name from the 16-byte param_id field (not NUL-terminated when 16 long)."""
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", errors="replace")
    return raw.split("\x00", 1)[0][:PARAM_ID_LEN]
