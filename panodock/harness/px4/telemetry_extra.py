"""More of the messages PX4 streams by default (GPS, HUD, altitude, quaternion, origin, time,
mission, flight information, estimator status, RC) and PROTOCOL_VERSION.

Same encoder signature as :mod:`panodock.harness.px4.telemetry` (``mav``, model, simulated time);
an encoder may answer None: nothing to send (RC_CHANNELS without an RC, as PX4).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from panodock.harness.px4 import modes as m
from panodock.harness.px4.mission_protocol import mission_current
from panodock.harness.px4.model import Px4Model

MSG_SYSTEM_TIME = 2
MSG_GPS_RAW_INT = 24
MSG_ATTITUDE_QUATERNION = 31
MSG_MISSION_CURRENT = 42
MSG_GPS_GLOBAL_ORIGIN = 49
MSG_RC_CHANNELS = 65
MSG_VFR_HUD = 74
MSG_ALTITUDE = 141
MSG_ESTIMATOR_STATUS = 230
MSG_FLIGHT_INFORMATION = 264
MSG_PROTOCOL_VERSION = 300
GPS_FIX_3D = 3
GPS_SATELLITES = 16
# ESTIMATOR_STATUS flags PX4 sets with a good GPS: attitude, velocity horiz/vert, position horiz
# relative/absolute, vertical absolute, predicted horizontal relative/absolute
ESTIMATOR_FLAGS = 0x1 | 0x2 | 0x4 | 0x8 | 0x10 | 0x20 | 0x100 | 0x200
RC_CENTER_US = 1500


class MAVLinkProtocolVersionMessage(mavlink2.MAVLink_message):
    """PROTOCOL_VERSION (300), which this pymavlink's common.xml lacks (CRC extra 217)."""

    id = MSG_PROTOCOL_VERSION
    msgname = "PROTOCOL_VERSION"
    fieldnames = ["version", "min_version", "max_version", "spec_version_hash", "library_version_hash"]
    ordered_fieldnames = fieldnames
    fieldtypes = ["uint16_t", "uint16_t", "uint16_t", "uint8_t", "uint8_t"]
    fielddisplays_by_name: dict[str, str] = {}
    fieldenums_by_name: dict[str, str] = {}
    fieldunits_by_name: dict[str, str] = {}
    native_format = bytearray(b"<HHHBB")
    orders = [0, 1, 2, 3, 4]
    lengths = [1, 1, 1, 8, 8]
    array_lengths = [0, 0, 0, 8, 8]
    crc_extra = 217
    unpacker = struct.Struct("<HHH8B8B")
    instance_field = None
    instance_offset = -1

    def __init__(self, version: int, min_version: int, max_version: int, spec_version_hash: bytes,
                 library_version_hash: bytes) -> None:
        mavlink2.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field, self._instance_offset = None, -1
        self.version, self.min_version, self.max_version = version, min_version, max_version
        self.spec_version_hash, self.library_version_hash = spec_version_hash, library_version_hash

    def pack(self, mav: Any, force_mavlink1: bool = False) -> bytes:
        payload = self.unpacker.pack(self.version, self.min_version, self.max_version,
                                     *bytes(self.spec_version_hash), *bytes(self.library_version_hash))
        return self._pack(mav, self.crc_extra, payload, force_mavlink1=force_mavlink1)


mavlink2.mavlink_map.setdefault(MSG_PROTOCOL_VERSION, MAVLinkProtocolVersionMessage)


def protocol_version(mav: Any, model: Px4Model, now: float) -> Any:
    return MAVLinkProtocolVersionMessage(200, 100, 200, bytes(8), bytes(8))


def _unix_usec(model: Px4Model, now: float) -> int:
    return int((model.unix_boot_time + model.time_boot_ms(now) / 1000.0) * 1e6)


def system_time(mav: Any, model: Px4Model, now: float) -> Any:
    return mav.system_time_encode(_unix_usec(model, now), model.time_boot_ms(now))


