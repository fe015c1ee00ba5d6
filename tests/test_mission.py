"""The mission state machine, transition by transition, on a fake clock (times chosen exact in binary)."""

from __future__ import annotations

import json
import math
from typing import Any

import pytest

from air.landing_optimizer import LandingProblem, LandingSolution
from air.mission import Mission
from air.mission_types import (
    CommandKind,
    CommandRequest,
    Decision,
    Event,
    FeedSnapshot,
    MissionConfig,
    Person,
    Setpoint,
    State,
    VehicleSnapshot,
)

OFF, ARM, DISARM, LAND = CommandKind.SET_OFFBOARD, CommandKind.ARM, CommandKind.DISARM, CommandKind.LAND_HERE
CLEAR = FeedSnapshot(True, "")
UNKNOWN = FeedSnapshot(False, "stale (0.8 s old)")
PRELAND = (0.0, 0.0, -1.0)
RETREAT_PT = (0.0, 0.0, -2.5)


def people(*points: tuple[float, float], seq: int | None = None) -> FeedSnapshot:
    return FeedSnapshot(True, "", tuple(Person(n, e, track_id=i + 1) for i, (n, e) in enumerate(points)), frame_seq=seq)


class Rig:
    """A mission and the vehicle state it is fed; ``step`` sets fields, then steps at time ``t``."""

    def __init__(self, mission: Any) -> None:
        self.m = mission
        self.pos: tuple[float, float, float] | None = (0.0, 0.0, 0.0)
        self.armed, self.mode, self.sub, self.landed = False, 4, 3, 1
        self.connected, self.battery, self.low = True, 0.9, False
        self.vel: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def step(self, t: float, feed: FeedSnapshot = CLEAR, **fields: Any) -> Decision:
        for name, value in fields.items():
            assert hasattr(self, name), name
            setattr(self, name, value)
        snapshot = VehicleSnapshot(t, self.connected, self.armed, self.mode, self.sub, self.landed, self.pos,
                                   self.vel, self.battery, self.low)
        return self.m.step(snapshot, feed)


def kinds(decision: Decision) -> list[CommandKind]:
    return [c.kind for c in decision.commands]


def causes(decision: Decision) -> list[str]:
    return [e.cause for e in decision.events]


def launch(mission: Any, feed: FeedSnapshot = CLEAR) -> Rig:
    """INIT done the plain way: TAKEOFF at t=1.5."""
    rig = Rig(mission)
    rig.step(0.0, feed)
    assert kinds(rig.step(1.25, feed)) == [OFF]
    mission.command_result(OFF, True, 1.25)
    assert kinds(rig.step(1.375, feed, mode=6, sub=0)) == [ARM]
    mission.command_result(ARM, True, 1.375)
    rig.step(1.5, feed, armed=True)
    assert mission.state is State.TAKEOFF
    return rig


def to_prelanding(mission: Any, feed: FeedSnapshot = CLEAR) -> Rig:
    """PRELANDING entered at t=2 (no waypoints); the vehicle is then put at the pre-landing point."""
    rig = launch(mission, feed)
    rig.step(2.0, feed, pos=(0.0, 0.0, -2.5), landed=2)
    assert mission.state is State.PRELANDING
    rig.pos = PRELAND
    return rig


def ok(north: float, east: float) -> LandingSolution:
    return LandingSolution(True, (north, east), 2.0, 1.5, "optimum on the search rim", 3)


NO_SAFE_POINT = "infeasible: every point of the search disc lies within r_danger of a person"


def nope(reason: str = NO_SAFE_POINT) -> LandingSolution:
    return LandingSolution(False, None, None, None, reason, 0)


class FakeSolver:
    """Returns the given solutions in turn (the last one for ever) and records the problems."""

    def __init__(self, *solutions: LandingSolution) -> None:
        self.solutions = list(solutions)
        self.problems: list[LandingProblem] = []

    def __call__(self, problem: LandingProblem) -> LandingSolution:
        self.problems.append(problem)
        return self.solutions.pop(0) if len(self.solutions) > 1 else self.solutions[0]


def hovering(mission: Mission, person: tuple[float, float] = (1.0, 0.0)) -> Rig:
    """RETREAT at t=2.25 (timer start), HOVER at t=2.5, the person still there."""
    rig = to_prelanding(mission)
    rig.step(2.25, people(person))
    assert mission.state is State.RETREAT
    rig.step(2.5, people(person), pos=RETREAT_PT)
    assert mission.state is State.HOVER
    return rig


def descending_to_the_spot(mission: Mission) -> Rig:
    """Hovering, then the emergency spot (-1, 0) chosen at t=17.5 and LANDING there from t=18.0."""
    rig = hovering(mission)
    rig.step(17.5, people((1.0, 0.0)))
    rig.step(18.0, people((1.0, 0.0)), pos=(-1.0, 0.0, -1.0))
    return rig


# ------------------------------------------------------------------------------------------ INIT
def test_init_waits_for_link_and_position() -> None:
    m = Mission(MissionConfig())
    rig = Rig(m)
    assert rig.step(0.0, connected=False) == Decision(None)
    assert rig.step(0.5, connected=True, pos=None) == Decision(None)
    assert m.events == () and m.state is State.INIT and m.outcome is None


def test_init_streams_then_offboard_then_arm_then_takeoff() -> None:
    m = Mission(MissionConfig())
    rig = Rig(m)
    first = rig.step(0.0, pos=(0.5, -0.25, 0.125))
    assert first.setpoint == Setpoint((0.5, -0.25, 0.125)) and first.commands == ()
    assert causes(first) == ["stream_start"] and m.centre == (0.5, -0.25, 0.125)
    assert rig.step(1.0).commands == ()
    d = rig.step(1.25)
    assert d.commands == (CommandRequest(OFF, "setpoints streamed for 1.25 s (attempt 1 of 6)"),)
    assert d.setpoint == Setpoint((0.5, -0.25, 0.125))
    m.command_result(OFF, True, 1.25)
    assert rig.step(1.375).commands == ()  # accepted, but the mode does not show OFFBOARD yet
    d = rig.step(1.5, mode=6)
    assert d.commands == (CommandRequest(ARM, "in OFFBOARD (attempt 1 of 6)"),)
    m.command_result(ARM, True, 1.5)
    assert rig.step(1.625).commands == ()  # not armed yet, ARM accepted: no second ARM
    d = rig.step(1.75, armed=True)
    assert m.state is State.TAKEOFF
    assert d.setpoint == Setpoint((0.5, -0.25, -2.375))
    assert d.events == (Event(1.75, "INIT", "TAKEOFF", "armed in OFFBOARD: taking off",
                              {"takeoff_point": [0.5, -0.25, -2.375], "centre": [0.5, -0.25, 0.125]}, "armed"),)


