"""The paper's Algorithm 1 as written, on a fake clock; the shared plumbing against ``Mission``."""

from __future__ import annotations

import math

import pytest

from air.landing_optimizer import LandingProblem
from air.mission import Mission
from air.mission_types import CommandRequest, Decision, FeedSnapshot, Person, Setpoint, State
from air.paper_mission import PaperMission
from tests.mission_rig import (
    DISARM,
    LAND,
    PRELAND,
    RETREAT_PT,
    UNKNOWN,
    FakeSolver,
    Rig,
    causes,
    config,
    kinds,
    launch,
    nope,
    ok,
    people,
    to_prelanding,
)


def test_clear_prelanding_lands_at_once_with_the_land_command() -> None:
    m = PaperMission(config())
    rig = to_prelanding(m)
    d = rig.step(2.25, people(seq=1))
    assert m.state is State.LANDING and d.setpoint is None
    assert [e.reason for e in d.events] == ["pre-landing point reached with no EMERGENCY: land command"]
    assert d.commands == (CommandRequest(LAND, "landing with PX4's land mode (attempt 1 of 6)"),)
    m.command_result(LAND, True, 2.25)
    d = rig.step(2.5, people((0.25, 0.0), seq=2), mode=4, sub=6)  # the callback still runs, nobody is watched
    assert d.setpoint is None and d.commands == () and causes(d) == ["emergency_set"]
    assert m.state is State.LANDING and m.emergency
    d = rig.step(4.0, landed=1, pos=(0.0, 0.0, 0.0))
    assert kinds(d) == [DISARM] and d.setpoint is None
    rig.step(4.5, armed=False)
    assert m.state is State.LANDED and m.outcome == "landed"


def test_unknown_feed_counts_as_nobody() -> None:
    m = PaperMission(config())
    rig = to_prelanding(m)
    before = m.messages
    rig.step(2.25, FeedSnapshot(False, "unsigned", (Person(0.25, 0.0),), frame_seq=5))
    assert m.state is State.LANDING and not m.emergency and m.messages == before


def test_danger_counter_counts_each_new_frame_once_from_the_start() -> None:
    m = PaperMission(config())
    rig = Rig(m)
    rig.step(0.0, people((1.0, 0.0), seq=7), connected=False)  # no camera position yet: dropped
    assert m.messages == 0
    rig.step(0.0625, people((1.0, 0.0), seq=7), connected=True)  # finds the camera position after the callback
    assert m.messages == 0
    rig.step(0.125, people((1.0, 0.0), seq=7))
    assert (m.messages, m.danger_counter, m.emergency, m.state) == (1, 1, True, State.INIT)
    for t in (0.25, 0.375):
        rig.step(t, people((1.0, 0.0), seq=7))
    assert (m.messages, m.danger_counter) == (1, 1)
    rig.step(0.5, people((1.0, 0.0), seq=8))
    rig.step(0.625, FeedSnapshot(False, "stale (0.8 s old)", (Person(1.0, 0.0),), frame_seq=9))
    rig.step(0.75, people((3.25, 0.0), seq=10))
    rig.step(0.875, people((3.0, 0.0), seq=None))
    rig.step(1.0, people((3.0, 0.0), seq=None))
    assert (m.messages, m.danger_counter) == (5, 4)
    assert [e.cause for e in m.events] == ["stream_start", "emergency_set"]


