"""PX4 flight modes, MAVLink result codes and the small enums the simulated PX4 reports.

The mode, landed-state and battery numbers are defined once in :mod:`panodock.px4` (the air unit
speaks them too) and re-exported here; the rest are MAVLink's (``common.xml``).
"""

from __future__ import annotations

from dataclasses import dataclass

from panodock.px4 import *  # noqa: F401,F403  (the mode, landed and battery numbers)
from panodock.px4 import (FORCE_DISARM_MAGIC, MAIN_ACRO, MAIN_ALTCTL, MAIN_AUTO, MAIN_MANUAL, MAIN_OFFBOARD, MAIN_POSCTL,
                          MAIN_STABILIZED, SUB_AUTO_LAND, SUB_AUTO_LOITER, SUB_AUTO_MISSION,
                          SUB_AUTO_PRECLAND, SUB_AUTO_RTL, SUB_AUTO_TAKEOFF, custom_mode)

# MAV_RESULT
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_TEMPORARILY_REJECTED = 1
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3
MAV_RESULT_FAILED = 4
MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME = 9

# MAV_SEVERITY
SEVERITY_EMERGENCY = 0
SEVERITY_ALERT = 1
SEVERITY_CRITICAL = 2
SEVERITY_ERROR = 3
SEVERITY_WARNING = 4
SEVERITY_NOTICE = 5
SEVERITY_INFO = 6

# MAV_STATE
MAV_STATE_STANDBY = 3
MAV_STATE_ACTIVE = 4
MAV_STATE_CRITICAL = 5

# MAV_MODE_FLAG
MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MODE_FLAG_AUTO_ENABLED = 4
MODE_FLAG_GUIDED_ENABLED = 8
MODE_FLAG_STABILIZE_ENABLED = 16
MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MODE_FLAG_SAFETY_ARMED = 128

# MAV_CMD (the ones the vehicle answers)
CMD_NAV_RETURN_TO_LAUNCH = 20
CMD_NAV_LAND = 21
CMD_NAV_TAKEOFF = 22
CMD_DO_ORBIT = 34
CMD_DO_CHANGE_SPEED = 178
CMD_DO_SET_HOME = 179
CMD_DO_REPOSITION = 192
CMD_PREFLIGHT_REBOOT_SHUTDOWN = 246
CMD_MISSION_START = 300
CMD_REQUEST_PROTOCOL_VERSION = 519
CMD_DO_SET_MODE = 176
CMD_COMPONENT_ARM_DISARM = 400
CMD_RUN_PREARM_CHECKS = 401
CMD_GET_MESSAGE_INTERVAL = 510
CMD_SET_MESSAGE_INTERVAL = 511
CMD_REQUEST_MESSAGE = 512
CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520

FORCE_MAGIC = FORCE_DISARM_MAGIC  # param2 of ARM_DISARM that forces a disarm in the air


@dataclass(frozen=True)
class FlightMode:
    """A PX4 mode: main mode and (for AUTO) sub mode."""

    main: int
    sub: int = 0

    @property
    def custom_mode(self) -> int:
        return custom_mode(self.main, self.sub)

    @property
    def name(self) -> str:
        return _NAMES.get((self.main, self.sub), f"mode {self.main}/{self.sub}")

    def __str__(self) -> str:
        return self.name


MANUAL = FlightMode(MAIN_MANUAL)
ALTCTL = FlightMode(MAIN_ALTCTL)
POSCTL = FlightMode(MAIN_POSCTL)
ACRO = FlightMode(MAIN_ACRO)
OFFBOARD = FlightMode(MAIN_OFFBOARD)
STABILIZED = FlightMode(MAIN_STABILIZED)
AUTO_TAKEOFF = FlightMode(MAIN_AUTO, SUB_AUTO_TAKEOFF)
AUTO_LOITER = FlightMode(MAIN_AUTO, SUB_AUTO_LOITER)
AUTO_MISSION = FlightMode(MAIN_AUTO, SUB_AUTO_MISSION)
AUTO_RTL = FlightMode(MAIN_AUTO, SUB_AUTO_RTL)
AUTO_LAND = FlightMode(MAIN_AUTO, SUB_AUTO_LAND)
AUTO_PRECLAND = FlightMode(MAIN_AUTO, SUB_AUTO_PRECLAND)
SUB_POSCTL_ORBIT = 1
ORBIT = FlightMode(MAIN_POSCTL, SUB_POSCTL_ORBIT)  # DO_ORBIT's mode (NAVIGATION_STATE_ORBIT)

