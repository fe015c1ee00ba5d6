"""The landing zone, transition by transition: pre-landing, retreat and hover (the clear dwell, the hover
timeout over several retreats), and HOLD on an unknown feed."""

from __future__ import annotations

from air.landing_optimizer import LandingProblem
from air.mission import Mission
from air.mission_types import CommandRequest, Decision, Event, Setpoint, State
from tests.mission_rig import (
    CLEAR,
    DISARM,
    LAND,
    PRELAND,
    RETREAT_PT,
    UNKNOWN,
    FakeSolver,
    causes,
    config,
    hovering,
    kinds,
    ok,
    people,
    to_prelanding,
)


def test_prelanding_lands_after_the_clear_dwell_at_the_point() -> None:
    m = Mission(config())
    rig = to_prelanding(m)
    assert rig.step(2.25).setpoint == Setpoint(PRELAND, pad_relative=True)
    assert m.state is State.PRELANDING and rig.step(3.0).events == ()
    d = rig.step(3.25)
    assert m.state is State.LANDING
    assert d.events == (Event(3.25, "PRELANDING", "LANDING", "zone clear for 1.00 s at the pre-landing point: "
                              "landing on the pad", {"feed_known": True, "persons": 0, "in_zone": 0, "clear_s": 1.0,
                                                     "target": [0.0, 0.0]}, "zone_clear"),)
    assert d.setpoint == Setpoint(PRELAND, velocity=(0.0, 0.0, 0.5), down_by_velocity=True, pad_relative=True)


def test_prelanding_waits_to_be_at_the_point() -> None:
    m = Mission(config())
    rig = to_prelanding(m)
    rig.step(2.25, pos=(0.0, 0.0, -2.0))
    assert rig.step(3.5).events == () and m.state is State.PRELANDING
    d = rig.step(3.75, pos=(0.0, 0.125, -1.0))
    assert m.state is State.LANDING and d.events[0].reason.startswith("zone clear for 1.50 s")


def test_person_outside_the_scan_zone_is_ignored_and_inside_retreats() -> None:
    m = Mission(config(retreat_offset=(1.0, -1.0), retreat_alt=3.0))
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
    m = Mission(config(), solver=solver)
    rig = to_prelanding(m)
    d = rig.step(2.25, people((0.5, 0.0), (4.0, 4.0)), battery=0.125)
    assert m.state is State.EMERGENCY_LANDING
    assert [(e.state_to, e.reason) for e in d.events] == [
        ("EMERGENCY_LANDING", "person at 0.50 m within r_scan 3 m and battery low (12 %): emergency landing without "
                              "hovering"),
    ]
    assert d.setpoint == Setpoint((0.0, 0.0, -2.5)) and solver.problems == []  # the safe height first
    d = rig.step(2.5, people((0.5, 0.0), (4.0, 4.0)), pos=RETREAT_PT)
    assert [(e.state_to, e.reason) for e in d.events] == [
        ("EMERGENCY_LANDING", "landing spot (-1.00, 0.00) chosen: optimum on the search rim"),
    ]
    assert solver.problems == [LandingProblem(((0.5, 0.0), (4.0, 4.0)), (0.0, 0.0), 1.0, 0.8, 3.0, 1.0)]  # r_d + margin
    assert d.setpoint == Setpoint((-1.0, 0.0, -2.5), pad_relative=True) and m.target_spot == (-1.0, 0.0)
    assert m.landing_solution == ok(-1.0, 0.0)


def test_unknown_feed_holds_above_the_pad_at_the_safe_height_then_resumes() -> None:
    m = Mission(config())
    rig = to_prelanding(m)
    rig.step(2.25)
    d = rig.step(2.5, UNKNOWN)
    assert m.state is State.HOLD and m.outcome == "holding" and d.setpoint == Setpoint(RETREAT_PT)
    assert [e.reason for e in d.events] == [
        "pad feed unknown (stale (0.8 s old)): holding above the pad at the safe height, not descending"]
    assert rig.step(5.0, UNKNOWN).setpoint == Setpoint(RETREAT_PT)
    d = rig.step(5.25)
    assert m.state is State.PRELANDING and [e.reason for e in d.events] == ["pad feed known: resuming PRELANDING"]
    rig.step(5.5)
    assert rig.step(6.25).events == ()  # the dwell starts again after the unknown spell
    assert m.state is State.PRELANDING
    rig.step(6.5)
    assert m.state is State.LANDING