def test_offboard_refused_retries_with_doubling_backoff_then_aborts() -> None:
    m = Mission(MissionConfig(offboard_retries=2))
    rig = Rig(m)
    rig.step(0.0)
    assert kinds(rig.step(1.25)) == [OFF]
    m.command_result(OFF, False, 1.5, "temporarily rejected")
    d = rig.step(1.5)
    assert d.commands == ()
    assert [e.reason for e in d.events] == [
        "SET_OFFBOARD not accepted (attempt 1 of 3): temporarily rejected; next try in 1 s"]
    assert rig.step(2.25).commands == ()
    assert [c.reason for c in rig.step(2.5).commands] == ["setpoints streamed for 2.50 s (attempt 2 of 3)"]
    m.command_result(OFF, False, 2.75, "temporarily rejected")
    assert [e.reason for e in rig.step(2.75).events] == [
        "SET_OFFBOARD not accepted (attempt 2 of 3): temporarily rejected; next try in 2 s"]
    assert rig.step(4.5).commands == ()
    assert kinds(rig.step(4.75)) == [OFF]
    m.command_result(OFF, False, 5.0, "temporarily rejected")
    d = rig.step(5.0)
    assert [(e.state_to, e.reason) for e in d.events] == [
        ("INIT", "SET_OFFBOARD not accepted (attempt 3 of 3): temporarily rejected; no tries left"),
        ("ABORTED", "OFFBOARD refused 3 times (last: temporarily rejected): not flying"),
    ]
    assert d.setpoint is None and d.commands == ()
    assert m.state is State.ABORTED and m.outcome == "aborted"
    m.command_result(OFF, True, 5.5)
    assert rig.step(6.0, mode=6) == Decision(None)


def test_ack_timeout_counts_once_and_a_late_report_is_ignored() -> None:
    m = Mission(MissionConfig())
    rig = Rig(m)
    rig.step(0.0)
    rig.step(1.25)
    assert rig.step(2.5).events == ()
    d = rig.step(2.75)
    assert [e.reason for e in d.events] == [
        "SET_OFFBOARD not accepted (attempt 1 of 6): no COMMAND_ACK within 1.5 s; next try in 1 s"]
    m.command_result(OFF, False, 2.875, "timeout")  # the shell's own timeout report, late: ignored
    assert rig.step(3.0).events == ()
    assert rig.step(3.5).commands == ()
    assert [c.reason for c in rig.step(3.75).commands] == ["setpoints streamed for 3.75 s (attempt 2 of 6)"]


def test_accepted_offboard_whose_mode_never_shows_is_retried() -> None:
    m = Mission(MissionConfig())
    rig = Rig(m)
    rig.step(0.0)
    rig.step(1.25)
    m.command_result(OFF, True, 1.25)
    assert rig.step(2.5).events == ()
    d = rig.step(2.75)
    assert [e.reason for e in d.events] == [
        "SET_OFFBOARD not accepted (attempt 1 of 6): accepted but the main mode still shows 4 after 1.5 s; "
        "next try in 1 s"]
    assert kinds(rig.step(3.75)) == [OFF]


def test_arming_refused_until_no_tries_left_aborts() -> None:
    m = Mission(MissionConfig(offboard_retries=1))
    rig = Rig(m)
    rig.step(0.0)
    rig.step(1.25)
    m.command_result(OFF, True, 1.25)
    assert kinds(rig.step(1.5, mode=6)) == [ARM]
    m.command_result(ARM, False, 1.75, "Preflight Fail: heading estimate not stable")
    d = rig.step(1.75)
    assert d.commands == () and [e.reason for e in d.events] == [
        "ARM not accepted (attempt 1 of 2): Preflight Fail: heading estimate not stable; next try in 1 s"]
    assert kinds(rig.step(2.75)) == [ARM]
    m.command_result(ARM, False, 3.0, "Preflight Fail: heading estimate not stable")
    d = rig.step(3.0)
    assert d.events[-1].reason == ("arming refused 2 times (last: Preflight Fail: heading estimate not stable): "
                                   "not flying")
    assert m.state is State.ABORTED and d.setpoint is None


def test_airborne_in_offboard_at_start_holds_and_never_commands() -> None:
    m = Mission(MissionConfig())
    rig = Rig(m)
    d = rig.step(0.0, pos=(1.0, 2.0, -3.0), armed=True, landed=2, mode=6)
    assert m.state is State.HOLD and m.outcome == "holding"
    assert d.setpoint == Setpoint((1.0, 2.0, -3.0)) and d.commands == ()
    assert [e.reason for e in d.events] == ["vehicle airborne at start and already in OFFBOARD: holding here, never "
                                            "taking off"]
    for t, feed in ((1.0, people((0.5, 0.5))), (2.0, UNKNOWN), (30.0, CLEAR)):
        later = rig.step(t, feed, battery=0.05, pos=(1.25, 2.0, -3.0))
        assert later == Decision(Setpoint((1.0, 2.0, -3.0)))
    assert m.state is State.HOLD


@pytest.mark.parametrize(("armed", "landed"), [(True, 2), (False, 2), (True, 0), (False, 4), (True, 3)])
def test_airborne_not_in_offboard_at_start_is_not_taken(armed: bool, landed: int) -> None:
    m = Mission(MissionConfig())
    d = Rig(m).step(0.0, pos=(0.0, 0.0, -3.0), armed=armed, landed=landed, mode=3)
    assert m.state is State.ABORTED and d.setpoint is None and d.commands == ()
    assert [e.reason for e in d.events] == ["vehicle airborne and not in OFFBOARD at start: not taking control"]