def gps_raw_int(mav: Any, model: Px4Model, now: float) -> Any:
    pos, vel = model.true_position_ned, model.true_velocity_ned
    lat, lon, alt = model.local_to_global(pos)
    speed = math.hypot(vel[0], vel[1])
    cog = int(math.degrees(math.atan2(vel[1], vel[0])) % 360.0 * 100.0) % 36000 if speed > 0.1 else 0xFFFF
    return mav.gps_raw_int_encode(
        _unix_usec(model, now), GPS_FIX_3D, int(lat * 1e7), int(lon * 1e7), int(alt * 1000.0), 70, 100,
        int(speed * 100.0), cog, GPS_SATELLITES, int(alt * 1000.0), 500, 800, 200, 0, 0,
    )


def vfr_hud(mav: Any, model: Px4Model, now: float) -> Any:
    pos, vel = model.position_ned, model.velocity_ned
    speed = math.hypot(vel[0], vel[1])
    heading = int(math.degrees(model.attitude[2]) % 360.0)
    throttle = int(round(model.throttle * 100.0))
    return mav.vfr_hud_encode(speed, speed, heading, throttle, model.local_to_global(pos)[2], -vel[2])


def altitude(mav: Any, model: Px4Model, now: float) -> Any:
    z = model.position_ned[2]
    amsl = model.local_to_global(model.position_ned)[2]
    clearance = -model.position_ned[2] if model.range_valid else math.nan  # PX4: dist_bottom if valid
    terrain = amsl - clearance if model.range_valid else math.nan
    return mav.altitude_encode(int(now * 1e6), amsl, amsl, -z, model.home_ned[2] - z, terrain, clearance)


def attitude_quaternion(mav: Any, model: Px4Model, now: float) -> Any:
    roll, pitch, yaw = model.attitude
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    q = (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
         cr * cp * sy - sr * sp * cy)
    return mav.attitude_quaternion_encode(model.time_boot_ms(now), *q, 0.0, 0.0, model.yaw_rate, [0.0] * 4)


def gps_global_origin(mav: Any, model: Px4Model, now: float) -> Any:
    lat, lon, alt = model.home_global
    return mav.gps_global_origin_encode(int(lat * 1e7), int(lon * 1e7), int(alt * 1000.0), _unix_usec(model, now))


def mission_current_stream(mav: Any, model: Px4Model, now: float) -> Any:
    return mission_current(mav, model.mission, model.mode == m.AUTO_MISSION)


def flight_information(mav: Any, model: Px4Model, now: float) -> Any:
    def utc(t: float | None) -> int:
        return 0 if t is None else int((model.unix_boot_time + t - model.boot_time) * 1e6)

    return mav.flight_information_encode(model.time_boot_ms(now), utc(model.armed_at), utc(model.takeoff_at),
                                         model.flight_uuid, 0)


def estimator_status(mav: Any, model: Px4Model, now: float) -> Any:
    return mav.estimator_status_encode(int(now * 1e6), ESTIMATOR_FLAGS, 0.02, 0.03, 0.05, 0.01, 0.0, 0.0, 0.5, 0.8)


def rc_channels(mav: Any, model: Px4Model, now: float) -> Any:
    if not model.rc_present:
        return None
    chans = [RC_CENTER_US] * 4 + [1000] * 12 + [0, 0]
    return mav.rc_channels_encode(model.time_boot_ms(now), 16, *chans, 254)


ENCODERS: dict[int, Callable[[Any, Px4Model, float], Any]] = {
    MSG_SYSTEM_TIME: system_time,
    MSG_GPS_RAW_INT: gps_raw_int,
    MSG_ATTITUDE_QUATERNION: attitude_quaternion,
    MSG_MISSION_CURRENT: mission_current_stream,
    MSG_GPS_GLOBAL_ORIGIN: gps_global_origin,
    MSG_RC_CHANNELS: rc_channels,
    MSG_VFR_HUD: vfr_hud,
    MSG_ALTITUDE: altitude,
    MSG_ESTIMATOR_STATUS: estimator_status,
    MSG_FLIGHT_INFORMATION: flight_information,
    MSG_PROTOCOL_VERSION: protocol_version,
}
