"""PANODOCK_LANDING_STATE.cause on the air side: the table from the mission's cause slugs to
PANODOCK_LANDING_CAUSE (air/landing_cause.py), and the companion sending it over real UDP."""

from __future__ import annotations

import time
from types import SimpleNamespace

from air.companion import Companion
from air.landing_cause import CAUSE_CODES, UNKNOWN, UNREPORTED_CAUSES, cause_changes, cause_code
from air.mission_types import Decision, Event, State
from air.parameters import AIR_PARAMS
from air.px4_protocol import vehicle_snapshot
from panodock.clock import LockstepClock
from panodock.dialect import mavlink
from panodock.link import MavLink
from panodock.params import ParamStore
from tests.fake_links import RecordingLink

# Every cause slug the mission passes to MissionLog.go, directly or through hold() / _enter_hold /
# _enter_retreat / _enter_emergency (air/flight.py, air/landing_zone.py, and air/paper_mission.py for
# the paper's algorithm). Kept by hand: a slug added to the mission belongs here and in the table.
GO_CAUSES = (
    # air/flight.py
    "pilot_takeover", "offboard_lost_before_arming", "disarmed", "takeoff_aborted", "disarmed_in_flight",
    "armed", "offboard_refused", "takeoff_battery_low", "takeoff_refused", "takeback_hold",
    "takeback_mode_changed", "arm_refused", "airborne_start_offboard", "airborne_start_not_offboard",
    "takeoff_done", "mission_done", "battery_low", "takeback_resume", "land_command_refused",
    # air/landing_zone.py
    "feed_unknown", "person_in_zone_battery_low", "hover_timeout", "person_in_zone", "zone_clear",
    "retreat_reached", "spot_unsafe", "spot_reached", "landing_aborted", "spot_approached", "feed_known",
    "battery_low_feed_unknown",
    # air/paper_mission.py
    "emergency_retreat", "emergency_landing", "prelanding_reached",
)
# Every slug passed to MissionLog.note (and MissionCommands' note: command_failed).
NOTE_CAUSES = (
    "touchdown", "motor_stop", "descent_align", "descent_aligned",  # air/descent.py
    "px4_link_back", "px4_link_lost", "airborne_start_takeback", "stream_start", "takeoff_abort_failed",
    "takeoff_abort", "waypoint_reached",  # air/flight.py
    "spot_chosen", "spot_infeasible",  # air/landing_spot.py
    "replans_exhausted", "feed_known", "feed_unknown", "spot_unsafe", "battery_low_feed_unknown",  # air/landing_zone.py
    "takeoff_zone_settling", "takeoff_wait",  # air/takeoff_gate.py
    "command_failed",  # air/mission_commands.py
    "battery_takeback", "battery_takeback_done",  # air/battery_failsafe.py
    "emergency_set", "emergency_landing_set",  # air/paper_mission.py
)


def test_every_transition_cause_has_a_code_or_is_deliberately_unknown():
    assert not set(CAUSE_CODES) & UNREPORTED_CAUSES
    undecided = [c for c in GO_CAUSES + NOTE_CAUSES if c not in CAUSE_CODES and c not in UNREPORTED_CAUSES]
    assert undecided == []
    assert {c for c in GO_CAUSES if cause_code(c) == UNKNOWN} == \
        {"emergency_retreat", "emergency_landing", "prelanding_reached"}  # the paper's algorithm only
    assert set(CAUSE_CODES) | UNREPORTED_CAUSES == set(GO_CAUSES) | set(NOTE_CAUSES)  # no stale slug


def test_the_codes_are_the_dialects_and_every_entry_is_used():
    entries = {v for v, e in mavlink.enums["PANODOCK_LANDING_CAUSE"].items() if not e.name.endswith("ENUM_END")}
    assert set(CAUSE_CODES.values()) == entries - {UNKNOWN} and UNKNOWN == 0
    assert [cause_code(c) for c in ("person_in_zone", "landing_aborted", "hover_timeout", "battery_low",
                                    "touchdown", "motor_stop", "takeoff_refused", "pilot_takeover")] == \
        [1, 2, 3, 4, 17, 18, 23, 30]
    aborted = mavlink.PANODOCK_LANDING_CAUSE_TAKEOFF_ABORTED
    assert cause_code("takeoff_abort") == cause_code("takeoff_aborted") == aborted  # noted, then done
    assert cause_code("disarmed") == mavlink.PANODOCK_LANDING_CAUSE_LANDED
    text = mavlink.enums["PANODOCK_LANDING_CAUSE"][cause_code("hover_timeout")].description
    assert text == "Someone still in the zone after the hover timeout: emergency landing on a spot away from people."


def test_unknown_causes_are_zero_and_never_raise():
    assert [cause_code(c) for c in ("a_cause_from_next_year", "", "PERSON_IN_ZONE", None, 3, ["x"])] == [0] * 6


def _event(t: float, frm: str, to: str, cause: str) -> Event:
    return Event(t, frm, to, f"{cause} happened", {}, cause)