def test_armed_on_the_ground_at_start_is_not_airborne() -> None:
    m = Mission(MissionConfig())
    rig = Rig(m)
    rig.step(0.0, armed=True, landed=1)
    rig.step(1.25)
    m.command_result(OFF, True, 1.25)
    d = rig.step(1.5, mode=6)
    assert d.commands == () and m.state is State.TAKEOFF  # already armed: no ARM asked


def test_mode_leaving_offboard_before_arming_aborts() -> None:
    m = Mission(MissionConfig())
    rig = Rig(m)
    rig.step(0.0)
    rig.step(1.25)
    m.command_result(OFF, True, 1.25)
    rig.step(1.5, mode=6)
    d = rig.step(1.75, mode=3)
    assert m.state is State.ABORTED and d.setpoint is None and d.commands == ()
    assert d.events[-1].reason == ("main mode left OFFBOARD (now 3) before arming: someone else has control; "
                                   "not re-entering OFFBOARD")


# ------------------------------------------------------------------------------- TAKEOFF, MISSION
def test_pad_position_parameter_is_the_centre() -> None:
    m = Mission(MissionConfig(pad_position=(5.0, -3.0, 0.25)))
    rig = launch(m)
    assert m.centre == (5.0, -3.0, 0.25)
    assert rig.step(1.75).setpoint == Setpoint((5.0, -3.0, -2.25))


def test_waypoints_flown_in_order_then_prelanding() -> None:
    cfg = MissionConfig(waypoints=((2.0, 0.0, -3.0), (2.0, 2.0, -3.0)), pad_position=(1.0, 1.0, 0.0))
    m = Mission(cfg)
    rig = launch(m)
    d = rig.step(2.0, pos=(1.0, 1.0, -2.375), landed=2)
    assert m.state is State.MISSION and d.events[0].reason == "take-off height reached: flying the mission"
    assert d.setpoint == Setpoint((3.0, 1.0, -3.0))
    assert rig.step(2.5, pos=(2.0, 1.0, -3.0)).setpoint == Setpoint((3.0, 1.0, -3.0))
    d = rig.step(3.0, pos=(3.0, 1.125, -3.0))
    assert m.state is State.MISSION and [e.reason for e in d.events] == ["waypoint 1 of 2 reached"]
    assert d.setpoint == Setpoint((3.0, 3.0, -3.0))
    d = rig.step(3.5, pos=(3.0, 3.0, -3.0))
    assert m.state is State.PRELANDING
    assert [e.reason for e in d.events] == ["waypoint 2 of 2 reached: mission done, pre-landing"]
    assert d.setpoint == Setpoint((1.0, 1.0, -1.0))


@pytest.mark.parametrize(("in_mission", "battery", "low", "text"), [
    (True, 0.125, False, "battery low (12 %) during MISSION"),
    (False, None, True, "battery low (PX4 reports LOW) during TAKEOFF"),
    (True, 0.2, False, "battery low (20 %) during MISSION"),
])
def test_low_battery_cuts_takeoff_and_mission_short(in_mission: bool, battery: float | None, low: bool,
                                                    text: str) -> None:
    m = Mission(MissionConfig(waypoints=((5.0, 0.0, -3.0),)))
    rig = launch(m)
    if in_mission:
        rig.step(2.0, pos=(0.0, 0.0, -2.5), landed=2)
        assert m.state is State.MISSION
    d = rig.step(3.0, battery=battery, low=low, landed=2)
    assert m.state is State.PRELANDING and d.setpoint == Setpoint(PRELAND)
    assert [e.reason for e in d.events] == [f"{text}: going to the pre-landing point at once"]


# ------------------------------------------------------------------------------------ PRELANDING
def test_prelanding_lands_after_the_clear_dwell_at_the_point() -> None:
    m = Mission(MissionConfig())
    rig = to_prelanding(m)
    assert rig.step(2.25).setpoint == Setpoint(PRELAND)
    assert m.state is State.PRELANDING and rig.step(3.0).events == ()
    d = rig.step(3.25)
    assert m.state is State.LANDING
    assert d.events == (Event(3.25, "PRELANDING", "LANDING", "zone clear for 1.00 s at the pre-landing point: "
                              "landing on the pad", {"feed_known": True, "persons": 0, "in_zone": 0, "clear_s": 1.0,
                                                     "target": [0.0, 0.0]}, "zone_clear"),)
    assert d.setpoint == Setpoint(PRELAND, velocity=(0.0, 0.0, 0.5))


def test_prelanding_waits_to_be_at_the_point() -> None:
    m = Mission(MissionConfig())
    rig = to_prelanding(m)
    rig.step(2.25, pos=(0.0, 0.0, -2.0))
    assert rig.step(3.5).events == () and m.state is State.PRELANDING
    d = rig.step(3.75, pos=(0.0, 0.125, -1.0))
    assert m.state is State.LANDING and d.events[0].reason.startswith("zone clear for 1.50 s")


def test_person_outside_the_scan_zone_is_ignored_and_inside_retreats() -> None:
    m = Mission(MissionConfig(retreat_offset=(1.0, -1.0), retreat_alt=3.0))
    rig = to_prelanding(m)
    rig.step(2.25, people((3.5, 0.0)))
    assert m.state is State.PRELANDING
    d = rig.step(2.5, people((5.0, 0.0), (0.0, -3.0)))
    assert m.state is State.RETREAT and d.setpoint == Setpoint((1.0, -1.0, -3.0))
    assert d.events == (Event(2.5, "PRELANDING", "RETREAT", "person at 3.00 m within r_scan 3 m: retreating to hover",
                              {"feed_known": True, "persons": 2, "in_zone": 1, "nearest_m": 3.0, "nearest_track": 2,
                               "retreat_point": [1.0, -1.0, -3.0]}, "person_in_zone"),)
    assert m.hover_time == 0.0


