"""The pre-arm people check (wait on the ground, disarmed, then refuse), the landing margin that grows
with PX4's reported position accuracy, the safe height, and the cap on emergency re-plans."""

from __future__ import annotations

import pytest

from air.mission import Mission
from air.mission_types import CommandKind, FeedSnapshot, Person, Setpoint, State
from tests.mission_rig import (
    ARM,
    OFF,
    RETREAT_PT,
    UNKNOWN,
    FakeSolver,
    Rig,
    causes,
    config,
    hovering,
    kinds,
    nope,
    ok,
    people,
    to_prelanding,
)


def _to_arming(m: Mission, feed: FeedSnapshot) -> Rig:
    rig = Rig(m)
    rig.step(0.0, feed)
    assert kinds(rig.step(1.25, feed)) == [OFF]
    m.command_result(OFF, True, 1.25)
    return rig


def test_no_arming_with_someone_in_the_takeoff_zone_then_a_refusal() -> None:
    m = Mission(config(takeoff_wait_s=10.0))
    rig = _to_arming(m, people((3.5, 0.0)))  # within r_s + twice the margin (3.6 m)
    d = rig.step(1.5, people((3.5, 0.0)), mode=6, sub=0)
    d = rig.step(1.875, people((3.5, 0.0)))  # reported for 0.3 s: it counts
    assert d.commands == () and m.state is State.INIT
    assert [e.cause for e in m.events].count("takeoff_wait") == 1
    assert "not arming: person at 3.50 m from the pad, within 3.6 m" in m.events[-1].reason
    assert rig.step(9.75, people((3.5, 0.0))).commands == ()
    d = rig.step(10.0, people((3.5, 0.0)))
    assert m.state is State.ABORTED and m.outcome == "aborted" and causes(d) == ["takeoff_refused"]
    assert d.setpoint is None and not rig.armed


def test_no_arming_on_an_unknown_feed() -> None:
    m = Mission(config())
    rig = _to_arming(m, UNKNOWN)
    assert rig.step(1.5, UNKNOWN, mode=6, sub=0).commands == ()
    assert "pad feed unknown" in m.events[-1].reason


def test_arming_only_after_the_zone_has_been_clear_long_enough() -> None:
    m = Mission(config(takeoff_clear_s=3.0))
    rig = _to_arming(m, people((2.0, 0.0)))
    rig.step(1.5, people((2.0, 0.0)), mode=6, sub=0)
    assert rig.step(2.0).commands == ()  # clear from here
    assert rig.step(4.5, people((1.0, 1.0))).commands == ()  # one frame only: a false positive, ignored
    assert rig.step(4.75).commands == ()
    assert rig.step(4.875, people((1.0, 1.0))).commands == ()  # back for good: the dwell starts again
    assert rig.step(5.25, people((1.0, 1.0))).commands == ()
    assert rig.step(5.5).commands == ()
    assert rig.step(8.25).commands == ()
    assert kinds(rig.step(8.5)) == [ARM]


def test_someone_heading_for_the_pad_blocks_arming() -> None:
    m = Mission(config())
    rig = Rig(m)

    def walker(t: float) -> FeedSnapshot:  # 1.6 m/s straight at the pad, from 9 m
        return people((9.0 - 1.6 * t, 0.0))

    for k in range(10):
        rig.step(k * 0.125, walker(k * 0.125))
    assert kinds(rig.step(1.25, walker(1.25))) == [OFF]
    m.command_result(OFF, True, 1.25)
    t, blocked, mode = 1.25, False, {"mode": 6, "sub": 0}
    while t < 2.75:  # still 4.6 m away at the end
        t += 0.125
        d = rig.step(t, walker(t), **mode)
        mode = {}
        assert d.commands == ()
        blocked = blocked or "heading for the pad" in m.events[-1].reason
    assert blocked


