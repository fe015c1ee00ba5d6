"""The final descent: commanded down by velocity (never a position below the ground), touchdown and disarm; people watched until touchdown (pad
zone, spot radius, people heading for the spot); link loss and ground contact."""

from __future__ import annotations

import pytest

from air.mission import Mission
from air.approach import MotionEstimator
from air.mission_types import CommandKind, CommandRequest, Decision, FeedSnapshot, Person, Setpoint, State, VehicleSnapshot
from air.motor_stop import motor_stop_reason
from tests.mission_rig import (
    DISARM,
    PRELAND,
    UNKNOWN,
    FakeSolver,
    Rig,
    causes,
    config,
    descending_to_the_spot,
    hovering,
    kinds,
    landing_on_pad,
    nope,
    ok,
    people,
)


def down(d: float, speed: float = 0.5) -> Setpoint:
    """The descent's setpoint: north/east held on the pad, commanded down at ``speed``; ``d`` is
    where a held setpoint would stop (never below the ground, D 0)."""
    return Setpoint((0.0, 0.0, d), velocity=(0.0, 0.0, speed), down_by_velocity=True, pad_relative=True)


def test_descent_is_commanded_down_by_velocity_until_disarmed() -> None:
    m = Mission(config())
    rig = landing_on_pad(m)
    assert rig.step(4.25, pos=(0.0, 0.0, -0.5)).setpoint == down(-0.5)
    assert rig.step(5.25).setpoint == down(0.0)
    assert rig.step(6.25).setpoint == down(0.0)  # still commanded down: PX4 detects the landing only so
    assert rig.step(9.0).setpoint == down(0.0)
    d = rig.step(9.5, people((1.0, 0.0)), landed=1, pos=(0.0, 0.0, 0.0))
    assert m.state is State.LANDING and d.commands == (CommandRequest(DISARM, "on the ground after landing "
                                                                              "(attempt 1 of 6)"),)
    assert d.setpoint == down(0.0) and causes(d) == ["touchdown"]
    m.command_result(DISARM, False, 9.75, "denied")
    rig.step(9.75, mode=3)  # a mode change after our own touchdown is not a takeover
    assert m.state is State.LANDING
    assert kinds(rig.step(10.75)) == [DISARM]
    d = rig.step(11.0, armed=False)
    assert m.state is State.LANDED and d.setpoint is None and m.outcome == "landed"
    assert d.events[-1].reason == "disarmed on the ground: landed"
    assert rig.step(12.0, armed=True, mode=6) == Decision(None)


def test_person_during_the_pad_descent_aborts_climbs_then_retreats() -> None:
    m = Mission(config(retreat_offset=(1.0, 0.0)))
    rig = landing_on_pad(m)
    d = rig.step(4.0, people((2.0, 0.0)), pos=(0.125, 0.0, -0.625))
    assert m.state is State.RETREAT and m.hover_time == 0.0
    assert d.events[0].reason == ("person at 2.00 m in the zone (3 m) during the descent: landing aborted, "
                                  "climbing back")
    assert d.setpoint == Setpoint((0.125, 0.0, -2.5))  # straight up to the safe height
    assert rig.step(4.5, people((2.0, 0.0)), pos=(0.125, 0.0, -1.0)).setpoint == Setpoint((0.125, 0.0, -2.5))
    assert rig.step(5.0, people((2.0, 0.0)), pos=(0.125, 0.0, -2.5)).setpoint == Setpoint((1.0, 0.0, -2.5))
    assert m.hover_time == 0.0  # flying to the retreat point is not hovering
    rig.step(6.0, people((2.0, 0.0)), pos=(1.0, 0.0, -2.5))
    assert m.state is State.HOVER
    rig.step(7.0, people((2.0, 0.0)), pos=(1.0, 0.0, -2.5))
    assert m.hover_time == 1.0