def test_a_transition_sets_the_cause_and_only_a_named_decision_changes_it():
    steps = [
        [_event(1.0, "PRELANDING", "RETREAT", "person_in_zone")],
        [_event(2.0, "RETREAT", "RETREAT", "waypoint_reached")],  # routine: the transition's cause stays
        [_event(3.0, "RETREAT", "HOVER", "retreat_reached"), _event(3.0, "HOVER", "HOVER", "feed_unknown")],
        [_event(4.0, "HOVER", "EMERGENCY_LANDING", "emergency_landing")],  # not in the table: unknown
        [_event(5.0, "EMERGENCY_LANDING", "EMERGENCY_LANDING", "spot_chosen")],
        [],
        [_event(7.0, "EMERGENCY_LANDING", "HOLD", "feed_unknown")],
        [_event(8.0, "HOLD", "HOLD", "feed_unknown"), _event(8.0, "HOLD", "EMERGENCY_LANDING", "feed_known")],
    ]
    code, seen = UNKNOWN, []
    for events in steps:
        changes = cause_changes(code, events)
        code = changes[-1] if changes else code
        seen.append(changes)
    feed_unknown, feed_known = mavlink.PANODOCK_LANDING_CAUSE_FEED_UNKNOWN, mavlink.PANODOCK_LANDING_CAUSE_FEED_KNOWN
    assert seen == [[1], [], [mavlink.PANODOCK_LANDING_CAUSE_RETREAT_REACHED, feed_unknown], [0],
                    [mavlink.PANODOCK_LANDING_CAUSE_SPOT_CHOSEN], [], [feed_unknown], [feed_known]]


class _Fcu(RecordingLink):
    url, source_system, source_component = "udpout:127.0.0.1:9", 1, 191


class _Shell:
    """Hands the companion one scripted step per tick."""

    def __init__(self, mission, steps) -> None:
        self.mission, self.steps = mission, list(steps)
        self.last_vehicle = None

    def tick(self, now: float) -> Decision:
        state, events = self.steps.pop(0)
        self.mission.state = state
        self.last_vehicle = vehicle_snapshot(now, connected=True, armed=True, main_mode=6, sub_mode=0,
                                             landed_state=2, position=(1.0, 2.0, -3.0), velocity=(0.0, 0.0, 0.0),
                                             battery_remaining=0.8, battery_low=False)
        return Decision(None, (), tuple(events))


def test_the_companion_sends_the_cause_at_once_and_with_every_landing_state(udp_port):
    rx = MavLink(f"udpin:127.0.0.1:{udp_port}", source_system=200, source_component=100)
    pad = MavLink(f"udpout:127.0.0.1:{udp_port}", source_system=1, source_component=191)
    try:
        companion = Companion(fcu=_Fcu(), pad=pad, store=ParamStore(AIR_PARAMS, None),
                              clock=LockstepClock(0.0))
        companion.feed.pad_position = (0.0, 0.0, 0.0)
        companion.mission = SimpleNamespace(state=State.PRELANDING, target_spot=None)
        companion.shell = _Shell(companion.mission, [
            (State.RETREAT, [_event(0.0, "PRELANDING", "RETREAT", "person_in_zone")]),  # sent: new state
            (State.RETREAT, [_event(0.1, "RETREAT", "RETREAT", "waypoint_reached")]),  # nothing new: not sent
            (State.RETREAT, [_event(0.2, "RETREAT", "RETREAT", "feed_unknown")]),  # sent: new cause
            (State.RETREAT, []),  # 0.3: within the period, not sent
            (State.RETREAT, []),  # 0.8: the period's resend
            (State.EMERGENCY_LANDING, [_event(0.9, "RETREAT", "EMERGENCY_LANDING", "hover_timeout"),
                                       _event(0.9, "EMERGENCY_LANDING", "EMERGENCY_LANDING", "spot_chosen")]),
        ])
        for now in (0.0, 0.1, 0.2, 0.3, 0.8, 0.9):
            companion.tick(now)
        got, deadline = [], time.monotonic() + 2.0
        while len(got) < 5 and time.monotonic() < deadline:
            got.extend(m for m in rx.poll() if m.get_type() == "PANODOCK_LANDING_STATE")
            time.sleep(0.002)
        time.sleep(0.05)
        got.extend(m for m in rx.poll() if m.get_type() == "PANODOCK_LANDING_STATE")
    finally:
        rx.close()
        pad.close()
    retreat, feed_unknown = mavlink.PANODOCK_MISSION_STATE_RETREAT, mavlink.PANODOCK_LANDING_CAUSE_FEED_UNKNOWN
    emergency, chosen = mavlink.PANODOCK_MISSION_STATE_EMERGENCY_LANDING, mavlink.PANODOCK_LANDING_CAUSE_SPOT_CHOSEN
    assert [(m.time_boot_ms, m.state, m.cause) for m in got] == \
        [(0, retreat, 1), (200, retreat, feed_unknown), (800, retreat, feed_unknown),
         (900, emergency, mavlink.PANODOCK_LANDING_CAUSE_HOVER_TIMEOUT), (900, emergency, chosen)]  # both told