def test_person_with_low_battery_goes_straight_to_emergency_landing() -> None:
    solver = FakeSolver(ok(-1.0, 0.0))
    m = Mission(MissionConfig(), solver=solver)
    rig = to_prelanding(m)
    d = rig.step(2.25, people((0.5, 0.0), (4.0, 4.0)), battery=0.125)
    assert m.state is State.EMERGENCY_LANDING
    assert [(e.state_to, e.reason) for e in d.events] == [
        ("EMERGENCY_LANDING", "person at 0.50 m within r_scan 3 m and battery low (12 %): emergency landing without "
                              "hovering"),
        ("EMERGENCY_LANDING", "landing spot (-1.00, 0.00) chosen: optimum on the search rim"),
    ]
    assert solver.problems == [LandingProblem(((0.5, 0.0), (4.0, 4.0)), (0.0, 0.0), 1.0, 0.8, 3.0, 1.0)]  # r_d + margin
    assert d.setpoint == Setpoint((-1.0, 0.0, -1.0)) and m.target_spot == (-1.0, 0.0)
    assert m.landing_solution == ok(-1.0, 0.0)


def test_unknown_feed_holds_at_the_prelanding_point_then_resumes() -> None:
    m = Mission(MissionConfig())
    rig = to_prelanding(m)
    rig.step(2.25)
    d = rig.step(2.5, UNKNOWN)
    assert m.state is State.HOLD and m.outcome == "holding" and d.setpoint == Setpoint(PRELAND)
    assert [e.reason for e in d.events] == [
        "pad feed unknown (stale (0.8 s old)): holding at the pre-landing point, not descending"]
    assert rig.step(5.0, UNKNOWN).setpoint == Setpoint(PRELAND)
    d = rig.step(5.25)
    assert m.state is State.PRELANDING and [e.reason for e in d.events] == ["pad feed known again: resuming PRELANDING"]
    rig.step(5.5)
    assert rig.step(6.25).events == ()  # the dwell starts again after the unknown spell
    assert m.state is State.PRELANDING
    rig.step(6.5)
    assert m.state is State.LANDING


def test_unknown_feed_with_low_battery_keeps_holding_by_default() -> None:
    m = Mission(MissionConfig())
    rig = to_prelanding(m)
    rig.step(2.25, UNKNOWN)
    d = rig.step(2.5, UNKNOWN, battery=0.125)
    assert [e.reason for e in d.events] == [
        "battery low (12 %) with the pad feed unknown: holding; PX4's battery failsafe acts"]
    assert rig.step(3.0, UNKNOWN) == Decision(Setpoint(PRELAND))
    assert m.state is State.HOLD


def test_unknown_feed_with_low_battery_lands_on_the_pad_when_asked() -> None:
    m = Mission(MissionConfig(unknown_lowbat_action=1))
    rig = to_prelanding(m)
    rig.step(2.25, UNKNOWN)
    d = rig.step(2.5, UNKNOWN, battery=0.125)
    assert m.state is State.LANDING
    assert [e.reason for e in d.events] == [
        "battery low (12 %) with the pad feed unknown (stale (0.8 s old)): landing on the pad with PX4's land mode"]
    assert d.commands == (CommandRequest(LAND, "landing with PX4's land mode (attempt 1 of 6)"),)
    assert d.setpoint == Setpoint(PRELAND)  # streamed until PX4 takes the land command
    m.command_result(LAND, True, 2.5)
    assert rig.step(2.75, UNKNOWN, mode=4, sub=6) == Decision(None)
    assert m.state is State.LANDING  # AUTO.LAND after our own LAND_HERE is not a takeover
    d = rig.step(4.0, people((0.25, 0.0)), landed=1, pos=(0.0, 0.0, 0.0))
    assert kinds(d) == [DISARM] and causes(d) == ["touchdown"]
    d = rig.step(4.5, armed=False)
    assert m.state is State.LANDED and m.outcome == "landed" and d.setpoint is None


def test_unknown_feed_low_battery_land_refused_falls_back_to_holding() -> None:
    m = Mission(MissionConfig(unknown_lowbat_action=1, offboard_retries=0))
    rig = to_prelanding(m)
    rig.step(2.25, UNKNOWN)
    rig.step(2.5, UNKNOWN, battery=0.125)
    m.command_result(LAND, False, 2.75, "denied")
    d = rig.step(2.75, UNKNOWN)
    assert m.state is State.HOLD and causes(d) == ["command_failed", "land_command_refused"]
    d = rig.step(3.0, UNKNOWN)
    assert m.state is State.HOLD and d.commands == () and causes(d) == ["battery_low_feed_unknown"]


# ----------------------------------------------------------------------------------- RETREAT / HOVER
def test_retreat_then_hover_then_resume_after_the_dwell() -> None:
    m = Mission(MissionConfig())
    rig = to_prelanding(m)
    rig.step(2.25, people((1.0, 0.0)))
    d = rig.step(2.5, people((1.0, 0.0)), pos=RETREAT_PT)
    assert m.state is State.HOVER and d.setpoint == Setpoint(RETREAT_PT)
    assert [e.reason for e in d.events] == ["at the retreat point: hovering (0.25 s since the danger was seen)"]
    rig.step(3.0)
    rig.step(3.5, people((2.0, 0.0)))  # back in the zone: the dwell starts again
    rig.step(3.75)
    assert rig.step(4.5).events == () and m.state is State.HOVER
    d = rig.step(4.75)
    assert m.state is State.PRELANDING and d.setpoint == Setpoint(PRELAND)
    assert d.events[0].reason == "zone clear for 1.00 s: resuming pre-landing" and d.events[0].data["timer_s"] == 2.5


def test_hover_timeout_starts_the_emergency_landing() -> None:
    solver = FakeSolver(ok(-1.0, 0.0))
    m = Mission(MissionConfig(), solver=solver)
    rig = hovering(m)
    assert rig.step(17.25, people((1.0, 0.0))).events == ()  # exactly 15 s: not yet
    assert m.hover_time == 15.0
    d = rig.step(17.5, people((1.0, 0.0)))
    assert m.state is State.EMERGENCY_LANDING
    assert d.events[0].reason == "hovered 15.25 s > timeout 15 s with a person at 1.00 m: emergency landing"
    assert d.events[0].data["timer_s"] == 15.25 and len(solver.problems) == 1