def test_person_reaching_the_spot_during_the_descent_climbs_and_replans() -> None:
    solver = FakeSolver(ok(-1.0, 0.0), nope(), ok(0.0, 1.0))
    m = Mission(config(danger_margin=0.0), solver=solver)
    rig = descending_to_the_spot(m)
    assert m.state is State.LANDING
    d = rig.step(19.0, people((-1.25, 0.25)), pos=(-1.0, 0.0, -0.5))
    assert m.state is State.EMERGENCY_LANDING and m.outcome is None  # climbing: no plan yet
    assert d.events[0].reason == ("person at 0.35 m from the spot, within 0.5 m, during the descent: "
                                  "climbing to the safe height and re-planning")
    assert d.setpoint == Setpoint((-1.0, 0.0, -2.5)) and len(solver.problems) == 1
    rig.step(19.5, people((-1.25, 0.25)), pos=(-1.0, 0.0, -2.5))
    assert m.outcome == "holding" and len(solver.problems) == 2  # infeasible: hover at the safe height
    d = rig.step(20.5, people((-1.25, 0.25)))
    assert causes(d) == ["spot_chosen"] and d.setpoint == Setpoint((0.0, 1.0, -2.5), pad_relative=True)


def test_surely_low_the_spot_descent_goes_on_past_someone_approaching_and_stops_the_motors_at_contact() -> None:
    m = Mission(config(danger_margin=0.0), solver=FakeSolver(ok(-1.0, 0.0), ok(0.0, 1.0)))
    rig = descending_to_the_spot(m)
    # 0.375 m high, sinking: under the 0.5 m of a sure low; someone 0.35 m from the spot
    d = rig.step(19.0, people((-1.25, 0.25)), pos=(-1.0, 0.0, -0.375), vel=(0.0, 0.0, 0.5))
    assert m.state is State.LANDING and causes(d) == []
    assert d.setpoint == Setpoint((-1.0, 0.0, -2.0), velocity=(0.0, 0.0, 0.5), down_by_velocity=True, pad_relative=True)
    d = rig.step(19.5, people((-1.25, 0.25)), pos=(-1.0, 0.0, -0.125), vel=(0.0, 0.0, 0.0))  # stopped by the ground
    assert m.state is State.LANDING and kinds(d) == [CommandKind.MOTOR_STOP]


def test_commanded_down_as_far_as_the_ground_the_spot_descent_is_committed_whatever_the_height_estimate() -> None:
    m = Mission(config(danger_margin=0.0), solver=FakeSolver(ok(-1.0, 0.0), ok(0.0, 1.0)))
    rig = descending_to_the_spot(m)
    sinking = {"pos": (-1.0, 0.0, -0.75), "vel": (0.0, 0.0, 0.5)}  # PX4's estimate: 0.75 m high
    d = rig.step(23.0, people((-1.25, 0.25)), **sinking)  # the ramp at the ground (D 0, 5 s at 0.5 m/s from 2.5 m)
    assert m.state is State.LANDING and causes(d) == []
    m2 = Mission(config(danger_margin=0.0), solver=FakeSolver(ok(-1.0, 0.0), ok(0.0, 1.0)))
    rig2 = descending_to_the_spot(m2)
    d = rig2.step(22.875, people((-1.25, 0.25)), **sinking)  # the ramp at D -0.0625: not yet
    assert m2.state is State.EMERGENCY_LANDING and causes(d) == ["spot_unsafe"]


def test_surely_low_the_pad_descent_is_not_aborted_for_someone_entering_the_zone() -> None:
    m = Mission(config(retreat_offset=(1.0, 0.0)))
    rig = landing_on_pad(m)
    d = rig.step(4.0, people((2.0, 0.0)), pos=(0.0, 0.0, -0.375), vel=(0.0, 0.0, 0.5))
    assert m.state is State.LANDING and causes(d) == []
    m2 = Mission(config(retreat_offset=(1.0, 0.0), default_accuracy=0.25))  # 0.375 + 0.25: not surely low
    rig2 = landing_on_pad(m2)
    rig2.step(4.0, people((2.0, 0.0)), pos=(0.0, 0.0, -0.375), vel=(0.0, 0.0, 0.5))
    assert m2.state is State.RETREAT


def _descend_towards(m: Mission, walker) -> tuple[Rig, list[Decision]]:
    """Emergency spot (-1, 0) chosen at t=17.5, LANDING from t=18.0 from the safe height at 0.5 m/s;
    one person whose position at t is ``walker(t)``; steps every 0.125 s until the state leaves
    LANDING or t=19.5."""
    rig = hovering(m)
    rig.step(17.5, people(walker(17.5)))
    rig.step(18.0, people(walker(18.0)), pos=(-1.0, 0.0, -2.5))
    assert m.state is State.LANDING
    decisions, t = [], 18.0
    while m.state is State.LANDING and t < 19.5:
        t += 0.125
        decisions.append(rig.step(t, people(walker(t)), pos=(-1.0, 0.0, -2.5 + 0.5 * (t - 18.0))))
    return rig, decisions


