"""The MAVLink messages a PX4 multicopter streams, built from a :class:`Px4Model`.

Each encoder takes a pymavlink ``MAVLink`` object (for its ``*_encode`` methods), the model and
the simulated time, and returns one message. :data:`DEFAULT_RATES_HZ` are the stream rates the
simulated vehicle starts with; SET_MESSAGE_INTERVAL changes them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from panodock.harness.px4 import modes as m
from panodock.harness.px4.model import Px4Model

MAV_TYPE_QUADROTOR = 2
MAV_AUTOPILOT_PX4 = 12
UINT16_MAX = 0xFFFF
INT16_MAX = 0x7FFF
FLIGHT_SW_VERSION = (1 << 24) | (16 << 16) | (0 << 8) | 255  # v1.16.0, official release

MSG_HEARTBEAT = 0
MSG_SYS_STATUS = 1
MSG_GPS_RAW_INT = 24
MSG_ATTITUDE = 30
MSG_LOCAL_POSITION_NED = 32
MSG_GLOBAL_POSITION_INT = 33
MSG_BATTERY_STATUS = 147
MSG_AUTOPILOT_VERSION = 148
MSG_ESTIMATOR_STATUS = 230
MSG_HOME_POSITION = 242
MSG_EXTENDED_SYS_STATE = 245

DEFAULT_RATES_HZ: dict[int, float] = {
    MSG_HEARTBEAT: 1.0,
    MSG_SYS_STATUS: 2.0,
    MSG_ATTITUDE: 30.0,
    MSG_LOCAL_POSITION_NED: 30.0,
    MSG_GLOBAL_POSITION_INT: 5.0,
    MSG_BATTERY_STATUS: 1.0,
    MSG_HOME_POSITION: 0.5,
    MSG_EXTENDED_SYS_STATE: 5.0,
    MSG_ESTIMATOR_STATUS: 2.0,
    MSG_GPS_RAW_INT: 2.0,
}

# MAV_SYS_STATUS_SENSOR: gyro, accel, mag, baro, GPS, angular rate, attitude, z/alt, xy position,
# motor outputs, AHRS, battery; RC only when one is connected; the pre-arm check bit is healthy once
# pre-arm passes (MAVSDK's is_armable reads it)
_SENSORS = 0x1 | 0x2 | 0x4 | 0x8 | 0x20 | 0x400 | 0x800 | 0x1000 | 0x4000 | 0x8000 | 0x200000 | 0x2000000
SENSOR_RC_RECEIVER = 0x10000
SENSOR_PREARM_CHECK = 0x10000000

# MAV_PROTOCOL_CAPABILITY: MISSION_FLOAT, PARAM_FLOAT, MISSION_INT, COMMAND_INT, PARAM_ENCODE_BYTEWISE,
# SET_POSITION_TARGET_LOCAL_NED, MAVLINK2
_CAPABILITIES = 0x1 | 0x2 | 0x4 | 0x8 | 0x10 | 0x80 | 0x2000


def heartbeat(mav: Any, model: Px4Model, now: float) -> Any:
    return mav.heartbeat_encode(
        MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, model.base_mode, model.custom_mode, model.system_status
    )


def sys_status(mav: Any, model: Px4Model, now: float) -> Any:
    bat = model.battery
    sensors = _SENSORS | (SENSOR_RC_RECEIVER if model.rc_present else 0) | SENSOR_PREARM_CHECK
    health = sensors & ~SENSOR_PREARM_CHECK if model.in_prearm(now) else sensors
    return mav.sys_status_encode(
        sensors, sensors, health, 250,
        int(bat.voltage * 1000.0), int(bat.current_a * 100.0), battery_percent(model),
        0, 0, 0, 0, 0, 0,
    )


def attitude(mav: Any, model: Px4Model, now: float) -> Any:
    roll, pitch, yaw = model.attitude
    return mav.attitude_encode(model.time_boot_ms(now), roll, pitch, yaw, 0.0, 0.0, model.yaw_rate)


def local_position_ned(mav: Any, model: Px4Model, now: float) -> Any:
    (x, y, z), (vx, vy, vz) = model.position_ned, model.velocity_ned
    return mav.local_position_ned_encode(model.time_boot_ms(now), x, y, z, vx, vy, vz)


def global_position_int(mav: Any, model: Px4Model, now: float) -> Any:
    pos, vel = model.position_ned, model.velocity_ned
    lat, lon, alt = model.local_to_global(pos)
    relative = model.home_ned[2] - pos[2]
    hdg = int(math.degrees(model.attitude[2]) % 360.0 * 100.0) % 36000
    return mav.global_position_int_encode(
        model.time_boot_ms(now), int(lat * 1e7), int(lon * 1e7), int(alt * 1000.0), int(relative * 1000.0),
        int(vel[0] * 100.0), int(vel[1] * 100.0), int(vel[2] * 100.0), hdg,
    )


def battery_percent(model: Px4Model) -> int:
    return int(round(model.battery_remaining * 100.0))


def battery_status(mav: Any, model: Px4Model, now: float) -> Any:
    bat = model.battery
    cells = [int(bat.cell_voltage * 1000.0)] * bat.cells + [UINT16_MAX] * (10 - bat.cells)
    return mav.battery_status_encode(
        0, 1, 1, INT16_MAX, cells, int(bat.current_a * 100.0), int(bat.consumed_mah), -1,
        battery_percent(model), int(bat.time_remaining_s), model.battery_charge_state,
    )


def home_position(mav: Any, model: Px4Model, now: float) -> Any:
    x, y, z = model.home_ned
    lat, lon, alt = model.local_to_global(model.home_ned)
    return mav.home_position_encode(
        int(lat * 1e7), int(lon * 1e7), int(alt * 1000.0), x, y, z, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0,
        model.time_boot_ms(now) * 1000,
    )


def extended_sys_state(mav: Any, model: Px4Model, now: float) -> Any:
    return mav.extended_sys_state_encode(0, model.landed_state)


def position_accuracy(model: Px4Model) -> tuple[float, float]:
    """(horizontal, vertical) accuracy in metres that EKF2 would report for the model's estimator
    (pos_horiz_accuracy / pos_vert_accuracy, GPS eph / epv): the stationary error scales."""
    est = model._est
    horizontal = float(est.horizontal_accuracy)
    vertical = getattr(est, "vertical_accuracy", None)
    if vertical is None:
        vertical = 0.0 if est._rng is None else float(est._noise.z_bias_std)
    return horizontal, float(vertical)


_ESTIMATOR_FLAGS = 0x1 | 0x2 | 0x4 | 0x8 | 0x10 | 0x20 | 0x100 | 0x200  # attitude, velocities, positions, pred pos


def estimator_status(mav: Any, model: Px4Model, now: float) -> Any:
    horizontal, vertical = position_accuracy(model)
    return mav.estimator_status_encode(model.time_boot_ms(now) * 1000, _ESTIMATOR_FLAGS, 0.1, 0.1, 0.1, 0.1, 0.0,
                                       0.0, horizontal, vertical)


def gps_raw_int(mav: Any, model: Px4Model, now: float) -> Any:
    horizontal, vertical = position_accuracy(model)
    lat, lon, alt = model.local_to_global(model.position_ned)
    vel = model.velocity_ned
    speed = int(math.hypot(vel[0], vel[1]) * 100.0)
    cog = int(math.degrees(math.atan2(vel[1], vel[0])) % 360.0 * 100.0) % 36000
    # eph / epv in cm (the older definition), h_acc / v_acc in mm; a 3-D fix (3) with 12 satellites
    return mav.gps_raw_int_encode(model.time_boot_ms(now) * 1000, 3, int(lat * 1e7), int(lon * 1e7),
                                  int(alt * 1000.0), min(int(horizontal * 100.0), UINT16_MAX - 1),
                                  min(int(vertical * 100.0), UINT16_MAX - 1), speed, cog, 12, 0,
                                  int(horizontal * 1000.0), int(vertical * 1000.0), 0, 0, 0)


def autopilot_version(mav: Any, model: Px4Model, now: float) -> Any:
    return mav.autopilot_version_encode(
        _CAPABILITIES, FLIGHT_SW_VERSION, FLIGHT_SW_VERSION, 0, 0,
        [0] * 8, [0] * 8, [0] * 8, 0, 0, 1,
    )


ENCODERS: dict[int, Callable[[Any, Px4Model, float], Any]] = {
    MSG_HEARTBEAT: heartbeat,
    MSG_SYS_STATUS: sys_status,
    MSG_ATTITUDE: attitude,
    MSG_LOCAL_POSITION_NED: local_position_ned,
    MSG_GLOBAL_POSITION_INT: global_position_int,
    MSG_BATTERY_STATUS: battery_status,
    MSG_AUTOPILOT_VERSION: autopilot_version,
    MSG_HOME_POSITION: home_position,
    MSG_EXTENDED_SYS_STATE: extended_sys_state,
    MSG_ESTIMATOR_STATUS: estimator_status,
    MSG_GPS_RAW_INT: gps_raw_int,
}


def statustext(mav: Any, text: m.StatusText) -> Any:
    return mav.statustext_encode(text.severity, text.text[:50].encode("ascii", errors="replace"))
