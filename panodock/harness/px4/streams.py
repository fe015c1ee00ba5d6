"""The stream profiles of PX4's links and every message the simulated PX4 can send by id.

Rates (Hz) measured on PX4 SITL (SIH, main of 2026-03): the API link runs PX4's Onboard profile,
the GCS link its Normal profile. FLIGHT_INFORMATION, AUTOPILOT_VERSION and PROTOCOL_VERSION are
sent on request only; GPS_GLOBAL_ORIGIN when it is new to the link; RC_CHANNELS only with an RC.
"""

from __future__ import annotations

from panodock.harness.px4 import telemetry as tm
from panodock.harness.px4 import telemetry_extra as tx

ENCODERS = {**tm.ENCODERS, **tx.ENCODERS}
REQUEST_ONLY = frozenset({tm.MSG_AUTOPILOT_VERSION, tx.MSG_FLIGHT_INFORMATION, tx.MSG_PROTOCOL_VERSION})

ONBOARD_RATES_HZ: dict[int, float] = {
    tm.MSG_HEARTBEAT: 1.0,
    tm.MSG_SYS_STATUS: 5.0,
    tx.MSG_SYSTEM_TIME: 1.0,
    tx.MSG_GPS_RAW_INT: 8.0,
    tm.MSG_ATTITUDE: 100.0,
    tx.MSG_ATTITUDE_QUATERNION: 50.0,
    tm.MSG_LOCAL_POSITION_NED: 30.0,
    tm.MSG_GLOBAL_POSITION_INT: 50.0,
    tx.MSG_MISSION_CURRENT: 1.0,
    tx.MSG_GPS_GLOBAL_ORIGIN: 1.0,
    tx.MSG_VFR_HUD: 10.0,
    tx.MSG_ALTITUDE: 10.0,
    tm.MSG_BATTERY_STATUS: 0.5,
    tx.MSG_ESTIMATOR_STATUS: 1.0,
    tm.MSG_HOME_POSITION: 0.5,
    tm.MSG_EXTENDED_SYS_STATE: 5.0,
}

GCS_RATES_HZ: dict[int, float] = {
    tm.MSG_HEARTBEAT: 1.0,
    tm.MSG_SYS_STATUS: 1.0,
    tx.MSG_GPS_RAW_INT: 5.0,
    tm.MSG_ATTITUDE: 50.0,
    tx.MSG_ATTITUDE_QUATERNION: 50.0,
    tm.MSG_LOCAL_POSITION_NED: 50.0,
    tm.MSG_GLOBAL_POSITION_INT: 50.0,
    tx.MSG_MISSION_CURRENT: 1.0,
    tx.MSG_GPS_GLOBAL_ORIGIN: 1.0,
    tx.MSG_RC_CHANNELS: 5.0,
    tx.MSG_VFR_HUD: 4.0,
    tx.MSG_ALTITUDE: 1.0,
    tm.MSG_BATTERY_STATUS: 0.5,
    tx.MSG_ESTIMATOR_STATUS: 0.5,
    tm.MSG_HOME_POSITION: 0.5,
    tm.MSG_EXTENDED_SYS_STATE: 1.0,
}
