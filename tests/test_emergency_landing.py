"""The emergency landing: the spot chosen (with the margin when there is room), flown to and landed on;
re-planned when someone comes near it; hovering when there is no feasible spot."""

from __future__ import annotations

import math

from air.landing_spot import search_radii
from air.mission import Mission
from air.mission_types import Setpoint, State
from tests.mission_rig import (
    DISARM,
    RETREAT_PT,
    UNKNOWN,
    FakeSolver,
    causes,
    config,
    hovering,
    kinds,
    nope,
    ok,
    people,
    to_prelanding,
)


def test_emergency_landing_flies_to_the_spot_and_lands_there() -> None:
    m = Mission(config(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = hovering(m)
    assert rig.step(17.5, people((1.0, 0.0))).setpoint == Setpoint((-1.0, 0.0, -2.5), pad_relative=True)  # at the safe height
    d = rig.step(18.0, people((1.0, 0.0)), pos=(-0.875, 0.0, -2.5))
    assert m.state is State.LANDING and d.events[0].reason == ("above the emergency spot (-1.00, 0.00) at the safe "
                                                               "height: descending")
    down = {"velocity": (0.0, 0.0, 0.5), "down_by_velocity": True, "pad_relative": True}
    assert d.setpoint == Setpoint((-1.0, 0.0, -2.5), **down)
    assert rig.step(21.0, people((0.0, 0.0)), pos=(-1.0, 0.0, -1.0)).setpoint == Setpoint((-1.0, 0.0, -1.0), **down)
    assert m.state is State.LANDING  # the pad zone is not the spot's business: only r_danger around the spot
    d = rig.step(23.0, people((0.0, 0.0)), landed=1, pos=(-1.0, 0.0, 0.0))
    assert kinds(d) == [DISARM] and d.setpoint == Setpoint((-1.0, 0.0, 0.0), **down)  # never below the ground
    d = rig.step(23.5, armed=False)
    assert m.state is State.LANDED and m.target_spot == (-1.0, 0.0)


def test_infeasible_spot_hovers_in_place_and_resolves_at_most_once_a_second() -> None:
    other = "infeasible: something else"
    solver = FakeSolver(nope(), nope(), nope(other), ok(0.0, 1.0))
    m = Mission(config(danger_margin=0.0), solver=solver)
    rig = hovering(m)
    d = rig.step(17.5, people((1.0, 0.0)), pos=(0.125, 0.0, -2.5))
    assert m.state is State.EMERGENCY_LANDING and m.outcome == "holding" and m.target_spot is None
    assert d.setpoint == Setpoint((0.125, 0.0, -2.5))
    # 0.125 m off the hover point held since 2.25 s: PX4's hold swing joins the margin (air.hold_watch)
    assert d.events[1].reason == ("no feasible landing spot 0.62 m from everyone within 1 m of the pad (infeasible: "
                                  "every point of the "
                                  "search disc lies within r_danger of a person): hovering at the safe height, "
                                  "re-solving at most every 1 s")
    assert rig.step(18.25, people((1.0, 0.0)), pos=(0.0, 0.0, -2.5)).events == ()
    assert len(solver.problems) == 1
    assert rig.step(18.5, people((1.0, 0.0))).events == ()  # solved again, same answer: no new event
    assert len(solver.problems) == 2
    assert causes(rig.step(19.5, people((1.0, 0.0)))) == ["spot_infeasible"]
    d = rig.step(20.5, people((1.0, 0.0)))
    assert causes(d) == ["spot_chosen"] and d.setpoint == Setpoint((0.0, 1.0, -2.5), pad_relative=True) and m.outcome is None


def test_infeasible_spot_and_the_zone_clears_goes_back_to_prelanding() -> None:
    solver = FakeSolver(nope())
    m = Mission(config(danger_margin=0.0), solver=solver)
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
    m = Mission(config(), solver=solver)
    rig = hovering(m)
    rig.step(17.5, people((1.0, 0.0)))
    d = rig.step(18.0, UNKNOWN, pos=(-0.5, 0.0, -0.75))
    assert m.state is State.HOLD and d.setpoint == Setpoint((-0.5, 0.0, -2.5))  # never lower than the safe height
    d = rig.step(19.0, people((-1.0, 0.0)), pos=(-0.5, 0.0, -2.5))
    assert m.state is State.EMERGENCY_LANDING and m.target_spot is None and d.setpoint == Setpoint((-0.5, 0.0, -2.5))
    d = rig.step(19.25, people((-1.0, 0.0)))
    assert causes(d) == ["spot_chosen"] and m.target_spot == (0.0, 1.0) and len(solver.problems) == 2


def test_person_reaching_the_spot_before_the_descent_replans() -> None:
    solver = FakeSolver(ok(-1.0, 0.0), ok(0.0, 1.0))
    m = Mission(config(), solver=solver)
    rig = hovering(m)
    rig.step(17.5, people((1.0, 0.0)))
    d = rig.step(18.0, people((-0.75, 0.0)), pos=(-0.5, 0.0, -1.5))
    assert [e.reason for e in d.events] == ["person at 0.25 m from the spot, within 0.65 m: re-planning"]
    assert m.target_spot is None and d.setpoint == Setpoint((-0.5, 0.0, -2.5)) and len(solver.problems) == 1
    d = rig.step(18.5, people((-0.75, 0.0)), pos=(-0.5, 0.0, -2.5))  # climbed back: now re-planned
    assert causes(d) == ["spot_chosen"] and d.setpoint == Setpoint((0.0, 1.0, -2.5), pad_relative=True)


def test_real_optimizer_gives_a_safe_spot() -> None:
    m = Mission(config())
    rig = to_prelanding(m)
    crowd = ((0.5, 0.0), (0.0, 0.75), (-2.0, -2.0))
    rig.step(2.25, people(*crowd), battery=0.125)
    assert m.state is State.EMERGENCY_LANDING and m.target_spot is None  # climbing to the safe height first
    rig.step(2.5, people(*crowd), pos=RETREAT_PT)
    spot = m.target_spot
    assert m.state is State.EMERGENCY_LANDING and spot is not None and m.landing_solution is not None
    assert m.landing_solution.feasible
    assert math.hypot(*spot) <= 1.0 + 1e-6
    assert min(math.hypot(spot[0] - n, spot[1] - e) for n, e in crowd) >= 0.8 - 1e-6  # r_danger + the margin


def test_spot_keeps_the_margin_or_there_is_none() -> None:
    solver = FakeSolver(nope(), ok(-1.0, 0.0))
    m = Mission(config(hover_timeout_s=0.1, danger_margin=0.4), solver=solver)
    hovering(m).step(3.0, people((1.0, 0.0)), pos=RETREAT_PT)
    assert [p.r_danger for p in solver.problems] == [0.9]  # never r_danger alone
    assert m.target_spot is None and m.outcome == "holding"
    roomy = FakeSolver(ok(-1.0, 0.0))
    m2 = Mission(config(hover_timeout_s=0.1, danger_margin=0.4), solver=roomy)
    rig = hovering(m2)
    rig.step(3.0, people((1.0, 0.0)), pos=RETREAT_PT)
    assert [p.r_danger for p in roomy.problems] == [0.9]
    d = rig.step(3.05, people((1.0, 0.0), (-1.0, 0.65)), pos=RETREAT_PT)  # 0.65 m from the spot: inside 0.5 + 0.2
    assert causes(d) == ["spot_unsafe"] and "within 0.7 m" in d.events[0].reason


def test_nothing_within_r_search_widens_the_search_in_steps_to_the_scan_radius() -> None:
    solver = FakeSolver(nope(), nope(), ok(0.0, 2.75))
    m = Mission(config(emergency_search_max=3.0), solver=solver)
    rig = hovering(m)
    d = rig.step(17.5, people((1.0, 0.0)))
    assert [p.r_search for p in solver.problems] == [1.0, 2.0, 3.0] and m.target_spot == (0.0, 2.75)
    assert d.events[1].reason == ("landing spot (0.00, 2.75) chosen: optimum on the search rim (nothing fitted "
                                  "within 1 m of the pad: searched 3 m)")
    assert d.events[1].data["search_radius_m"] == 3.0


def test_search_radii_step_by_r_search_up_to_the_cap_and_never_past_the_scan_radius() -> None:
    assert search_radii(config(emergency_search_max=3.0)) == (2.0, 3.0)
    assert search_radii(config(emergency_search_max=2.5)) == (2.0, 2.5)
    assert search_radii(config(emergency_search_max=8.0)) == (2.0, 3.0)  # r_scan 3 m: the camera's word ends there
    assert search_radii(config(emergency_search_max=1.0)) == ()
    assert search_radii(config(emergency_search_max=0.5)) == ()
