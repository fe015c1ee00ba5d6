"""The flight part of the mission, transition by transition: INIT (stream, OFFBOARD, arm, retries), take-off,
waypoints, pilot takeover, PX4 link loss and disarm."""

from __future__ import annotations

import pytest

from air.mission import Mission
from air.mission_types import CommandRequest, Decision, Event, FeedSnapshot, Setpoint, State
from tests.mission_rig import (
    ARM,
    CLEAR,
    DISARM,
    OFF,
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
    launch,
    ok,
    people,
    to_prelanding,
)


def test_init_waits_for_link_and_position() -> None:
    m = Mission(config())
    rig = Rig(m)
    assert rig.step(0.0, connected=False) == Decision(None)
    assert rig.step(0.5, connected=True, pos=None) == Decision(None)
    assert m.events == () and m.state is State.INIT and m.outcome is None


def test_init_streams_then_offboard_then_arm_then_takeoff() -> None:
    m = Mission(config())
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
    m = Mission(config(offboard_retries=2))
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
    m = Mission(config())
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
    m = Mission(config())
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
    m = Mission(config(offboard_retries=1))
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
    m = Mission(config())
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


def test_airborne_in_px4_hold_at_start_is_taken_back_at_the_safe_height() -> None:
    m = Mission(config(pad_position=(0.0, 0.0, 0.0)))
    rig = Rig(m)
    d = rig.step(0.0, pos=(1.0, 2.0, -1.25), armed=True, landed=2, mode=4, sub=3)
    assert m.state is State.INIT and causes(d) == ["airborne_start_takeback"]
    assert d.setpoint == Setpoint((1.0, 2.0, -2.5)) and d.commands == ()  # the safe height above it
    assert kinds(rig.step(1.25, people((0.5, 0.5)))) == [OFF]
    m.command_result(OFF, True, 1.25)
    d = rig.step(1.5, people((0.5, 0.5)), mode=6, sub=0)
    assert m.state is State.HOLD and causes(d) == ["takeback_hold"] and d.setpoint == Setpoint((1.0, 2.0, -2.5))
    assert rig.step(2.0, people((0.5, 0.5))).events == ()  # not there yet: no landing logic
    d = rig.step(2.5, people((0.5, 0.5)), pos=(1.0, 2.0, -2.5))
    assert m.state is State.PRELANDING and causes(d) == ["feed_known"]
    d = rig.step(2.75, people((0.5, 0.5)))
    assert m.state is State.RETREAT  # the landing logic goes on: someone near the pad


def test_airborne_in_offboard_at_start_with_the_pad_known_holds_then_lands() -> None:
    m = Mission(config(pad_position=(0.0, 0.0, 0.0)))
    rig = Rig(m)
    rig.step(0.0, pos=(1.0, 2.0, -3.0), armed=True, landed=2, mode=6, sub=0)
    d = rig.step(0.25)
    assert m.state is State.HOLD and d.setpoint == Setpoint((1.0, 2.0, -3.0)) and d.commands == ()
    assert m.state is State.HOLD
    d = rig.step(0.5)
    assert m.state is State.PRELANDING and d.commands == ()


def test_airborne_start_in_another_mode_with_the_pad_known_is_not_taken() -> None:
    m = Mission(config(pad_position=(0.0, 0.0, 0.0)))
    d = Rig(m).step(0.0, pos=(0.0, 0.0, -3.0), armed=True, landed=2, mode=4, sub=5)  # PX4's RTL
    assert m.state is State.ABORTED and d.setpoint is None and d.commands == ()


@pytest.mark.parametrize(("armed", "landed"), [(True, 2), (False, 2), (True, 0), (False, 4), (True, 3)])
def test_airborne_not_in_offboard_at_start_is_not_taken(armed: bool, landed: int) -> None:
    m = Mission(config())
    d = Rig(m).step(0.0, pos=(0.0, 0.0, -3.0), armed=armed, landed=landed, mode=3)
    assert m.state is State.ABORTED and d.setpoint is None and d.commands == ()
    assert [e.reason for e in d.events] == ["vehicle airborne and not in OFFBOARD at start: not taking control"]


def test_armed_on_the_ground_at_start_is_not_airborne() -> None:
    m = Mission(config())
    rig = Rig(m)
    rig.step(0.0, armed=True, landed=1)
    rig.step(1.25)
    m.command_result(OFF, True, 1.25)
    d = rig.step(1.5, mode=6)
    assert d.commands == () and m.state is State.TAKEOFF  # already armed: no ARM asked


