"""SET_POSITION_TARGET_LOCAL_NED as PX4 reads it: the type_mask picks position, velocity,
acceleration (FORCE: acceleration ignored) and yaw or yaw rate; another frame, or nothing to fly,
is ignored."""

from __future__ import annotations

import math
from collections.abc import Sequence

from panodock.harness.px4.dynamics import NAN, MotionSetpoint, Vec3

MAV_FRAME_LOCAL_NED = 1
TYPE_MASK_FORCE = 512
TYPE_MASK_YAW = 1024
TYPE_MASK_YAW_RATE = 2048


def _masked(values: Sequence[float], mask: int, first_bit: int) -> Vec3:
    out = []
    for i, v in enumerate(values):
        v = float(v)
        out.append(NAN if (mask & (first_bit << i)) or not math.isfinite(v) else v)
    return (out[0], out[1], out[2])


def offboard_setpoint(frame: int, type_mask: int, position: Sequence[float], velocity: Sequence[float], yaw: float,
                      acceleration: Sequence[float], yaw_rate: float) -> MotionSetpoint | None:
    """The setpoint a SET_POSITION_TARGET_LOCAL_NED asks for, or None (ignored)."""
    if frame != MAV_FRAME_LOCAL_NED:
        return None
    mask = int(type_mask)
    pos = _masked(position, mask, 1)
    vel = _masked(velocity, mask, 8)
    acc = _masked(acceleration, mask | (0x1C0 if mask & TYPE_MASK_FORCE else 0), 64)
    if all(v != v for v in pos + vel + acc):
        return None
    yaw_sp = NAN if (mask & TYPE_MASK_YAW) or not math.isfinite(yaw) else float(yaw)
    rate_sp = NAN if (mask & TYPE_MASK_YAW_RATE) or not math.isfinite(yaw_rate) else float(yaw_rate)
    return MotionSetpoint(pos, vel, acc, yaw_sp, rate_sp)