def test_person_heading_for_the_spot_during_the_descent_replans_before_they_reach_it() -> None:
    m = Mission(config(danger_margin=0.0), solver=FakeSolver(ok(-1.0, 0.0), ok(0.0, 1.0)))
    _, decisions = _descend_towards(m, lambda t: (3.0 - 2.0 * (t - 17.5), 0.0))  # 2 m/s straight at it
    assert m.state is State.EMERGENCY_LANDING and len(decisions) == 3  # the first step with 5 samples
    (event,) = [e for e in decisions[-1].events if e.cause == "spot_approached"]
    assert event.reason == ("person heading for the spot at 2.0 m/s: within 0.00 m of it before touchdown in "
                            "4.6 s: climbing to the safe height and re-planning")
    assert event.data["predicted_distance_m"] == 0.0 and event.data["to_touchdown_s"] == 4.625
    assert decisions[-1].setpoint == Setpoint((-1.0, 0.0, -2.5))  # climb first


def test_person_walking_past_the_spot_does_not_stop_the_descent() -> None:
    m = Mission(config(danger_margin=0.0), solver=FakeSolver(ok(-1.0, 0.0)))
    _, decisions = _descend_towards(m, lambda t: (1.0, -1.0 + (t - 17.5)))  # 2 m abeam, 1 m/s eastwards
    assert m.state is State.LANDING and len(decisions) == 12
    assert not [e for d in decisions for e in d.events if e.cause in ("spot_approached", "spot_unsafe")]


def test_a_standing_persons_drift_is_no_approach() -> None:
    m = Mission(config(danger_margin=0.0), solver=FakeSolver(ok(-1.0, 0.0)))
    _, decisions = _descend_towards(m, lambda t: (1.5 - 0.3 * (t - 17.5), 0.0))  # 0.3 m/s toward it: noise
    assert m.state is State.LANDING and len(decisions) == 12
    assert not [e for d in decisions for e in d.events if e.cause in ("spot_approached", "spot_unsafe")]


def test_climb_comes_before_the_new_spot() -> None:
    solver = FakeSolver(ok(-1.0, 0.0), ok(0.0, 1.0))
    m = Mission(config(), solver=solver)
    rig = descending_to_the_spot(m)
    d = rig.step(19.0, people((-1.25, 0.0)), pos=(-1.0, 0.0, -0.5))
    assert m.target_spot is None and d.setpoint == Setpoint((-1.0, 0.0, -2.5))  # no new spot before the climb
    d = rig.step(19.5, people((-1.25, 0.0)), pos=(-1.0, 0.0, -2.5))
    assert m.target_spot == (0.0, 1.0) and d.setpoint == Setpoint((0.0, 1.0, -2.5), pad_relative=True)


def test_unknown_feed_during_the_descent_stops_and_holds_above_the_target() -> None:
    m = Mission(config())
    rig = landing_on_pad(m)
    d = rig.step(4.0, UNKNOWN, pos=(0.0, 0.0, -0.625))
    assert m.state is State.HOLD and d.setpoint == Setpoint((0.0, 0.0, -2.5))  # the safe height
    assert d.events[0].reason == ("pad feed unknown (stale (0.8 s old)) during the descent: stopping, climbing to the "
                                  "safe height and holding")
    assert rig.step(4.5).events[0].reason == "pad feed known: resuming PRELANDING"