def test_someone_just_seen_waits_the_arming_until_their_heading_is_known() -> None:
    m = Mission(config())
    rig = Rig(m)
    feed = people((8.0, 0.0))  # comes into view 8 m out at 1 s, standing
    for t in (0.0, 1.0, 1.125):
        rig.step(t, people() if t == 0.0 else feed)
    assert kinds(rig.step(1.25, feed)) == [OFF]
    m.command_result(OFF, True, 1.25)
    t, d = 1.5, rig.step(1.5, feed, mode=6, sub=0)
    assert d.commands == () and "person just seen at 8.00 m, heading not known yet" in m.events[-1].reason
    while not d.commands:  # the gate's velocity fit needs 1 s of reports: standing, so arming goes on
        t += 0.125
        d = rig.step(t, feed)
    assert kinds(d) == [CommandKind.ARM] and t == 2.0


def _hover_with_accuracy(m: Mission, hacc: float, vacc: float) -> Rig:
    rig = hovering(m)
    rig.hacc, rig.vacc = hacc, vacc
    return rig


def test_landing_margin_grows_with_the_reported_accuracy_and_the_safe_height_with_the_vertical() -> None:
    solver = FakeSolver(ok(-1.0, 0.0))
    # the hover timer starts at the retreat point (2.25 s): 0.6 s later, at 3.0 s, it has run out
    m = Mission(config(hover_timeout_s=0.6, accuracy_k=2.0), solver=solver)
    rig = _hover_with_accuracy(m, 0.5, 0.25)
    assert m.state is State.HOVER
    d = rig.step(3.0, people((1.0, 0.0)), pos=RETREAT_PT)
    # climbing to the safe height first: 2.5 m + k 2 x 0.25 m
    assert m.state is State.EMERGENCY_LANDING and solver.problems == []
    assert d.setpoint == Setpoint((0.0, 0.0, -3.0))
    d = rig.step(3.5, people((1.0, 0.0)), pos=(0.0, 0.0, -3.0))
    assert [p.r_danger for p in solver.problems] == [0.5 + 0.3 + 2.0 * 0.5]
    assert d.setpoint == Setpoint((-1.0, 0.0, -3.0), pad_relative=True) and m.target_spot == (-1.0, 0.0)
    assert m.events[-1].data["accuracy_m"] == 0.5


def test_no_reported_accuracy_assumes_the_default() -> None:
    solver = FakeSolver(nope())
    m = Mission(config(hover_timeout_s=0.1, default_accuracy=1.0), solver=solver)
    rig = to_prelanding(m)
    d = rig.step(2.25, people((1.0, 0.0)))
    assert m.state is State.RETREAT and d.setpoint == Setpoint((0.0, 0.0, -4.5))  # 2.5 m + k 2 x the default 1 m
    rig.step(2.5, people((1.0, 0.0)), pos=(0.0, 0.0, -4.5))
    assert m.state is State.HOVER
    rig.step(3.0, people((1.0, 0.0)))
    assert [p.r_danger for p in solver.problems] == [0.5 + 0.3 + 2.0 * 1.0]
    assert m.target_spot is None and m.outcome == "holding"


def test_with_the_battery_low_the_accuracy_margin_falls_back_by_halves_before_giving_up() -> None:
    solver = FakeSolver(nope(), nope(), nope(), nope(), nope(), nope(), ok(0.0, 2.5))
    m = Mission(config(hover_timeout_s=0.1, default_accuracy=1.0, emergency_search_max=3.0), solver=solver)
    rig = to_prelanding(m)
    rig.step(2.25, people((1.0, 0.0)))
    rig.step(2.5, people((1.0, 0.0)), pos=(0.0, 0.0, -4.5))
    d = rig.step(3.0, people((1.0, 0.0)), battery=0.125)
    asked = [(round(p.r_danger, 6), p.r_search) for p in solver.problems]
    assert asked == [(2.8, 1.0), (2.8, 2.0), (2.8, 3.0), (1.8, 1.0), (1.8, 2.0), (1.8, 3.0), (0.8, 1.0)]
    assert m.target_spot == (0.0, 2.5) and d.events[-1].data["margin_m"] == 0.3
    m2 = Mission(config(hover_timeout_s=0.1, default_accuracy=1.0, emergency_search_max=3.0), solver=FakeSolver(nope()))
    rig2 = to_prelanding(m2)
    rig2.step(2.25, people((1.0, 0.0)))
    rig2.step(2.5, people((1.0, 0.0)), pos=(0.0, 0.0, -4.5))
    rig2.step(3.0, people((1.0, 0.0)))  # battery fine: the full margin or nothing
    assert m2.target_spot is None and m2.outcome == "holding"