def test_unknown_feed_with_low_battery_keeps_holding_by_default() -> None:
    m = Mission(config())
    rig = to_prelanding(m)
    rig.step(2.25, UNKNOWN)
    d = rig.step(2.5, UNKNOWN, battery=0.125)
    assert [e.reason for e in d.events] == [
        "battery low (12 %) with the pad feed unknown: holding; PX4's battery failsafe acts"]
    assert rig.step(3.0, UNKNOWN) == Decision(Setpoint(RETREAT_PT))
    assert m.state is State.HOLD


def test_unknown_feed_with_low_battery_lands_on_the_pad_when_asked() -> None:
    m = Mission(config(unknown_lowbat_action=1))
    rig = to_prelanding(m)
    rig.step(2.25, UNKNOWN)
    d = rig.step(2.5, UNKNOWN, battery=0.125, pos=RETREAT_PT)  # at the hold point above the pad
    assert m.state is State.LANDING
    assert [e.reason for e in d.events] == [
        "battery low (12 %) with the pad feed unknown (stale (0.8 s old)): landing on the pad with PX4's land mode"]
    assert d.commands == (CommandRequest(LAND, "landing with PX4's land mode (attempt 1 of 6)"),)
    assert d.setpoint == Setpoint(RETREAT_PT)  # streamed until PX4 takes the land command
    m.command_result(LAND, True, 2.5)
    assert rig.step(2.75, UNKNOWN, mode=4, sub=6) == Decision(None)
    assert m.state is State.LANDING  # AUTO.LAND after our own LAND_HERE is not a takeover
    d = rig.step(4.0, people((0.25, 0.0)), landed=1, pos=(0.0, 0.0, 0.0))
    assert kinds(d) == [DISARM] and causes(d) == ["touchdown"]
    d = rig.step(4.5, armed=False)
    assert m.state is State.LANDED and m.outcome == "landed" and d.setpoint is None


def test_unknown_feed_low_battery_land_refused_falls_back_to_holding() -> None:
    m = Mission(config(unknown_lowbat_action=1, offboard_retries=0))
    rig = to_prelanding(m)
    rig.step(2.25, UNKNOWN)
    rig.step(2.5, UNKNOWN, battery=0.125, pos=RETREAT_PT)
    m.command_result(LAND, False, 2.75, "denied")
    d = rig.step(2.75, UNKNOWN)
    assert m.state is State.HOLD and causes(d) == ["command_failed", "land_command_refused"]
    d = rig.step(3.0, UNKNOWN)
    assert m.state is State.HOLD and d.commands == () and causes(d) == ["battery_low_feed_unknown"]


def test_retreat_then_hover_then_resume_after_the_dwell() -> None:
    m = Mission(config())
    rig = to_prelanding(m)
    rig.step(2.25, people((1.0, 0.0)))
    d = rig.step(2.5, people((1.0, 0.0)), pos=RETREAT_PT)
    assert m.state is State.HOVER and d.setpoint == Setpoint(RETREAT_PT)
    assert [e.reason for e in d.events] == ["at the retreat point: hovering (0.00 s hovered before in this approach)"]
    rig.step(3.0)
    rig.step(3.5, people((2.0, 0.0)))  # back in the zone: the dwell starts again
    rig.step(3.75)
    assert rig.step(4.5).events == () and m.state is State.HOVER
    d = rig.step(4.75)
    assert m.state is State.PRELANDING and d.setpoint == Setpoint(PRELAND, pad_relative=True)
    assert d.events[0].reason == "zone clear for 1.00 s: resuming pre-landing" and d.events[0].data["timer_s"] == 2.25