# PX4's names, as in "Switching to Position is currently not available"
_NAMES = {
    (MAIN_MANUAL, 0): "Manual",
    (MAIN_ALTCTL, 0): "Altitude",
    (MAIN_POSCTL, 0): "Position",
    (MAIN_ACRO, 0): "Acro",
    (MAIN_OFFBOARD, 0): "Offboard",
    (MAIN_STABILIZED, 0): "Stabilized",
    (MAIN_AUTO, SUB_AUTO_TAKEOFF): "Takeoff",
    (MAIN_AUTO, SUB_AUTO_LOITER): "Hold",
    (MAIN_AUTO, SUB_AUTO_MISSION): "Mission",
    (MAIN_AUTO, SUB_AUTO_RTL): "Return",
    (MAIN_AUTO, SUB_AUTO_LAND): "Land",
    (MAIN_AUTO, SUB_AUTO_PRECLAND): "Precision Land",
    (MAIN_POSCTL, SUB_POSCTL_ORBIT): "Orbit",
}

MANUAL_CONTROL_MODES = frozenset({MANUAL, ALTCTL, POSCTL, ACRO, STABILIZED})
# modes PX4 does not let the vehicle arm in; after a disarm PX4 returns to the last other mode
ARMING_PREVENTED_MODES = frozenset({AUTO_RTL, AUTO_LAND, AUTO_PRECLAND})
LANDING_MODES = frozenset({AUTO_LAND, AUTO_PRECLAND})


def mode_from_command(main: int, sub: int) -> FlightMode | None:
    """The mode DO_SET_MODE asks for with custom main/sub, or None when PX4 does not know it.

    As PX4: any sub mode is ignored outside AUTO; AUTO with sub 0 means Mission.
    """
    if main in (MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_ACRO, MAIN_OFFBOARD, MAIN_STABILIZED):
        return FlightMode(main)
    if main == MAIN_AUTO:
        if sub == 0:
            return AUTO_MISSION
        mode = FlightMode(MAIN_AUTO, sub)
        return mode if (mode.main, mode.sub) in _NAMES else None
    return None


def base_mode_flags(mode: FlightMode, armed: bool) -> int:
    """HEARTBEAT.base_mode as PX4 fills it for a multicopter."""
    flags = MODE_FLAG_CUSTOM_MODE_ENABLED | (MODE_FLAG_SAFETY_ARMED if armed else 0)
    if mode.main == MAIN_MANUAL or mode.main in (MAIN_STABILIZED, MAIN_ALTCTL):
        flags |= MODE_FLAG_MANUAL_INPUT_ENABLED | MODE_FLAG_STABILIZE_ENABLED
    elif mode.main == MAIN_ACRO:
        flags |= MODE_FLAG_MANUAL_INPUT_ENABLED
    elif mode.main == MAIN_POSCTL:
        flags |= MODE_FLAG_MANUAL_INPUT_ENABLED | MODE_FLAG_STABILIZE_ENABLED
        flags |= MODE_FLAG_GUIDED_ENABLED
    else:  # AUTO and OFFBOARD
        flags |= MODE_FLAG_AUTO_ENABLED | MODE_FLAG_STABILIZE_ENABLED | MODE_FLAG_GUIDED_ENABLED
    return flags


@dataclass(frozen=True)
class StatusText:
    """A STATUSTEXT the vehicle sends: MAV_SEVERITY and at most 50 characters of text."""

    severity: int
    text: str

    def __str__(self) -> str:
        return self.text