def test_px4_link_loss_during_a_descent_stops_it_where_it_had_got_to() -> None:
    m = Mission(config(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)
    ramp = rig.step(19.0, people((1.0, 0.0)), pos=(-1.0, 0.0, -2.0)).setpoint
    assert ramp == Setpoint((-1.0, 0.0, -2.0), velocity=(0.0, 0.0, 0.5), down_by_velocity=True, pad_relative=True)
    d = rig.step(19.5, people((1.0, 0.0)), connected=False)
    assert causes(d) == ["px4_link_lost"] and d.setpoint == Setpoint((-1.0, 0.0, -2.0))  # no feed-forward
    assert rig.step(20.0, people((1.0, 0.0))).setpoint == Setpoint((-1.0, 0.0, -2.0))
    assert m.state is State.LANDING
    d = rig.step(20.5, people((1.0, 0.0)), connected=True, pos=(-1.0, 0.0, -0.375))
    assert causes(d) == ["px4_link_back"]  # the ramp restarts where the vehicle is, not 1.5 s ahead
    assert d.setpoint == Setpoint((-1.0, 0.0, -0.375), velocity=(0.0, 0.0, 0.5), down_by_velocity=True, pad_relative=True)


def test_a_descent_in_ground_contact_is_committed() -> None:
    m = Mission(config(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)
    unknown = FeedSnapshot(False, "stale (0.6 s old)")
    d = rig.step(19.875, people(), pos=(-1.0, 0.0, -0.0625), vel=(0.0, 0.0, 0.03125))  # stopped by the ground
    assert m.state is State.LANDING and d.setpoint.velocity == (0.0, 0.0, 0.5) and kinds(d) == []
    d = rig.step(19.9375, people((-1.25, 0.0)))  # someone at the spot: too late to climb out, the props stop
    assert m.state is State.LANDING and kinds(d) == [MOTOR_STOP]
    assert d.events[0].reason == ("person at 0.25 m of the vehicle in ground contact (within 0.80 m): stopping the "
                                  "motors (forced disarm)")
    d = rig.step(20.0, unknown, vel=(0.0, 0.0, 0.5))  # still moving down: in the air (the estimate is low)
    assert m.state is State.HOLD and causes(d) == ["feed_unknown"]


MOTOR_STOP = CommandKind.MOTOR_STOP


def test_ground_contact_on_a_silent_pad_stops_the_motors_once_the_contact_has_held_a_second() -> None:
    m = Mission(config(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)
    unknown = FeedSnapshot(False, "stale (0.6 s old)")
    d = rig.step(19.875, unknown, pos=(-1.0, 0.0, -0.0625), vel=(0.0, 0.0, 0.03125))  # stopped by the ground
    assert m.state is State.LANDING and kinds(d) == []  # committed: no climb out, nothing asked yet
    assert kinds(rig.step(20.75, unknown)) == []  # 0.875 s in contact
    d = rig.step(20.875, unknown)
    assert m.state is State.LANDING and kinds(d) == [MOTOR_STOP]
    assert d.events[0].reason == ("pad feed unknown (stale (0.6 s old)) with the vehicle in ground contact: nobody is "
                                  "known clear of the props: stopping the motors (forced disarm)")


def test_ground_contact_with_nobody_near_waits_for_px4_then_stops_the_motors_when_someone_comes() -> None:
    m = Mission(config(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)
    d = rig.step(19.875, people((1.5, 0.0)), pos=(-1.0, 0.0, -0.0625), vel=(0.0, 0.0, 0.03125))
    assert m.state is State.LANDING and kinds(d) == []  # 2.5 m away: PX4's land detector decides
    d = rig.step(20.0, people((-0.5, 0.0)))  # 0.5 m from the props
    assert kinds(d) == [MOTOR_STOP] and causes(d) == ["motor_stop"]
    assert rig.step(20.125, people((-0.5, 0.0))).commands == ()  # asked once, waiting for the ack
    m.command_result(MOTOR_STOP, True, 20.125)
    d = rig.step(20.25, people((-0.5, 0.0)), armed=False)
    assert m.state is State.LANDED and causes(d) == ["disarmed"]


def _grounded(t: float) -> VehicleSnapshot:
    return VehicleSnapshot(t, True, True, 6, 0, 1, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.5, False)


def test_motor_stop_reason_sees_someone_within_reach_running_in_or_an_unknown_feed() -> None:
    motion = MotionEstimator(window_s=1.0, min_span_s=0.5)
    runner = [FeedSnapshot(True, "", (Person(-9.0 + 3.0 * k / 4, 0.0, track_id=7),)) for k in range(5)]
    for k, feed in enumerate(runner):
        motion.update(k / 4, feed.persons)
    assert motor_stop_reason(_grounded(1.0), runner[-1], motion, 0.8) is None  # 6 m out at 3 m/s: 1.7 s from reach
    motion.update(1.25, (Person(-5.25, 0.0, track_id=7),))
    motion.update(1.5, (Person(-4.5, 0.0, track_id=7),))
    near = FeedSnapshot(True, "", (Person(-4.5, 0.0, track_id=7),))
    assert motor_stop_reason(_grounded(1.5), near, motion, 0.8) == (
        "person heading for the vehicle in ground contact: within 0.00 m of it in 1.5 s (reach 0.80 m)")
    still = FeedSnapshot(True, "", (Person(0.5, 0.5, track_id=9),))
    assert motor_stop_reason(_grounded(1.25), still, MotionEstimator(window_s=1.0, min_span_s=0.5), 0.8) == (
        "person at 0.71 m of the vehicle in ground contact (within 0.80 m)")
    assert motor_stop_reason(_grounded(1.25), FeedSnapshot(True, "", ()), motion, 0.8) is None  # known clear
    assert motor_stop_reason(_grounded(1.25), FeedSnapshot(False, "stale"), motion, 0.8, 0.9) is None  # glimpsed
    assert motor_stop_reason(_grounded(1.25), FeedSnapshot(False, "stale"), motion, 0.8, 1.0) == (
        "pad feed unknown (stale) with the vehicle in ground contact: nobody is known clear of the props")


def test_long_past_the_ground_a_drifting_sink_estimate_is_still_contact() -> None:
    m = Mission(config(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)  # the ramp (0.5 m/s from 2.5 m) meets the ground at t=23, overruns 1.5 s at 24.5
    stale = FeedSnapshot(False, "stale (0.6 s old)")
    rig.step(23.5, people((3.0, 0.0)), pos=(-1.0, 0.0, -0.625), vel=(0.0, 0.0, 0.25))
    assert m.state is State.LANDING
    d = rig.step(24.0, stale, vel=(0.0, 0.0, 0.25))  # sinking 0.25 m/s in the estimate, not yet overrun: in the air
    assert m.state is State.HOLD and causes(d) == ["feed_unknown"]
    m2 = Mission(config(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig2 = descending_to_the_spot(m2)
    rig2.step(24.5, people((3.0, 0.0)), pos=(-1.0, 0.0, -0.625), vel=(0.0, 0.0, 0.25))
    d = rig2.step(25.0, stale, vel=(0.0, 0.0, 0.25))  # overrun: PX4's estimate drifting on the ground
    assert m2.state is State.LANDING and d.setpoint.velocity == (0.0, 0.0, 0.5) and causes(d) == []
    d = rig2.step(25.5, stale, vel=(0.0, 0.0, 0.5))  # really moving down at the commanded speed: not contact
    assert m2.state is State.HOLD


def test_no_ground_contact_in_the_first_second_of_a_descent() -> None:
    m = Mission(config(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)
    assert m.state is State.LANDING
    d = rig.step(18.5, FeedSnapshot(False, "no pad status"), pos=(-1.0, 0.0, -0.375))  # estimate low, at rest
    assert m.state is State.HOLD and causes(d) == ["feed_unknown"]


def _is(setpoint: Setpoint, north: float, east: float, d: float, *, descending: bool) -> bool:
    """``setpoint`` holds (north, east) (to 1e-9) and either descends (``d``: where a held one stops)
    or holds the height ``d``."""
    ok = setpoint.position == pytest.approx((north, east, d), abs=1e-9)
    if descending:
        return ok and setpoint.velocity == (0.0, 0.0, 0.5) and setpoint.down_by_velocity
    return ok and setpoint.velocity is None and not setpoint.down_by_velocity


def test_a_vehicle_blown_off_the_target_holds_its_height_until_it_is_back_over_it() -> None:
    # The north/east setpoint is the target itself (no trim: it chased PX4's hold swing).
    m = Mission(config())
    rig = landing_on_pad(m)  # descending from the pre-landing point (1 m) at t = 3.25
    assert _is(rig.step(3.5, pos=(0.1, 0.0, -0.9)).setpoint, 0.0, 0.0, -0.875, descending=True)  # 0.10 m off
    d = rig.step(3.75, pos=(0.2, 0.05, -0.8))  # a gust: 0.21 m off at 0.8 m
    assert _is(d.setpoint, 0.0, 0.0, -0.8, descending=False) and causes(d) == ["descent_align"]
    assert _is(rig.step(4.25, pos=(0.1, 0.0, -0.8)).setpoint, 0.0, 0.0, -0.8, descending=False)
    assert not m.on_ground  # holding on purpose is not the ground stopping it
    d = rig.step(4.5, pos=(0.05, 0.0, -0.8))
    assert causes(d) == ["descent_aligned"] and d.events[0].data == {"off_m": 0.05, "paused_s": 0.75}
    assert _is(d.setpoint, 0.0, 0.0, -0.8, descending=True)  # the ramp starts again from there
    d = rig.step(5.0, pos=(0.3, 0.0, -0.45))
    assert _is(d.setpoint, 0.0, 0.0, -0.55, descending=True) and causes(d) == []  # below the floor


def test_alignment_pauses_are_bounded_and_none_is_taken_with_the_battery_low() -> None:
    m = Mission(config())
    rig = landing_on_pad(m)
    assert _is(rig.step(3.5, pos=(0.3, 0.0, -0.9)).setpoint, 0.0, 0.0, -0.9, descending=False)
    d = rig.step(7.5, pos=(0.3, 0.0, -0.9))  # 4 s off the target: descend anyway, still aiming at it
    assert causes(d) == ["descent_aligned"] and _is(d.setpoint, 0.0, 0.0, -0.9, descending=True)
    assert _is(rig.step(8.0, pos=(0.3, 0.0, -0.8)).setpoint, 0.0, 0.0, -0.65, descending=True)  # no second pause
    n = Mission(config())
    rig = landing_on_pad(n)
    d = rig.step(3.5, pos=(0.3, 0.0, -0.9), battery=0.1, low=True)
    assert _is(d.setpoint, 0.0, 0.0, -0.875, descending=True)


def test_the_descent_is_fast_down_to_the_prelanding_height_then_slow() -> None:
    # PDA_DESC_FAST 1 m/s from the safe height (2.5 m) while the height estimate less its vertical
    # accuracy (0.25 m) is above the pre-landing height (1 m); then PDA_DESC_SPEED 0.5 m/s, for good
    m = Mission(config(fast_descent=1.0), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)
    rig.vacc = 0.25
    fast, slow = (0.0, 0.0, 1.0), (0.0, 0.0, 0.5)
    d = rig.step(18.5, people((1.0, 0.0)), pos=(-1.0, 0.0, -2.0))
    assert m.state is State.LANDING and d.setpoint.velocity == fast and d.setpoint.down_by_velocity
    assert d.setpoint.position == (-1.0, 0.0, -2.0)  # the ramp's depth: 2.5 m less 1 m/s x 0.5 s
    d = rig.step(19.0, people((1.0, 0.0)), pos=(-1.0, 0.0, -1.3))  # 1.3 - 0.25 m: still above 1 m
    assert d.setpoint.velocity == fast
    d = rig.step(19.25, people((1.0, 0.0)), pos=(-1.0, 0.0, -1.2))  # 1.2 - 0.25 m: below 1 m
    assert d.setpoint.velocity == slow and d.setpoint.position == (-1.0, 0.0, -1.25)
    d = rig.step(19.75, people((1.0, 0.0)), pos=(-1.0, 0.0, -1.4))  # the estimate jumps back up: stays slow
    assert d.setpoint.velocity == slow and d.setpoint.position == (-1.0, 0.0, -1.0)  # 1.25 m less 0.5 m/s x 0.5 s


def test_without_a_fast_speed_the_descent_is_slow_all_the_way() -> None:
    m = Mission(config(fast_descent=0.0), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)
    d = rig.step(18.5, people((1.0, 0.0)), pos=(-1.0, 0.0, -2.25))
    assert d.setpoint.velocity == (0.0, 0.0, 0.5) and d.setpoint.position == (-1.0, 0.0, -2.25)
    assert m.config.fast_descent_speed == m.config.landing_speed == 0.5


def test_the_spot_watch_looks_as_far_ahead_as_the_fast_descent_takes() -> None:
    # the same walker as above, the descent fast to the pre-landing height: at 2.3125 m (the third
    # step) touchdown is 1.3125 m at 1 m/s plus 1 m at 0.5 m/s away, 3.3125 s (4.625 s at one speed)
    m = Mission(config(danger_margin=0.0, fast_descent=1.0), solver=FakeSolver(ok(-1.0, 0.0), ok(0.0, 1.0)))
    _, decisions = _descend_towards(m, lambda t: (3.0 - 2.0 * (t - 17.5), 0.0))
    (event,) = [e for e in decisions[-1].events if e.cause == "spot_approached"]
    assert len(decisions) == 3 and event.data["to_touchdown_s"] == pytest.approx(3.3125, abs=0.001)  # logged to mm