def test_a_wandering_hold_near_the_retreat_point_counts_as_there_after_two_seconds() -> None:
    """PX4's hold may circle 0.5-0.9 m from its setpoint for many seconds (PX4 SITL): within 1 m of
    the retreat point for 2 s is hovering there; 1.2 m away is not."""
    m = Mission(config())
    rig = to_prelanding(m)
    rig.step(2.25, people((1.0, 0.0)))
    assert m.state is State.RETREAT
    near = (RETREAT_PT[0] + 0.7, RETREAT_PT[1], RETREAT_PT[2])
    far = (RETREAT_PT[0] + 1.2, RETREAT_PT[1], RETREAT_PT[2])
    for k in range(8):
        rig.step(2.5 + 0.25 * k, people((1.0, 0.0)), pos=near)
    assert m.state is State.RETREAT  # 1.75 s near
    d = rig.step(4.5, people((1.0, 0.0)), pos=near)
    assert m.state is State.HOVER and d.events[0].reason.startswith("at the retreat point: hovering")
    m2 = Mission(config())
    rig2 = to_prelanding(m2)
    rig2.step(2.25, people((1.0, 0.0)))
    for k in range(20):
        rig2.step(2.5 + 0.25 * k, people((1.0, 0.0)), pos=far)
    assert m2.state is State.RETREAT


def test_hover_timeout_starts_the_emergency_landing() -> None:
    solver = FakeSolver(ok(-1.0, 0.0))
    m = Mission(config(), solver=solver)
    rig = hovering(m)
    assert rig.step(17.25, people((1.0, 0.0))).events == ()  # exactly 15 s: not yet
    assert m.hover_time == 15.0
    d = rig.step(17.5, people((1.0, 0.0)))
    assert m.state is State.EMERGENCY_LANDING
    assert d.events[0].reason == "hovered 15.25 s > timeout 15 s with a person at 1.00 m: emergency landing"
    assert d.events[0].data["timer_s"] == 15.25 and len(solver.problems) == 1


def test_unknown_feed_while_hovering_keeps_the_timer_but_waits_for_a_known_feed() -> None:
    solver = FakeSolver(ok(-1.0, 0.0))
    m = Mission(config(), solver=solver)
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
    m = Mission(config(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = hovering(m)
    d = rig.step(3.0, people((1.0, 0.0)), battery=0.125)
    assert m.state is State.EMERGENCY_LANDING
    assert d.events[0].reason == "battery low (12 %) while hovering with a person at 1.00 m: emergency landing"


def test_hover_time_adds_up_over_a_person_who_keeps_coming_back() -> None:
    """A person at the edge of the zone who leaves and returns must not restart the timeout for ever."""
    solver = FakeSolver(ok(-1.0, 0.0))
    m = Mission(config(hover_timeout_s=5.0), solver=solver)
    rig = hovering(m)  # RETREAT at 2.125, HOVER (the timer starts) at 2.25
    rig.step(5.0, people((1.0, 0.0)), pos=RETREAT_PT)
    rig.step(5.5, CLEAR, pos=RETREAT_PT)
    d = rig.step(6.5, CLEAR, pos=RETREAT_PT)  # clear for 1 s: resume after 4.25 s of hovering
    assert m.state is State.PRELANDING and d.events[0].data["hovered_s"] == 4.25
    d = rig.step(7.0, people((2.5, 0.0)), pos=PRELAND)
    assert m.state is State.RETREAT and m.hover_time == 4.25  # the timer goes on, it does not restart
    rig.step(7.5, people((2.5, 0.0)), pos=RETREAT_PT)
    assert m.state is State.HOVER and m.hover_time == 4.25  # the flight back was not hovering
    d = rig.step(8.5, people((2.5, 0.0)), pos=RETREAT_PT)
    assert m.state is State.EMERGENCY_LANDING and causes(d)[0] == "hover_timeout"


def test_person_back_after_the_timeout_has_run_out_gives_an_emergency_landing_at_once() -> None:
    m = Mission(config(hover_timeout_s=1.0), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = hovering(m)
    rig.step(3.2, CLEAR, pos=RETREAT_PT)
    rig.step(4.2, CLEAR, pos=RETREAT_PT)  # 1.95 s hovered in all, then clear for 1 s
    assert m.state is State.PRELANDING
    d = rig.step(4.5, people((2.0, 0.0)), pos=PRELAND)
    assert m.state is State.EMERGENCY_LANDING and causes(d)[0] == "hover_timeout"
    assert "again after hovering 1.95 s in all" in d.events[0].reason