def test_pad_zone_grows_with_the_accuracy() -> None:
    m = Mission(config(accuracy_k=2.0))
    rig = hovering(m)
    rig.hacc = 1.5  # r_d + margin + 2 * 1.5 = 3.8 m > r_s
    rig.step(3.0)
    d = rig.step(4.5, people((3.5, 0.0)))
    assert m.state is State.HOVER and d.events == ()  # 3.5 m is in the zone: no resume
    d = rig.step(5.0, people((3.9, 0.0)))
    d = rig.step(6.0, people((3.9, 0.0)))
    assert m.state is State.PRELANDING and causes(d) == ["zone_clear"]


def test_replans_are_capped_then_the_vehicle_holds_at_the_safe_height() -> None:
    solver = FakeSolver(ok(-1.0, 0.0))
    m = Mission(config(hover_timeout_s=0.1, replan_max=1), solver=solver)
    rig = hovering(m)
    rig.step(3.0, people((1.0, 0.0)), pos=RETREAT_PT)
    assert m.target_spot == (-1.0, 0.0)
    d = rig.step(4.0, people((1.0, 0.0), (-1.0, 0.25)), pos=RETREAT_PT)  # someone at the spot: re-plan 1
    assert causes(d) == ["spot_unsafe", "spot_chosen"]
    d = rig.step(5.0, people((1.0, 0.0), (-1.0, 0.25)), pos=RETREAT_PT)  # again: re-plan 2 > 1
    assert causes(d) == ["spot_unsafe", "replans_exhausted"]
    assert m.target_spot is None and m.outcome == "holding" and d.setpoint == Setpoint(RETREAT_PT)
    rig.step(8.0, people((1.0, 0.0)), pos=RETREAT_PT)
    assert len(solver.problems) == 2 and m.state is State.EMERGENCY_LANDING
    rig.step(9.0)
    d = rig.step(10.0)
    assert m.state is State.PRELANDING and causes(d) == ["zone_clear"]


def test_a_low_battery_on_the_ground_never_arms() -> None:
    m = Mission(config())
    rig = Rig(m)
    rig.step(0.0, battery=0.15)
    assert kinds(rig.step(1.25)) == [OFF]
    m.command_result(OFF, True, 1.25)
    d = rig.step(1.375, mode=6, sub=0)
    assert kinds(d) == [] and m.state is State.ABORTED and m.outcome == "aborted"
    assert d.events[0].cause == "takeoff_battery_low"
    assert d.events[0].reason == "battery low (15 %) on the ground: not taking off"


def test_with_the_battery_low_the_replan_cap_does_not_hold_the_vehicle_up() -> None:
    solver = FakeSolver(ok(-1.0, 0.0))
    m = Mission(config(hover_timeout_s=0.1, replan_max=1), solver=solver)
    rig = hovering(m)
    rig.step(3.0, people((1.0, 0.0)), pos=RETREAT_PT)
    rig.step(4.0, people((1.0, 0.0), (-1.0, 0.25)), pos=RETREAT_PT)
    d = rig.step(5.0, people((1.0, 0.0), (-1.0, 0.25)), pos=RETREAT_PT)
    assert causes(d) == ["spot_unsafe", "replans_exhausted"] and len(solver.problems) == 2
    d = rig.step(6.0, people((1.0, 0.0), (-1.0, 0.25)), pos=RETREAT_PT, battery=0.125)  # low: a landing is needed
    assert causes(d) == ["spot_chosen"] and len(solver.problems) == 3