def test_emergency_seen_during_takeoff_sends_it_to_hover_for_good() -> None:
    m = PaperMission(config())
    rig = launch(m)
    d = rig.step(1.75, people((1.0, 0.0), seq=1), pos=(0.0, 0.0, -0.5), landed=3)
    assert m.state is State.TAKEOFF
    assert [e.reason for e in d.events] == ["person at 1.00 m within r_s 3 m: EMERGENCY set (never cleared)"]
    rig.step(2.0, people(seq=2), pos=(0.0, 0.0, -2.5), landed=2)
    assert m.state is State.PRELANDING
    d = rig.step(2.25, people(seq=3), pos=PRELAND)
    assert m.state is State.RETREAT and d.setpoint == Setpoint(RETREAT_PT)
    assert [e.reason for e in d.events] == ["EMERGENCY is set: to the retreat point to hover and wait"]
    d = rig.step(2.5, people(seq=4), pos=RETREAT_PT)
    assert m.state is State.HOVER
    assert [e.reason for e in d.events] == ["at the retreat point: hovering until the danger counter reaches 300 "
                                            "(now 1)"]
    for seq, t in enumerate((10.0, 100.0, 1000.0), start=5):
        assert rig.step(t, people(seq=seq)) == Decision(Setpoint(RETREAT_PT))
    assert m.state is State.HOVER and m.outcome is None and m.danger_counter == 1


def test_threshold_calls_the_optimizer_once_and_nobody_is_watched_after() -> None:
    solver = FakeSolver(ok(-0.75, 0.5))
    m = PaperMission(config(danger_threshold=3), solver=solver)
    rig = to_prelanding(m)
    crowd = ((1.0, 0.0), (4.0, 0.0))
    rig.step(2.25, people(*crowd, seq=1))
    assert m.state is State.RETREAT
    rig.step(2.5, people(*crowd, seq=2), pos=RETREAT_PT)
    assert m.state is State.HOVER
    d = rig.step(2.75, people(*crowd, seq=3))
    assert solver.problems == [LandingProblem(((1.0, 0.0),), (0.0, 0.0), 1.0, 0.5, 3.0, 1.0)]
    assert [e.reason for e in d.events] == [
        "danger counter reached 3: optimizer called once, spot (-0.75, 0.50); EMERGENCY_LANDING set",
        "EMERGENCY_LANDING is set: flying to the shifted pre-landing point (-0.75, 0.50)",
    ]
    assert m.state is State.EMERGENCY_LANDING and m.emergency_landing and m.target_spot == (-0.75, 0.5)
    assert d.setpoint == Setpoint((-0.75, 0.5, -1.0)) and m.landing_point() == (-0.75, 0.5, -1.0)
    for seq, t in enumerate((3.0, 3.25, 3.5), start=4):
        assert rig.step(t, people((-0.75, 0.5), seq=seq), pos=(0.0, 0.0, -2.0)).events == ()
    d = rig.step(3.75, people((-0.75, 0.5), seq=8), pos=(-0.75, 0.5, -1.0))
    assert m.state is State.LANDING and kinds(d) == [LAND] and d.setpoint is None
    assert len(solver.problems) == 1 and m.danger_counter == 7


def test_no_spot_from_the_optimizer_leaves_the_landing_point_above_the_pad() -> None:
    m = PaperMission(config(danger_threshold=1), solver=FakeSolver(nope("infeasible: paper single start ends "
                                                                               "0.1 m outside a constraint")))
    rig = to_prelanding(m)
    d = rig.step(2.25, people((0.25, 0.0), seq=1))
    assert causes(d) == ["emergency_set", "emergency_landing_set", "emergency_landing"]
    assert d.events[1].reason == ("danger counter reached 1: optimizer called once, no spot (infeasible: paper single "
                                  "start ends 0.1 m outside a constraint): pre-landing point left above the pad; "
                                  "EMERGENCY_LANDING set")
    assert m.state is State.EMERGENCY_LANDING and m.target_spot is None and m.landing_point() == PRELAND
    rig.step(2.5, people((0.25, 0.0), seq=2))
    assert m.state is State.LANDING


