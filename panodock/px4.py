"""PX4's numbers that both the air unit and the simulated PX4 speak: defined here once.

Mode numbers are PX4's (``px4_custom_mode.h``); HEARTBEAT carries them as
``custom_mode = main << 16 | sub << 24``. Landed and battery states are MAVLink's
(``MAV_LANDED_STATE``, ``MAV_BATTERY_CHARGE_STATE`` in ``common.xml``).
"""

from __future__ import annotations

# PX4 main modes
MAIN_MANUAL = 1
MAIN_ALTCTL = 2
MAIN_POSCTL = 3
MAIN_AUTO = 4
MAIN_ACRO = 5
MAIN_OFFBOARD = 6
MAIN_STABILIZED = 7

# PX4 AUTO sub modes
SUB_AUTO_READY = 1
SUB_AUTO_TAKEOFF = 2
SUB_AUTO_LOITER = 3
SUB_AUTO_MISSION = 4
SUB_AUTO_RTL = 5
SUB_AUTO_LAND = 6
SUB_AUTO_PRECLAND = 9

# MAV_LANDED_STATE
LANDED_STATE_UNDEFINED = 0
LANDED_STATE_ON_GROUND = 1
LANDED_STATE_IN_AIR = 2
LANDED_STATE_TAKEOFF = 3
LANDED_STATE_LANDING = 4
AIRBORNE_LANDED_STATES = frozenset({LANDED_STATE_IN_AIR, LANDED_STATE_TAKEOFF, LANDED_STATE_LANDING})

# MAV_BATTERY_CHARGE_STATE
CHARGE_STATE_OK = 1
CHARGE_STATE_LOW = 2
CHARGE_STATE_CRITICAL = 3
CHARGE_STATE_EMERGENCY = 4


def custom_mode(main: int, sub: int = 0) -> int:
    """HEARTBEAT.custom_mode of a PX4 mode."""
    return (main << 16) | (sub << 24)


def split_custom_mode(value: int) -> tuple[int, int]:
    """(main, sub) of a HEARTBEAT.custom_mode."""
    return (value >> 16) & 0xFF, (value >> 24) & 0xFF


def battery_low(charge_state: int) -> bool:
    """BATTERY_STATUS.charge_state says PX4's low (or worse) battery threshold is reached."""
    return charge_state >= CHARGE_STATE_LOW

FORCE_DISARM_MAGIC = 21196
"""MAV_CMD_COMPONENT_ARM_DISARM param2 that makes PX4 disarm even while its land detector says "in air"."""