class _Msg:
    def __init__(self, kind: str, **fields) -> None:
        self._kind = kind
        self.__dict__.update(fields)

    def get_type(self) -> str:
        return self._kind

    def get_srcSystem(self) -> int:
        return 1

    def get_srcComponent(self) -> int:
        return 1


class _NoLink:
    def send(self, msg) -> None:
        pass


def test_vehicle_reads_the_estimator_accuracy_and_falls_back_to_gps() -> None:
    from air.vehicle import ACCURACY_STALE_S, Px4Vehicle

    vehicle = Px4Vehicle(_NoLink())
    assert vehicle.snapshot(0.0).horizontal_accuracy is None
    vehicle._handle(_Msg("GPS_RAW_INT", eph=150, epv=300, h_acc=0, v_acc=0), 1.0)
    snap = vehicle.snapshot(1.0)
    assert (snap.horizontal_accuracy, snap.vertical_accuracy) == (1.5, 3.0)  # eph / epv, cm
    vehicle._handle(_Msg("GPS_RAW_INT", eph=150, epv=300, h_acc=1200, v_acc=2500), 1.5)
    assert vehicle.accuracy(1.5) == (1.2, 2.5)  # h_acc / v_acc, mm, when given
    vehicle._handle(_Msg("ESTIMATOR_STATUS", pos_horiz_accuracy=0.75, pos_vert_accuracy=float("nan")), 2.0)
    assert vehicle.accuracy(2.0) == (0.75, 2.5)  # the estimator's wins; NaN: the GPS one stays
    assert vehicle.accuracy(1.5 + ACCURACY_STALE_S + 0.1) == (0.75, None)
    assert vehicle.accuracy(2.0 + ACCURACY_STALE_S + 0.1) == (None, None)  # stale: not reported
    assert vehicle.snapshot(2.0).position_t is None
    vehicle._handle(_Msg("LOCAL_POSITION_NED", x=1.0, y=2.0, z=-3.0, vx=0.0, vy=0.0, vz=0.0), 2.25)
    snap = vehicle.snapshot(2.5)
    assert (snap.t, snap.position, snap.position_t) == (2.5, (1.0, 2.0, -3.0), 2.25)  # stamped when it came


def test_the_simulated_px4_sends_its_estimator_accuracy() -> None:
    from pymavlink.dialects.v20 import common

    from panodock.harness.px4 import telemetry as tm
    from panodock.harness.px4.estimator import EstimatorNoise
    from panodock.harness.px4.model import Px4Model

    mav = common.MAVLink(None)
    perfect, drifting = Px4Model(noise=False), Px4Model(noise=EstimatorNoise(0.8, 60.0, 0.5, 30.0))
    assert tm.estimator_status(mav, perfect, 1.0).pos_horiz_accuracy == 0.0
    status = tm.estimator_status(mav, drifting, 1.0)
    assert abs(status.pos_horiz_accuracy - 0.8 * 2 ** 0.5) < 1e-6 and status.pos_vert_accuracy == 0.5
    gps = tm.gps_raw_int(mav, drifting, 1.0)
    assert (gps.h_acc, gps.v_acc, gps.eph) == (1131, 500, 113)
    assert tm.MSG_ESTIMATOR_STATUS in tm.DEFAULT_RATES_HZ and tm.MSG_GPS_RAW_INT in tm.ENCODERS


def test_a_person_hidden_in_the_zone_is_still_there_for_a_while() -> None:
    m = Mission(config(hidden_hold_s=5.0))
    rig = hovering(m, person=(0.25, 0.0))
    rig.step(3.0)  # not reported any more, last seen 0.25 m from the pad: hidden, not gone
    d = rig.step(4.5)
    assert m.state is State.HOVER and d.events == ()
    assert rig.step(7.5).events == ()  # last seen at 2.5: 5 s ago, still hidden
    rig.step(7.75)  # more than 5 s: gone, the clear dwell starts
    d = rig.step(8.75)
    assert m.state is State.PRELANDING and causes(d) == ["zone_clear"]