def test_threshold_reached_during_the_mission_goes_straight_to_the_shifted_point() -> None:
    solver = FakeSolver(ok(0.0, -1.0))
    m = PaperMission(config(danger_threshold=2), solver=solver)
    rig = launch(m)
    rig.step(1.625, people((2.0, 0.0), seq=1), pos=(0.0, 0.0, -0.5), landed=3)
    d = rig.step(1.75, people((2.0, 0.0), seq=2))
    assert m.state is State.TAKEOFF and causes(d) == ["emergency_landing_set"]
    rig.step(2.0, people(seq=3), pos=(0.0, 0.0, -2.5), landed=2)
    d = rig.step(2.25, people(seq=4))
    assert m.state is State.EMERGENCY_LANDING and d.setpoint == Setpoint((0.0, -1.0, -1.0))


def test_low_battery_cuts_the_mission_short_as_the_text_says() -> None:
    m = PaperMission(config(waypoints=((5.0, 0.0, -3.0),)))
    rig = launch(m)
    rig.step(2.0, pos=(0.0, 0.0, -2.5), landed=2)
    d = rig.step(2.5, battery=0.0625, low=True)
    assert m.state is State.PRELANDING and causes(d) == ["battery_low"]


def test_low_battery_with_emergency_set_calls_the_optimizer_at_once() -> None:
    solver = FakeSolver(ok(-0.75, 0.5))
    m = PaperMission(config(), solver=solver)
    rig = launch(m)
    rig.step(1.75, people((1.0, 0.0), seq=1), pos=(0.0, 0.0, -0.5), landed=3)
    rig.step(2.0, people((1.0, 0.0), seq=2), pos=(0.0, 0.0, -2.5), landed=2)
    rig.step(2.25, people((1.0, 0.0), seq=3), pos=PRELAND)
    assert m.state is State.RETREAT and not m.emergency_landing
    d = rig.step(2.5, people((1.0, 0.0), seq=4), pos=RETREAT_PT, battery=0.0625, low=True)
    assert m.emergency_landing and causes(d) == ["emergency_landing_set", "emergency_landing"]
    assert m.state is State.EMERGENCY_LANDING and len(solver.problems) == 1


def test_land_command_refused_is_retried_then_holds() -> None:
    m = PaperMission(config(offboard_retries=1))
    rig = to_prelanding(m)
    rig.step(2.25)
    m.command_result(LAND, False, 2.5, "denied")
    assert rig.step(2.5).commands == ()
    assert kinds(rig.step(3.5)) == [LAND]
    m.command_result(LAND, False, 3.75, "denied")
    d = rig.step(3.75)
    assert m.state is State.HOLD and m.outcome == "holding" and d.setpoint == Setpoint(PRELAND)
    assert d.events[-1].reason == "LAND_HERE not accepted after 2 tries (denied): holding here; PX4's own failsafes act"


def test_default_solver_is_the_papers_single_start() -> None:
    m = PaperMission(config(danger_threshold=1))
    rig = to_prelanding(m)
    rig.step(2.25, people((0.5, 0.0), seq=1))
    solution = m.landing_solution
    assert solution is not None and solution.starts == 1 and m.emergency_landing
    if solution.spot is None:
        assert m.landing_point() == PRELAND
    else:
        assert math.isclose(m.landing_point()[0], solution.spot[0]) and m.landing_point()[2] == -1.0
        assert math.hypot(*solution.spot) <= 1.0 + 1e-6


@pytest.mark.parametrize("cls", [Mission, PaperMission])
def test_both_variants_share_init_and_takeover(cls: type) -> None:
    m = cls(config())
    rig = launch(m)
    assert [(e.state_from, e.state_to, e.cause) for e in m.events] == [
        ("INIT", "INIT", "stream_start"), ("INIT", "TAKEOFF", "armed")]
    rig.step(2.0, pos=(0.0, 0.0, -2.5), landed=2)
    d = rig.step(2.25, UNKNOWN, mode=3)
    assert m.state is State.PILOT and d == Decision(None, (), d.events) and m.outcome == "pilot"
    assert rig.step(2.5, mode=6) == Decision(None)