def test_mode_leaving_offboard_before_arming_aborts() -> None:
    m = Mission(config())
    rig = Rig(m)
    rig.step(0.0)
    rig.step(1.25)
    m.command_result(OFF, True, 1.25)
    rig.step(1.5, mode=6)
    d = rig.step(1.75, mode=3)
    assert m.state is State.ABORTED and d.setpoint is None and d.commands == ()
    assert d.events[-1].reason == ("main mode left OFFBOARD (now 3) before arming: someone else has control; "
                                   "not re-entering OFFBOARD")


def test_pad_position_parameter_is_the_centre() -> None:
    m = Mission(config(pad_position=(5.0, -3.0, 0.25)))
    rig = launch(m)
    assert m.centre == (5.0, -3.0, 0.25)
    assert rig.step(1.75).setpoint == Setpoint((5.0, -3.0, -2.25))


def test_waypoints_flown_in_order_then_prelanding() -> None:
    cfg = config(waypoints=((2.0, 0.0, -3.0), (2.0, 2.0, -3.0)), pad_position=(1.0, 1.0, 0.0))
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
    assert d.setpoint == Setpoint((1.0, 1.0, -1.0), pad_relative=True)


@pytest.mark.parametrize(("in_mission", "battery", "low", "text"), [
    (True, 0.125, False, "battery low (12 %) during MISSION"),
    (False, None, True, "battery low (PX4 reports LOW) during TAKEOFF"),
    (True, 0.2, False, "battery low (20 %) during MISSION"),
])
def test_low_battery_cuts_takeoff_and_mission_short(in_mission: bool, battery: float | None, low: bool,
                                                    text: str) -> None:
    m = Mission(config(waypoints=((5.0, 0.0, -3.0),)))
    rig = launch(m)
    if in_mission:
        rig.step(2.0, pos=(0.0, 0.0, -2.5), landed=2)
        assert m.state is State.MISSION
    d = rig.step(3.0, battery=battery, low=low, landed=2)
    assert m.state is State.PRELANDING and d.setpoint == Setpoint(PRELAND, pad_relative=True)
    assert [e.reason for e in d.events] == [f"{text}: going to the pre-landing point at once"]


@pytest.mark.parametrize("where", ["takeoff", "prelanding", "hover", "landing"])
def test_pilot_takeover_is_never_fought(where: str) -> None:
    m = Mission(config())
    rig = {"takeoff": launch, "prelanding": to_prelanding, "hover": hovering, "landing": landing_on_pad}[where](m)
    d = rig.step(30.0, mode=3)
    assert m.state is State.PILOT and m.outcome == "pilot" and d.setpoint is None and d.commands == ()
    assert d.events[-1].reason == ("main mode left OFFBOARD (now 3) while armed: the pilot or PX4 has control; "
                                   "no setpoint or command ever again")
    m.command_result(DISARM, True, 30.0)
    for t in (30.5, 31.0):
        assert rig.step(t, people((0.0, 0.0)), mode=6, battery=0.0) == Decision(None)


def test_px4_failsafe_land_mid_flight_counts_as_a_takeover() -> None:
    m = Mission(config())
    rig = to_prelanding(m)
    rig.step(2.5, mode=4, sub=6)
    assert m.state is State.PILOT


def test_px4_link_loss_repeats_the_last_setpoint_and_decides_nothing() -> None:
    m = Mission(config())
    rig = to_prelanding(m)
    rig.step(2.25)
    d = rig.step(2.5, people((1.0, 0.0)), connected=False)
    assert m.state is State.PRELANDING and d.setpoint == Setpoint(PRELAND) and causes(d) == ["px4_link_lost"]
    assert rig.step(3.0, people((1.0, 0.0)), pos=None, connected=True) == Decision(Setpoint(PRELAND))
    d = rig.step(3.5, people((1.0, 0.0)), pos=PRELAND)
    assert causes(d) == ["px4_link_back", "person_in_zone"] and m.state is State.RETREAT