def test_a_person_who_walks_out_of_the_zone_is_not_remembered() -> None:
    m = Mission(config(hidden_hold_s=5.0))
    rig = hovering(m, person=(1.0, 0.0))
    rig.step(2.75, people((4.0, 0.0)))  # last seen outside the zone
    rig.step(3.0)
    d = rig.step(4.0)
    assert m.state is State.PRELANDING and causes(d) == ["zone_clear"]


def test_someone_entering_the_zone_before_lift_off_aborts_the_take_off_on_the_ground() -> None:
    from tests.mission_rig import DISARM, launch

    m = Mission(config())
    rig = launch(m)  # TAKEOFF at t=1.5, on the ground
    assert rig.step(1.75, people((2.0, 0.0)), pos=(0.0, 0.0, -0.125)).commands == ()  # one frame: not yet
    d = rig.step(2.125, people((2.0, 0.0)))
    assert causes(d) == ["takeoff_abort"] and kinds(d) == [DISARM] and d.setpoint == Setpoint((0.0, 0.0, 0.0))
    m.command_result(DISARM, True, 2.125)
    d = rig.step(2.25, people((2.0, 0.0)), armed=False)
    assert m.state is State.ABORTED and causes(d) == ["takeoff_aborted"] and m.outcome == "aborted"


def test_a_take_off_abort_on_the_pad_is_not_held_back_by_a_drifting_height_estimate() -> None:
    from tests.mission_rig import DISARM, launch

    m = Mission(config())
    rig = launch(m)  # TAKEOFF at t=1.5, PX4 says on the ground
    rig.vacc = 0.5  # the estimate puts the grounded vehicle 0.4 m up: within PX4's vertical accuracy
    rig.step(1.75, people((2.0, 0.0)), pos=(0.0, 0.0, -0.4))
    d = rig.step(2.125, people((2.0, 0.0)))
    assert causes(d) == ["takeoff_abort"] and kinds(d) == [DISARM]
    m2 = Mission(config())
    rig2 = launch(m2)
    rig2.vacc = 0.05
    rig2.step(1.75, people((2.0, 0.0)), pos=(0.0, 0.0, -0.4))
    assert rig2.step(2.125, people((2.0, 0.0))).commands == ()  # 0.4 m up by a sure estimate: not on the ground


def test_a_track_lost_for_a_moment_counts_again_at_once_when_it_comes_back() -> None:
    from tests.mission_rig import DISARM, launch

    m = Mission(config())
    rig = launch(m)
    rig.step(1.5, people((5.0, 0.0)))
    rig.step(1.875, people((4.5, 0.0)))  # reported 0.375 s: counts (outside the zone)
    rig.step(2.0)  # lost (a miss, an occlusion) for 0.375 s
    d = rig.step(2.375, people((3.0, 0.0)))  # back, inside the 3.6 m zone: no new persistence wait
    assert causes(d) == ["takeoff_abort"] and kinds(d) == [DISARM]


def test_someone_entering_the_zone_after_lift_off_does_not_stop_the_climb() -> None:
    from tests.mission_rig import launch

    m = Mission(config())
    rig = launch(m)
    d = rig.step(1.75, people((2.0, 0.0)), pos=(0.0, 0.0, -0.5), landed=3)
    assert m.state is State.TAKEOFF and d.commands == () and d.setpoint == Setpoint((0.0, 0.0, -2.5))


def test_a_take_off_abort_that_px4_does_not_take_before_lift_off_climbs_on() -> None:
    from tests.mission_rig import DISARM, launch

    m = Mission(config())
    rig = launch(m)
    rig.step(1.75, people((2.0, 0.0)))
    assert kinds(rig.step(2.125, people((2.0, 0.0)))) == [DISARM]
    m.command_result(DISARM, False, 2.125, "temporarily rejected")
    d = rig.step(2.25, people((2.0, 0.0)), pos=(0.0, 0.0, -0.375), landed=3)
    assert causes(d) == ["command_failed", "takeoff_abort_failed"] and d.setpoint == Setpoint((0.0, 0.0, -2.5))


