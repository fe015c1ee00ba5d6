"""The cause of the mission's latest decision as the pad is told it: PANODOCK_LANDING_STATE.cause (pure).

:data:`CAUSE_CODES` is the one table from the mission's cause slugs (the ``cause`` of
:meth:`~air.mission_log.MissionLog.go` and ``note``) to PANODOCK_LANDING_CAUSE codes; the text an
operator reads is each enum entry's description, in the dialect. Several slugs may share a code
(a take-off abort noted, then done). A slug the table does not hold is 0 (UNKNOWN), never an
error; :data:`UNREPORTED_CAUSES` are the slugs left at 0 on purpose.

What is sent (:func:`cause_changes`): a state transition sets the cause (0 when its slug is not in
the table); a decision inside a state changes it only when the table names its slug, so a spot
chosen, a touchdown or a lost feed is shown, and a routine note (a waypoint reached) leaves the
reason of the transition in place. Every change is sent, also several in one step (the hover
timeout, then the spot chosen at once), so the pad sees each cause and not only the step's last.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from types import MappingProxyType

from air.mission_types import Event
from panodock.dialect import mavlink

__all__ = ["CAUSE_CODES", "UNKNOWN", "UNREPORTED_CAUSES", "cause_changes", "cause_code"]

UNKNOWN = mavlink.PANODOCK_LANDING_CAUSE_UNKNOWN

CAUSE_CODES: Mapping[str, int] = MappingProxyType({
    # the landing zone: people at the pad, retreat, hover, emergency landing
    "person_in_zone": mavlink.PANODOCK_LANDING_CAUSE_PERSON_IN_ZONE,
    "landing_aborted": mavlink.PANODOCK_LANDING_CAUSE_LANDING_ABORTED,
    "hover_timeout": mavlink.PANODOCK_LANDING_CAUSE_HOVER_TIMEOUT,
    "battery_low": mavlink.PANODOCK_LANDING_CAUSE_BATTERY_LOW,
    "person_in_zone_battery_low": mavlink.PANODOCK_LANDING_CAUSE_PERSON_IN_ZONE_BATTERY_LOW,
    "retreat_reached": mavlink.PANODOCK_LANDING_CAUSE_RETREAT_REACHED,
    "zone_clear": mavlink.PANODOCK_LANDING_CAUSE_ZONE_CLEAR,
    # the landing spot away from people
    "spot_chosen": mavlink.PANODOCK_LANDING_CAUSE_SPOT_CHOSEN,
    "spot_infeasible": mavlink.PANODOCK_LANDING_CAUSE_SPOT_INFEASIBLE,
    "spot_reached": mavlink.PANODOCK_LANDING_CAUSE_SPOT_REACHED,
    "spot_unsafe": mavlink.PANODOCK_LANDING_CAUSE_SPOT_UNSAFE,
    "spot_approached": mavlink.PANODOCK_LANDING_CAUSE_SPOT_APPROACHED,
    "replans_exhausted": mavlink.PANODOCK_LANDING_CAUSE_REPLANS_EXHAUSTED,
    # the pad's persons feed
    "feed_unknown": mavlink.PANODOCK_LANDING_CAUSE_FEED_UNKNOWN,
    "feed_known": mavlink.PANODOCK_LANDING_CAUSE_FEED_KNOWN,
    "battery_low_feed_unknown": mavlink.PANODOCK_LANDING_CAUSE_BATTERY_LOW_FEED_UNKNOWN,
    # the descent's end
    "touchdown": mavlink.PANODOCK_LANDING_CAUSE_TOUCHDOWN,
    "motor_stop": mavlink.PANODOCK_LANDING_CAUSE_MOTOR_STOP,
    "disarmed": mavlink.PANODOCK_LANDING_CAUSE_LANDED,
    "disarmed_in_flight": mavlink.PANODOCK_LANDING_CAUSE_DISARMED_IN_FLIGHT,
    "land_command_refused": mavlink.PANODOCK_LANDING_CAUSE_LAND_REFUSED,
    # on the ground before the flight, take-off and transit
    "takeoff_wait": mavlink.PANODOCK_LANDING_CAUSE_TAKEOFF_WAIT,
    "takeoff_zone_settling": mavlink.PANODOCK_LANDING_CAUSE_TAKEOFF_ZONE_CLEAR,
    "takeoff_refused": mavlink.PANODOCK_LANDING_CAUSE_TAKEOFF_REFUSED,
    "takeoff_battery_low": mavlink.PANODOCK_LANDING_CAUSE_TAKEOFF_BATTERY_LOW,
    "takeoff_abort": mavlink.PANODOCK_LANDING_CAUSE_TAKEOFF_ABORTED,
    "takeoff_aborted": mavlink.PANODOCK_LANDING_CAUSE_TAKEOFF_ABORTED,
    "takeoff_abort_failed": mavlink.PANODOCK_LANDING_CAUSE_TAKEOFF_ABORT_FAILED,
    "armed": mavlink.PANODOCK_LANDING_CAUSE_ARMED,
    "takeoff_done": mavlink.PANODOCK_LANDING_CAUSE_TAKEOFF_DONE,
    "mission_done": mavlink.PANODOCK_LANDING_CAUSE_MISSION_DONE,
    # who has control
    "pilot_takeover": mavlink.PANODOCK_LANDING_CAUSE_PILOT_TAKEOVER,
    "offboard_lost_before_arming": mavlink.PANODOCK_LANDING_CAUSE_OTHER_IN_CONTROL,
    "takeback_mode_changed": mavlink.PANODOCK_LANDING_CAUSE_OTHER_IN_CONTROL,
    "airborne_start_not_offboard": mavlink.PANODOCK_LANDING_CAUSE_OTHER_IN_CONTROL,
    "offboard_refused": mavlink.PANODOCK_LANDING_CAUSE_OFFBOARD_REFUSED,
    "arm_refused": mavlink.PANODOCK_LANDING_CAUSE_ARM_REFUSED,
    "airborne_start_takeback": mavlink.PANODOCK_LANDING_CAUSE_TAKEBACK,
    "takeback_hold": mavlink.PANODOCK_LANDING_CAUSE_TAKEBACK,
    "takeback_resume": mavlink.PANODOCK_LANDING_CAUSE_TAKEBACK,
    "battery_takeback": mavlink.PANODOCK_LANDING_CAUSE_TAKEBACK,
    "battery_takeback_done": mavlink.PANODOCK_LANDING_CAUSE_TAKEBACK,
    "airborne_start_offboard": mavlink.PANODOCK_LANDING_CAUSE_AIRBORNE_START_HOLD,
    "px4_link_lost": mavlink.PANODOCK_LANDING_CAUSE_PX4_LINK_LOST,
    "px4_link_back": mavlink.PANODOCK_LANDING_CAUSE_PX4_LINK_BACK,
})

UNREPORTED_CAUSES: frozenset[str] = frozenset({
    # routine decisions: the transition's reason stays on the page
    "stream_start", "waypoint_reached", "command_failed",
    "descent_align", "descent_aligned",  # the descent pauses to come back over its target: still landing
    # the paper's algorithm (air.paper_mission), flown for comparison in simulation only: its
    # causes are not the deployed mission's and the pad shows them as unknown
    "emergency_set", "emergency_landing_set", "emergency_retreat", "emergency_landing", "prelanding_reached",
})


def cause_code(cause: object) -> int:
    """The PANODOCK_LANDING_CAUSE code of a cause slug (UNKNOWN for any slug the table does not hold)."""
    return CAUSE_CODES.get(cause, UNKNOWN) if isinstance(cause, str) else UNKNOWN


def cause_changes(code: int, events: Iterable[Event]) -> list[int]:
    """The causes ``events`` (in order) set, one per change from ``code``, the cause before them
    (see module doc); the last is the cause after them, none: ``code`` still holds."""
    changes = []
    for event in events:
        new = cause_code(event.cause)
        if (event.state_from != event.state_to or new != UNKNOWN) and new != code:
            changes.append(new)
            code = new
    return changes