def test_disarmed_on_the_ground_after_a_descent_is_a_landing_wherever_the_mission_was() -> None:
    m = Mission(config(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = descending_to_the_spot(m)
    rig.step(19.0, FeedSnapshot(False, "no pad status"), pos=(-1.0, 0.0, -0.5))
    assert m.state is State.HOLD
    d = rig.step(21.0, FeedSnapshot(False, "no pad status"), pos=(-1.0, 0.0, 0.0), landed=1, armed=False)
    assert m.state is State.LANDED and m.outcome == "landed"
    assert d.events[0].reason == ("disarmed on the ground during HOLD (PX4 disarms a vehicle that has landed): "
                                  "landed where it stands")


def test_disarmed_in_flight_aborts() -> None:
    m = Mission(config())
    rig = to_prelanding(m)
    d = rig.step(2.5, armed=False)
    assert m.state is State.ABORTED and d.setpoint is None
    assert d.events[0].reason == "vehicle disarmed during PRELANDING (landed_state 2): stopping"


CRITICAL, EMERGENCY = 3, 4  # MAV_BATTERY_CHARGE_STATE


def test_px4s_critical_battery_failsafe_is_taken_back_once_and_the_mission_lands_away_from_the_person() -> None:
    m = Mission(config(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = hovering(m)
    d = rig.step(30.0, people((1.0, 0.0)), mode=4, sub=3, battery=0.06, low=True, charge=CRITICAL)
    # the mission goes on deciding and streaming: the battery is low with a person at the pad
    assert m.state is State.EMERGENCY_LANDING and m.outcome is None and d.setpoint is not None
    assert d.commands == (CommandRequest(OFF, "taking the flight back from PX4's battery failsafe (attempt 1 of 6)"),)
    assert causes(d) == ["battery_takeback", "battery_low", "spot_chosen"]
    assert d.events[0].reason == ("PX4's critical-battery failsafe took the flight (6 %, PX4 reports LOW), blind to "
                                  "people: taking it back in OFFBOARD to land away from them")
    m.command_result(OFF, True, 30.0)
    assert rig.step(30.125, people((1.0, 0.0)), mode=4, sub=3).commands == ()  # accepted, not shown yet: no second ask
    d = rig.step(30.25, people((1.0, 0.0)), mode=6, sub=0)
    assert causes(d) == ["battery_takeback_done"] and m.state is State.EMERGENCY_LANDING
    d = rig.step(31.0, people((1.0, 0.0)), mode=4, sub=6)  # PX4 lands again at the same level: once per flight
    assert m.state is State.PILOT and d.commands == ()


@pytest.mark.parametrize("case", ["emergency", "feed_unknown", "parameter_off", "on_the_ground"])
def test_px4s_battery_failsafe_is_left_to_px4_at_the_emergency_level_blind_when_asked_or_on_the_ground(
        case: str) -> None:
    m = Mission(config(battery_takeback=0 if case == "parameter_off" else 1))
    rig = hovering(m)
    feed = UNKNOWN if case == "feed_unknown" else people((1.0, 0.0))
    d = rig.step(30.0, feed, mode=4, sub=3, battery=0.04, low=True, charge=EMERGENCY if case == "emergency" else CRITICAL,
                 landed=1 if case == "on_the_ground" else 2)
    assert m.state is State.PILOT and d.commands == () and "battery_takeback" not in causes(d)


def test_a_hold_whose_critical_level_is_not_reported_yet_waits_a_second_without_commanding() -> None:
    """PX4's HEARTBEAT can show the failsafe's Hold before BATTERY_STATUS (2 Hz) shows the level."""
    m = Mission(config())
    rig = hovering(m)
    d = rig.step(30.0, people((1.0, 0.0)), mode=4, sub=3)
    assert m.state is State.HOVER and d.commands == () and d.events == () and d.setpoint is not None
    d = rig.step(30.5, people((1.0, 0.0)), battery=0.06, low=True, charge=CRITICAL)
    assert kinds(d) == [OFF] and causes(d)[0] == "battery_takeback"


def test_a_hold_that_stays_unexplained_for_a_second_is_a_pilots() -> None:
    m = Mission(config())
    rig = hovering(m)
    rig.step(30.0, people((1.0, 0.0)), mode=4, sub=3)
    assert m.state is State.HOVER
    d = rig.step(31.0, people((1.0, 0.0)))
    assert m.state is State.PILOT and d.commands == ()
    assert rig.step(31.5, people((1.0, 0.0)), battery=0.06, low=True, charge=CRITICAL).commands == ()


def test_a_land_or_return_at_the_critical_level_is_never_taken_back_a_pilot_may_have_chosen_it() -> None:
    for sub in (6, 5):
        m = Mission(config())
        rig = hovering(m)
        d = rig.step(30.0, people((1.0, 0.0)), mode=4, sub=sub, battery=0.06, low=True, charge=CRITICAL)
        assert m.state is State.PILOT and d.commands == ()


def test_a_refused_take_back_hands_the_flight_to_px4() -> None:
    m = Mission(config(offboard_retries=0))
    rig = hovering(m)
    assert kinds(rig.step(30.0, people((1.0, 0.0)), mode=4, sub=3, battery=0.06, low=True, charge=CRITICAL)) == [OFF]
    m.command_result(OFF, False, 30.0, "temporarily rejected")
    d = rig.step(30.25, people((1.0, 0.0)))
    assert m.state is State.PILOT and d.commands == ()