def test_a_low_battery_before_lift_off_aborts_the_take_off() -> None:
    from tests.mission_rig import DISARM, launch

    m = Mission(config())
    rig = launch(m)
    d = rig.step(1.75, battery=0.125)
    assert causes(d) == ["takeoff_abort"] and kinds(d) == [DISARM] and m.state is State.TAKEOFF


class _ParamLink:
    """PX4 over a slow link: a PARAM_VALUE from the read before arrives after the first PARAM_SET
    (the old value), PX4's answer to the set comes with the resend."""

    def __init__(self) -> None:
        self.vehicle = None
        self.sets = 0

    def send(self, msg) -> None:
        from panodock.params.wire import MAV_PARAM_TYPE_INT32, encode_value

        if msg.get_type() != "PARAM_SET":
            return
        self.sets += 1
        value = 0 if self.sets == 1 else int(round(_int_of(msg.param_value)))
        self.vehicle._handle(_Msg("PARAM_VALUE", param_id=b"COM_OBL_RC_ACT", param_type=MAV_PARAM_TYPE_INT32,
                                  param_value=encode_value(value, MAV_PARAM_TYPE_INT32)), 0.0)


def _int_of(wire: float) -> int:
    from panodock.params.wire import MAV_PARAM_TYPE_INT32, decode_value

    return int(decode_value(wire, MAV_PARAM_TYPE_INT32))


def test_set_param_is_not_fooled_by_an_old_value_still_in_flight() -> None:
    from air.vehicle import Px4Vehicle

    link = _ParamLink()
    vehicle = Px4Vehicle(link)
    link.vehicle = vehicle
    assert vehicle.set_param("COM_OBL_RC_ACT", 5, timeout_s=2.0) == 5  # the stale 0 did not end the wait
    assert link.sets == 2


def test_the_margin_covers_the_vehicle_and_the_people_as_the_root_sum_of_squares() -> None:
    # PX4 (or the pad fix) says 0.3 m, the pad's person positions are good to 0.4 m: k * 0.5 m more
    solver = FakeSolver(ok(-1.0, 0.0))
    m = Mission(config(hover_timeout_s=0.6, accuracy_k=2.0, perception_accuracy=0.4), solver=solver)
    rig = _hover_with_accuracy(m, 0.3, 0.25)
    rig.step(3.0, people((1.0, 0.0)), pos=RETREAT_PT)
    rig.step(3.5, people((1.0, 0.0)), pos=(0.0, 0.0, -3.0))  # at the safe height: 2.5 + 2 x 0.25 m
    assert [p.r_danger for p in solver.problems] == [pytest.approx(0.5 + 0.3 + 2.0 * 0.5)]


def test_someone_hidden_beside_the_pad_still_holds_the_arming_back() -> None:
    # found on an evaluation seed: someone standing 1.08 m from the pad, hidden by occlusion bursts
    # and misses for longer than the clear dwell, was taken for gone and the vehicle armed beside them
    m = Mission(config(takeoff_wait_s=60.0, takeoff_clear_s=3.0, hidden_hold_s=5.0))
    feed = people((1.0, 0.0))
    rig = _to_arming(m, feed)
    t = 1.5
    rig.step(t, feed, mode=6, sub=0)
    while t < 3.0:
        t += 0.125
        assert rig.step(t, feed).commands == ()
    armed_at = None
    while armed_at is None and t < 20.0:  # hidden from 3.125 s on: kept where last seen for hidden_hold_s
        t += 0.125
        if kinds(rig.step(t, people())) == [CommandKind.ARM]:
            armed_at = t
    assert "person last seen at 1.00 m from the pad" in " ".join(e.reason for e in m.events)
    assert armed_at == pytest.approx(3.0 + m.config.hidden_hold_s + m.config.takeoff_clear_s, abs=0.2)