def test_unknown_feed_while_hovering_keeps_the_timer_but_waits_for_a_known_feed() -> None:
    solver = FakeSolver(ok(-1.0, 0.0))
    m = Mission(MissionConfig(), solver=solver)
    rig = hovering(m)
    d = rig.step(10.0, UNKNOWN)
    assert [e.reason for e in d.events] == [
        "pad feed unknown (stale (0.8 s old)): keep hovering, the timer runs; an emergency landing waits for a known "
        "feed"]
    d = rig.step(20.0, UNKNOWN, battery=0.0625)
    assert m.state is State.HOVER and d == Decision(Setpoint(RETREAT_PT)) and solver.problems == []
    d = rig.step(20.5, people((1.0, 0.0)))
    assert m.state is State.EMERGENCY_LANDING
    assert causes(d) == ["feed_known", "battery_low", "spot_chosen"]


def test_low_battery_while_hovering_starts_the_emergency_landing() -> None:
    m = Mission(MissionConfig(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = hovering(m)
    d = rig.step(3.0, people((1.0, 0.0)), battery=0.125)
    assert m.state is State.EMERGENCY_LANDING
    assert d.events[0].reason == "battery low (12 %) while hovering with a person at 1.00 m: emergency landing"


# ----------------------------------------------------------------------------------- EMERGENCY_LANDING
def test_emergency_landing_flies_to_the_spot_and_lands_there() -> None:
    m = Mission(MissionConfig(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = hovering(m)
    assert rig.step(17.5, people((1.0, 0.0))).setpoint == Setpoint((-1.0, 0.0, -1.0))
    d = rig.step(18.0, people((1.0, 0.0)), pos=(-0.875, 0.0, -1.0))
    assert m.state is State.LANDING and d.events[0].reason == "above the emergency spot (-1.00, 0.00): descending"
    assert d.setpoint == Setpoint((-1.0, 0.0, -1.0), velocity=(0.0, 0.0, 0.5))
    assert rig.step(19.0, people((0.0, 0.0))).setpoint == Setpoint((-1.0, 0.0, -0.5), velocity=(0.0, 0.0, 0.5))
    assert m.state is State.LANDING  # the pad zone is not the spot's business: only r_danger around the spot
    d = rig.step(20.0, people((0.0, 0.0)), landed=1, pos=(-1.0, 0.0, 0.0))
    assert kinds(d) == [DISARM] and d.setpoint == Setpoint((-1.0, 0.0, 0.5))
    d = rig.step(20.5, armed=False)
    assert m.state is State.LANDED and m.target_spot == (-1.0, 0.0)


def test_infeasible_spot_hovers_in_place_and_resolves_at_most_once_a_second() -> None:
    other = "infeasible: something else"
    solver = FakeSolver(nope(), nope(), nope(other), ok(0.0, 1.0))
    m = Mission(MissionConfig(danger_margin=0.0), solver=solver)
    rig = hovering(m)
    d = rig.step(17.5, people((1.0, 0.0)), pos=(0.125, 0.0, -2.5))
    assert m.state is State.EMERGENCY_LANDING and m.outcome == "holding" and m.target_spot is None
    assert d.setpoint == Setpoint((0.125, 0.0, -2.5))
    assert d.events[1].reason == ("no feasible landing spot (infeasible: every point of the search disc lies within "
                                  "r_danger of a person): hovering here, re-solving at most every 1 s")
    assert rig.step(18.25, people((1.0, 0.0)), pos=(0.0, 0.0, -2.5)).events == ()
    assert len(solver.problems) == 1
    assert rig.step(18.5, people((1.0, 0.0))).events == ()  # solved again, same answer: no new event
    assert len(solver.problems) == 2
    assert causes(rig.step(19.5, people((1.0, 0.0)))) == ["spot_infeasible"]
    d = rig.step(20.5, people((1.0, 0.0)))
    assert causes(d) == ["spot_chosen"] and d.setpoint == Setpoint((0.0, 1.0, -1.0)) and m.outcome is None


def test_infeasible_spot_and_the_zone_clears_goes_back_to_prelanding() -> None:
    solver = FakeSolver(nope())
    m = Mission(MissionConfig(danger_margin=0.0), solver=solver)
    rig = hovering(m)
    rig.step(17.5, people((1.0, 0.0)))
    rig.step(18.0)
    assert rig.step(18.75).events == ()
    d = rig.step(19.0)
    assert m.state is State.PRELANDING and d.events[0].reason == ("zone clear for 1.00 s while no spot was found: "
                                                                  "back to pre-landing")
    assert len(solver.problems) == 1  # nobody in the zone: no solving


def test_unknown_feed_during_the_emergency_holds_then_replans() -> None:
    solver = FakeSolver(ok(-1.0, 0.0), ok(0.0, 1.0))
    m = Mission(MissionConfig(), solver=solver)
    rig = hovering(m)
    rig.step(17.5, people((1.0, 0.0)))
    d = rig.step(18.0, UNKNOWN, pos=(-0.5, 0.0, -0.75))
    assert m.state is State.HOLD and d.setpoint == Setpoint((-0.5, 0.0, -1.0))  # never lower than pre-landing
    d = rig.step(19.0, people((-1.0, 0.0)))
    assert m.state is State.EMERGENCY_LANDING and m.target_spot is None and d.setpoint == Setpoint((-0.5, 0.0, -1.0))
    d = rig.step(19.25, people((-1.0, 0.0)))
    assert causes(d) == ["spot_chosen"] and m.target_spot == (0.0, 1.0) and len(solver.problems) == 2


def test_person_reaching_the_spot_before_the_descent_replans() -> None:
    solver = FakeSolver(ok(-1.0, 0.0), ok(0.0, 1.0))
    m = Mission(MissionConfig(), solver=solver)
    rig = hovering(m)
    rig.step(17.5, people((1.0, 0.0)))
    d = rig.step(18.0, people((-0.75, 0.0)), pos=(-0.5, 0.0, -1.5))
    assert [e.reason for e in d.events] == ["person at 0.25 m from the spot, within 0.65 m: re-planning"]
    assert m.target_spot is None and d.setpoint == Setpoint((-0.5, 0.0, -1.5)) and len(solver.problems) == 1
    d = rig.step(18.5, people((-0.75, 0.0)))
    assert causes(d) == ["spot_chosen"] and d.setpoint == Setpoint((0.0, 1.0, -1.0))


# ------------------------------------------------------------------------------------------- LANDING
def landing_on_pad(mission: Mission) -> Rig:
    """LANDING on the pad from t=3.25 at the pre-landing point."""
    rig = to_prelanding(mission)
    rig.step(2.25)
    rig.step(3.25)
    assert mission.state is State.LANDING
    return rig


def test_descent_ramp_ends_below_the_ground_then_disarms() -> None:
    m = Mission(MissionConfig())
    rig = landing_on_pad(m)
    v = (0.0, 0.0, 0.5)
    assert rig.step(4.25, pos=(0.0, 0.0, -0.5)).setpoint == Setpoint((0.0, 0.0, -0.5), velocity=v)
    assert rig.step(5.25).setpoint == Setpoint((0.0, 0.0, 0.0), velocity=v)
    assert rig.step(6.25).setpoint == Setpoint((0.0, 0.0, 0.5))
    assert rig.step(9.0).setpoint == Setpoint((0.0, 0.0, 0.5))
    d = rig.step(9.5, people((1.0, 0.0)), landed=1, pos=(0.0, 0.0, 0.0))
    assert m.state is State.LANDING and d.commands == (CommandRequest(DISARM, "on the ground after landing "
                                                                              "(attempt 1 of 6)"),)
    assert d.setpoint == Setpoint((0.0, 0.0, 0.5)) and causes(d) == ["touchdown"]
    m.command_result(DISARM, False, 9.75, "denied")
    rig.step(9.75, mode=3)  # a mode change after our own touchdown is not a takeover
    assert m.state is State.LANDING
    assert kinds(rig.step(10.75)) == [DISARM]
    d = rig.step(11.0, armed=False)
    assert m.state is State.LANDED and d.setpoint is None and m.outcome == "landed"
    assert d.events[-1].reason == "disarmed on the ground: landed"
    assert rig.step(12.0, armed=True, mode=6) == Decision(None)


def test_person_during_the_pad_descent_aborts_climbs_then_retreats() -> None:
    m = Mission(MissionConfig(retreat_offset=(1.0, 0.0)))
    rig = landing_on_pad(m)
    d = rig.step(4.0, people((2.0, 0.0)), pos=(0.125, 0.0, -0.625))
    assert m.state is State.RETREAT and m.hover_time == 0.0
    assert d.events[0].reason == ("person at 2.00 m within r_scan 3 m during the descent: landing aborted, "
                                  "climbing back")
    assert d.setpoint == Setpoint((0.125, 0.0, -1.0))
    assert rig.step(4.5, people((2.0, 0.0)), pos=(0.125, 0.0, -0.75)).setpoint == Setpoint((0.125, 0.0, -1.0))
    assert rig.step(5.0, people((2.0, 0.0)), pos=(0.125, 0.0, -1.0)).setpoint == Setpoint((1.0, 0.0, -2.5))
    assert m.hover_time == 1.0


def test_person_reaching_the_spot_during_the_descent_climbs_and_replans() -> None:
    solver = FakeSolver(ok(-1.0, 0.0), nope(), ok(0.0, 1.0))
    m = Mission(MissionConfig(danger_margin=0.0), solver=solver)
    rig = descending_to_the_spot(m)
    assert m.state is State.LANDING
    d = rig.step(19.0, people((-1.25, 0.25)), pos=(-1.0, 0.0, -0.5))
    assert m.state is State.EMERGENCY_LANDING and m.outcome == "holding"
    assert d.events[0].reason == ("person at 0.35 m from the spot, within 0.5 m, during the descent: "
                                  "climbing and re-planning")
    assert d.setpoint == Setpoint((-1.0, 0.0, -1.0))  # infeasible: climb and hover
    rig.step(19.5, people((-1.25, 0.25)), pos=(-1.0, 0.0, -1.0))
    d = rig.step(20.0, people((-1.25, 0.25)))
    assert causes(d) == ["spot_chosen"] and d.setpoint == Setpoint((0.0, 1.0, -1.0))


def _descend_towards(m: Mission, walker) -> tuple[Rig, list[Decision]]:
    """Emergency spot (-1, 0) chosen at t=17.5, LANDING from t=18.0 at 0.5 m/s; one person whose
    position at t is ``walker(t)``; steps every 0.125 s until the state leaves LANDING or t=19.5."""
    rig = hovering(m)
    rig.step(17.5, people(walker(17.5)))
    rig.step(18.0, people(walker(18.0)), pos=(-1.0, 0.0, -1.0))
    assert m.state is State.LANDING
    decisions, t = [], 18.0
    while m.state is State.LANDING and t < 19.5:
        t += 0.125
        decisions.append(rig.step(t, people(walker(t)), pos=(-1.0, 0.0, -1.0 + 0.5 * (t - 18.0))))
    return rig, decisions


def test_person_heading_for_the_spot_during_the_descent_replans_before_they_reach_it() -> None:
    m = Mission(MissionConfig(danger_margin=0.0), solver=FakeSolver(ok(-1.0, 0.0), ok(0.0, 1.0)))
    _, decisions = _descend_towards(m, lambda t: (3.0 - 2.0 * (t - 17.5), 0.0))  # 2 m/s straight at it
    assert m.state is State.EMERGENCY_LANDING and len(decisions) == 3  # the first step with 5 samples
    (event,) = [e for e in decisions[-1].events if e.cause == "spot_approached"]
    assert event.reason == ("person heading for the spot at 2.0 m/s: within 0.00 m of it before touchdown in "
                            "1.6 s: climbing and re-planning")
    assert event.data["predicted_distance_m"] == 0.0 and event.data["to_touchdown_s"] == 1.625
    assert decisions[-1].setpoint == Setpoint((-1.0, 0.0, -1.0))  # climb first


def test_person_walking_past_the_spot_does_not_stop_the_descent() -> None:
    m = Mission(MissionConfig(danger_margin=0.0), solver=FakeSolver(ok(-1.0, 0.0)))
    _, decisions = _descend_towards(m, lambda t: (1.0, -1.0 + (t - 17.5)))  # 2 m abeam, 1 m/s eastwards
    assert m.state is State.LANDING and len(decisions) == 12
    assert not [e for d in decisions for e in d.events if e.cause in ("spot_approached", "spot_unsafe")]


def test_climb_comes_before_the_new_spot() -> None:
    solver = FakeSolver(ok(-1.0, 0.0), ok(0.0, 1.0))
    m = Mission(MissionConfig(), solver=solver)
    rig = descending_to_the_spot(m)
    d = rig.step(19.0, people((-1.25, 0.0)), pos=(-1.0, 0.0, -0.5))
    assert m.target_spot == (0.0, 1.0) and d.setpoint == Setpoint((-1.0, 0.0, -1.0))
    assert rig.step(19.5, people((-1.25, 0.0)), pos=(-1.0, 0.0, -1.0)).setpoint == Setpoint((0.0, 1.0, -1.0))


def test_unknown_feed_during_the_descent_stops_and_holds_above_the_target() -> None:
    m = Mission(MissionConfig())
    rig = landing_on_pad(m)
    d = rig.step(4.0, UNKNOWN, pos=(0.0, 0.0, -0.625))
    assert m.state is State.HOLD and d.setpoint == Setpoint(PRELAND)
    assert d.events[0].reason == ("pad feed unknown (stale (0.8 s old)) during the descent: stopping, climbing to the "
                                  "pre-landing height and holding")
    assert rig.step(4.5).events[0].reason == "pad feed known again: resuming PRELANDING"


# --------------------------------------------------------------------------- takeover, link, disarm
@pytest.mark.parametrize("where", ["takeoff", "prelanding", "hover", "landing"])
def test_pilot_takeover_is_never_fought(where: str) -> None:
    m = Mission(MissionConfig())
    rig = {"takeoff": launch, "prelanding": to_prelanding, "hover": hovering, "landing": landing_on_pad}[where](m)
    d = rig.step(30.0, mode=3)
    assert m.state is State.PILOT and m.outcome == "pilot" and d.setpoint is None and d.commands == ()
    assert d.events[-1].reason == ("main mode left OFFBOARD (now 3) while armed: the pilot or PX4 has control; "
                                   "no setpoint or command ever again")
    m.command_result(DISARM, True, 30.0)
    for t in (30.5, 31.0):
        assert rig.step(t, people((0.0, 0.0)), mode=6, battery=0.0) == Decision(None)


def test_px4_failsafe_land_mid_flight_counts_as_a_takeover() -> None:
    m = Mission(MissionConfig())
    rig = to_prelanding(m)
    rig.step(2.5, mode=4, sub=6)
    assert m.state is State.PILOT


def test_px4_link_loss_repeats_the_last_setpoint_and_decides_nothing() -> None:
    m = Mission(MissionConfig())
    rig = to_prelanding(m)
    rig.step(2.25)
    d = rig.step(2.5, people((1.0, 0.0)), connected=False)
    assert m.state is State.PRELANDING and d.setpoint == Setpoint(PRELAND) and causes(d) == ["px4_link_lost"]
    assert rig.step(3.0, people((1.0, 0.0)), pos=None, connected=True) == Decision(Setpoint(PRELAND))
    d = rig.step(3.5, people((1.0, 0.0)), pos=PRELAND)
    assert causes(d) == ["px4_link_back", "person_in_zone"] and m.state is State.RETREAT


def test_px4_link_loss_during_a_descent_stops_it_where_it_had_got_to() -> None:
    m = Mission(MissionConfig(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)
    ramp = rig.step(19.0, people((1.0, 0.0)), pos=(-1.0, 0.0, -0.5)).setpoint
    assert ramp == Setpoint((-1.0, 0.0, -0.5), velocity=(0.0, 0.0, 0.5))
    d = rig.step(19.5, people((1.0, 0.0)), connected=False)
    assert causes(d) == ["px4_link_lost"] and d.setpoint == Setpoint((-1.0, 0.0, -0.5))  # no feed-forward
    assert rig.step(20.0, people((1.0, 0.0))).setpoint == Setpoint((-1.0, 0.0, -0.5))
    assert m.state is State.LANDING
    d = rig.step(20.5, people((1.0, 0.0)), connected=True, pos=(-1.0, 0.0, -0.375))
    assert causes(d) == ["px4_link_back"]  # the ramp restarts where the vehicle is, not 1.5 s ahead
    assert d.setpoint == Setpoint((-1.0, 0.0, -0.375), velocity=(0.0, 0.0, 0.5))


def test_a_descent_in_ground_contact_is_committed() -> None:
    m = Mission(MissionConfig(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)
    unknown = FeedSnapshot(False, "stale (0.6 s old)")
    d = rig.step(19.875, unknown, pos=(-1.0, 0.0, -0.0625), vel=(0.0, 0.0, 0.03125))  # stopped by the ground
    assert m.state is State.LANDING and d.setpoint.velocity == (0.0, 0.0, 0.5)
    rig.step(19.9375, people((-1.25, 0.0)))  # someone at the spot: too late to climb out
    assert m.state is State.LANDING
    d = rig.step(20.0, unknown, vel=(0.0, 0.0, 0.5))  # still moving down: in the air (the estimate is low)
    assert m.state is State.HOLD and causes(d) == ["feed_unknown"]


def test_no_ground_contact_in_the_first_second_of_a_descent() -> None:
    m = Mission(MissionConfig(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)
    assert m.state is State.LANDING
    d = rig.step(18.5, FeedSnapshot(False, "no pad status"), pos=(-1.0, 0.0, -0.375))  # estimate low, at rest
    assert m.state is State.HOLD and causes(d) == ["feed_unknown"]


def test_disarmed_on_the_ground_after_a_descent_is_a_landing_wherever_the_mission_was() -> None:
    m = Mission(MissionConfig(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)
    rig.step(19.0, FeedSnapshot(False, "no pad status"), pos=(-1.0, 0.0, -0.5))
    assert m.state is State.HOLD
    d = rig.step(21.0, FeedSnapshot(False, "no pad status"), pos=(-1.0, 0.0, 0.0), landed=1, armed=False)
    assert m.state is State.LANDED and m.outcome == "landed"
    assert d.events[0].reason == ("disarmed on the ground during HOLD (PX4 disarms a vehicle that has landed): "
                                  "landed where it stands")


def test_disarmed_in_flight_aborts() -> None:
    m = Mission(MissionConfig())
    rig = to_prelanding(m)
    d = rig.step(2.5, armed=False)
    assert m.state is State.ABORTED and d.setpoint is None
    assert d.events[0].reason == "vehicle disarmed during PRELANDING (landed_state 2): stopping"


# ------------------------------------------------------------------------------- values and errors
def test_every_event_is_a_json_line() -> None:
    m = Mission(MissionConfig(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = hovering(m)
    rig.step(17.5, people((1.0, 0.0)))
    lines = [json.dumps(e.to_json_dict()) for e in m.events]
    assert json.loads(lines[-1])["data"]["spot"] == [-1.0, 0.0]
    assert [json.loads(line)["to"] for line in lines] == [
        "INIT", "TAKEOFF", "PRELANDING", "RETREAT", "HOVER", "EMERGENCY_LANDING", "EMERGENCY_LANDING"]


def test_bad_input_is_refused_with_a_reason() -> None:
    with pytest.raises(ValueError, match="r_search"):
        MissionConfig(r_search=4.0)
    with pytest.raises(ValueError, match="unknown_lowbat_action"):
        MissionConfig(unknown_lowbat_action=2)
    with pytest.raises(ValueError, match="waypoints\\[0\\]"):
        MissionConfig(waypoints=((1.0, 2.0),))
    with pytest.raises(ValueError, match="battery_remaining"):
        VehicleSnapshot(0.0, True, False, 4, 0, 1, None, None, 1.5)
    with pytest.raises(ValueError, match="landed_state"):
        VehicleSnapshot(0.0, True, False, 4, 0, 7, None, None, None)
    with pytest.raises(ValueError, match="position"):
        VehicleSnapshot(0.0, True, False, 4, 0, 1, (0.0, math.nan, 0.0), None, None)
    with pytest.raises(ValueError, match="needs a position"):
        Setpoint(None)
    with pytest.raises(ValueError, match="not JSON data"):
        Event(0.0, "INIT", "INIT", "x", {"bad": object()})
    with pytest.raises(ValueError, match="config"):
        Mission("not a config")  # type: ignore[arg-type]
    m = Mission(MissionConfig())
    rig = Rig(m)
    rig.step(5.0)
    with pytest.raises(ValueError, match="time went backwards"):
        rig.step(4.0)
    with pytest.raises(ValueError, match="kind"):
        m.command_result("arm", True, 5.0)  # type: ignore[arg-type]


def test_real_optimizer_gives_a_safe_spot() -> None:
    m = Mission(MissionConfig())
    rig = to_prelanding(m)
    crowd = ((0.5, 0.0), (0.0, 0.75), (-2.0, -2.0))
    rig.step(2.25, people(*crowd), battery=0.125)
    spot = m.target_spot
    assert m.state is State.EMERGENCY_LANDING and spot is not None and m.landing_solution is not None
    assert m.landing_solution.feasible
    assert math.hypot(*spot) <= 1.0 + 1e-6
    assert min(math.hypot(spot[0] - n, spot[1] - e) for n, e in crowd) >= 0.5 - 1e-6


# ------------------------------------------------------------------- hover time and spot margin
def test_hover_time_adds_up_over_a_person_who_keeps_coming_back() -> None:
    """A person at the edge of the zone who leaves and returns must not restart the timeout for ever."""
    solver = FakeSolver(ok(-1.0, 0.0))
    m = Mission(MissionConfig(hover_timeout_s=5.0), solver=solver)
    rig = hovering(m)  # RETREAT at 2.25, HOVER at 2.5
    rig.step(5.0, people((1.0, 0.0)), pos=RETREAT_PT)
    rig.step(5.5, CLEAR, pos=RETREAT_PT)
    d = rig.step(6.5, CLEAR, pos=RETREAT_PT)  # clear for 1 s: resume after 4.25 s of hovering
    assert m.state is State.PRELANDING and d.events[0].data["hovered_s"] == 4.25
    d = rig.step(7.0, people((2.5, 0.0)), pos=PRELAND)
    assert m.state is State.RETREAT and m.hover_time == 4.25  # the timer goes on, it does not restart
    rig.step(7.5, people((2.5, 0.0)), pos=RETREAT_PT)
    d = rig.step(8.0, people((2.5, 0.0)), pos=RETREAT_PT)
    assert m.state is State.EMERGENCY_LANDING and causes(d)[0] == "hover_timeout"


def test_person_back_after_the_timeout_has_run_out_gives_an_emergency_landing_at_once() -> None:
    m = Mission(MissionConfig(hover_timeout_s=1.0), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = hovering(m)
    rig.step(3.2, CLEAR, pos=RETREAT_PT)
    rig.step(4.2, CLEAR, pos=RETREAT_PT)  # 1.95 s hovered in all, then clear for 1 s
    assert m.state is State.PRELANDING
    d = rig.step(4.5, people((2.0, 0.0)), pos=PRELAND)
    assert m.state is State.EMERGENCY_LANDING and causes(d)[0] == "hover_timeout"
    assert "again after hovering 1.95 s in all" in d.events[0].reason


def test_spot_is_planned_with_the_margin_and_without_it_only_when_there_is_no_room() -> None:
    solver = FakeSolver(nope(), ok(-1.0, 0.0))
    m = Mission(MissionConfig(hover_timeout_s=0.1, danger_margin=0.4), solver=solver)
    hovering(m).step(3.0, people((1.0, 0.0)), pos=RETREAT_PT)
    assert [p.r_danger for p in solver.problems] == [0.9, 0.5]
    assert m.target_spot == (-1.0, 0.0)
    roomy = FakeSolver(ok(-1.0, 0.0))
    m2 = Mission(MissionConfig(hover_timeout_s=0.1, danger_margin=0.4), solver=roomy)
    rig = hovering(m2)
    rig.step(3.0, people((1.0, 0.0)), pos=RETREAT_PT)
    assert [p.r_danger for p in roomy.problems] == [0.9]
    d = rig.step(3.05, people((1.0, 0.0), (-1.0, 0.65)), pos=RETREAT_PT)  # 0.65 m from the spot: inside 0.5 + 0.2
    assert causes(d) == ["spot_unsafe"] and "within 0.7 m" in d.events[0].reason
