"""The mission flown in the pad's frame (air/pad_frame.py) through the one air-unit tick: exact shifts
of snapshots and setpoints on small synthetic fixes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from air.mission_types import Decision, FeedSnapshot, Setpoint
from air.pad_fix import ReceivedFix
from air.pad_frame import PadFrame, pad_frame_from_params
from air.parameters import AIR_PARAMS
from air.px4_protocol import vehicle_snapshot
from air.shell import MissionShell
from panodock.drone_fix_codec import DroneFix
from panodock.eventlog import JsonLinesLog

# PX4 believes the vehicle hovers at (1.0, -0.5, -3.0); the pad camera sees it straight above: PX4's
# frame has wandered, the pad is at (1.0, -0.5) in it, not at the take-off point (0, 0).
BELIEVED = (1.0, -0.5, -3.0)


def _above(t: float) -> ReceivedFix:
    cov = tuple(tuple(row) for row in np.diag([1e-4, 1e-4, 1e-2]))
    return ReceivedFix(DroneFix(int(t * 1000), 0, 0, 1, (0.0, 0.0, -3.0), cov, (0.0, 0.0, -1.0), 1.0, 1, 1.0), t, t)


def _snapshot(t: float, **kw):
    values = dict(connected=True, armed=True, main_mode=6, sub_mode=0, landed_state=2, position=BELIEVED,
                  velocity=(0.0, 0.0, 0.0), battery_remaining=0.9, battery_low=False, horizontal_accuracy=1.13, vertical_accuracy=0.5)
    return vehicle_snapshot(t, **(values | kw))


class Vehicle:
    def snapshot(self, now):
        return _snapshot(now)

    def submit_command(self, command, params, *, timeout_s):
        raise AssertionError("no commands here")


class Feed:
    def __init__(self) -> None:
        self.fixes: list[ReceivedFix] = []

    def snapshot(self, now):
        return FeedSnapshot(False, "no pad data yet")

    def take_drone_fixes(self):
        out, self.fixes = self.fixes, []
        return out


class Setpoints:
    setpoint = None


class HoverOverPad:
    """Holds over the pad (0, 0) at 3 m, in its own frame; records what it saw."""

    def __init__(self) -> None:
        self.seen = []

    def step(self, vehicle, feed):
        self.seen.append(vehicle)
        return Decision(Setpoint((0.0, 0.0, -3.0)), (), ())


def test_before_any_fix_nothing_changes_and_after_fixes_the_mission_flies_relative_to_the_pad():
    mission, feed, setpoints = HoverOverPad(), Feed(), Setpoints()
    log = JsonLinesLog(None)
    shell = MissionShell(mission, vehicle=Vehicle(), feed=feed, setpoints=setpoints, command_timeout_s=1.0,
                         log=log, pad_frame=PadFrame((0.0, 0.0, 0.0)))
    shell.tick(0.0)
    assert mission.seen[-1].position == BELIEVED and mission.seen[-1].horizontal_accuracy == 1.13
    assert setpoints.setpoint.position == (0.0, 0.0, -3.0)
    for k in range(1, 41):  # two seconds of fixes at 20 Hz
        feed.fixes = [_above(k * 0.05)]
        shell.tick(k * 0.05)
    seen = mission.seen[-1]
    # the mission sees the vehicle over the pad; PX4 is sent the pad's place in its own frame
    assert seen.position == pytest.approx((0.0, 0.0, -3.0), abs=0.01)
    assert setpoints.setpoint.position == pytest.approx(BELIEVED, abs=0.01)
    assert shell.last_vehicle is seen and seen.horizontal_accuracy < 0.1
    frame_events = [r for r in log.records if r.get("event") == "pad_frame"]
    assert frame_events and frame_events[-1]["valid"] is True


def test_a_lost_fix_keeps_the_correction_and_lets_the_accuracy_grow_back_to_px4s():
    frame = PadFrame((0.0, 0.0, 0.0))
    for k in range(40):
        frame.observe(k * 0.05, _snapshot(k * 0.05), [_above(k * 0.05)])
    assert frame.valid and frame.accuracy < 0.1
    frame.observe(60.0, _snapshot(60.0), [])  # a minute without a fix: PX4's error is expected to fade back
    decay = math.exp(-(60.0 - 1.95) / frame.filter.config.tau_s)
    assert not frame.valid and frame.correction == pytest.approx((1.0 * decay, -0.5 * decay), abs=0.01)
    assert 0.5 < frame.accuracy <= 1.13
    out = frame.to_pad(_snapshot(60.0))
    assert out.horizontal_accuracy == frame.accuracy and out.position[2] == -3.0  # height is PX4's


def test_the_parameters_switch_it_off_and_set_the_filter():
    values = AIR_PARAMS.defaults()
    assert pad_frame_from_params(values | {"PDA_FIX_EN": 0}, (0.0, 0.0, 0.0)) is None
    frame = pad_frame_from_params(values | {"PDA_FIX_SIGMA": 0.3, "PDA_FIX_TAU": 10.0, "PDA_FIX_GATE": 6.0},
                                  (0.0, 0.0, 0.0))
    cfg = frame.filter.config
    assert (cfg.max_sigma_m, cfg.tau_s, cfg.gate_sigma, cfg.feed_timeout_s) == (0.3, 10.0, 6.0, values["PDA_FEED_TMO"])


def test_the_position_history_is_stamped_when_the_position_came_not_at_the_tick() -> None:
    frame = pad_frame_from_params(AIR_PARAMS.defaults(), (0.0, 0.0, 0.0))
    # LOCAL_POSITION_NED came at 0.95 s (the vehicle at north 1.0) and at 1.05 s (north 1.1); the
    # ticks read them at 1.0 s and 1.1 s
    frame.observe(1.0, _snapshot(1.0, position=(1.0, -0.5, -3.0), position_t=0.95), [])
    frame.observe(1.1, _snapshot(1.1, position=(1.1, -0.5, -3.0), position_t=1.05), [])
    assert frame.history.at(1.0)[0] == pytest.approx(1.05)  # halfway: the true 1.0 s position
    tick_stamped = pad_frame_from_params(AIR_PARAMS.defaults(), (0.0, 0.0, 0.0))
    tick_stamped.observe(1.0, _snapshot(1.0, position=(1.0, -0.5, -3.0)), [])
    tick_stamped.observe(1.1, _snapshot(1.1, position=(1.1, -0.5, -3.0)), [])
    assert tick_stamped.history.at(1.0)[0] == pytest.approx(1.0)  # without a stamp: the tick's time


def _fixed_frame(xy_gain: float) -> PadFrame:
    frame = PadFrame((0.0, 0.0, 0.0), xy_gain=xy_gain)
    for k in range(40):
        frame.observe(k * 0.05, _snapshot(k * 0.05), [_above(k * 0.05)])
    assert frame.valid and frame.correction == pytest.approx((1.0, -0.5), abs=0.01)
    return frame


def test_a_descent_setpoint_is_flown_by_a_velocity_loop_closed_on_the_pad_relative_position():
    frame = _fixed_frame(3.0)
    dn, de = frame.correction
    # PX4 believes (1.0, -0.5): the vehicle is over the pad; the descent aims 0.1 m north, 0.05 m west of it
    out = frame.to_local(Setpoint((0.1, -0.05, -2.5), velocity=(0.0, 0.0, 0.6), down_by_velocity=True, pad_relative=True, yaw=0.5))
    assert out.position is None and out.yaw == 0.5
    assert out.velocity == pytest.approx((3.0 * (0.1 + dn - 1.0), 3.0 * (-0.05 + de + 0.5), 0.6))
    # half a metre off the spot: the horizontal speed is capped, its direction kept
    near = frame.to_local(Setpoint((0.5, 0.0, -2.5), velocity=(0.0, 0.0, 0.6), down_by_velocity=True,
                                   pad_relative=True))
    assert math.hypot(near.velocity[0], near.velocity[1]) == pytest.approx(0.5)
    assert near.velocity[0] > 0.49 and near.velocity[2] == 0.6
    # two metres off: PX4's own position control flies there
    far = frame.to_local(Setpoint((2.0, 0.0, -2.5), velocity=(0.0, 0.0, 0.6), down_by_velocity=True,
                                  pad_relative=True))
    assert far.position == pytest.approx((2.0 + dn, de, -2.5)) and far.down_by_velocity
    # the point above a spot, or a descent's pause: the height held by the loop's own P term
    pause = frame.to_local(Setpoint((0.0, 0.0, -2.6), pad_relative=True))
    assert pause.position is None and pause.velocity == pytest.approx((3.0 * (dn - 1.0), 3.0 * (de + 0.5), 0.4))
    assert frame.to_local(Setpoint((0.0, 0.0, -0.5), pad_relative=True)).velocity[2] == 1.0  # capped


def test_the_loop_flies_on_for_two_seconds_after_the_last_fix_below_the_cameras_nearest_range():
    frame = _fixed_frame(3.0)
    descent = Setpoint((0.0, 0.0, -0.3), velocity=(0.0, 0.0, 0.5), down_by_velocity=True, pad_relative=True)
    frame.observe(3.4, _snapshot(3.4), [])  # 1.45 s since the last fix: not valid for the margins ...
    assert not frame.valid and frame.loop_ok
    assert frame.to_local(descent).position is None  # ... still flown by the loop
    frame.observe(4.0, _snapshot(4.0), [])  # 2.05 s: PX4 holds the corrected position
    assert not frame.loop_ok and frame.to_local(descent).position is not None


def test_without_the_gain_a_valid_fix_or_a_descent_the_setpoint_goes_to_px4_as_a_shifted_position():
    descent = Setpoint((0.1, -0.05, -2.5), velocity=(0.0, 0.0, 0.6), down_by_velocity=True, pad_relative=True)
    off = _fixed_frame(0.0).to_local(descent)
    assert off.down_by_velocity and off.position == pytest.approx((1.1, -0.55, -2.5), abs=0.01)
    frame = _fixed_frame(3.0)
    hover = frame.to_local(Setpoint((0.0, 0.0, -3.0)))  # not asked to be held relative to the pad
    assert hover.velocity is None and hover.position == pytest.approx(BELIEVED, abs=0.01)
    plain_descent = frame.to_local(Setpoint((0.1, -0.05, -2.5), velocity=(0.0, 0.0, 0.6), down_by_velocity=True))
    assert plain_descent.down_by_velocity and plain_descent.position is not None
    frame.observe(60.0, _snapshot(60.0), [])  # no fix for a minute: not valid
    assert not frame.valid
    stale = frame.to_local(descent)
    assert stale.down_by_velocity and stale.position is not None


def test_the_gain_comes_from_its_parameter():
    values = AIR_PARAMS.defaults()
    assert pad_frame_from_params(values, (0.0, 0.0, 0.0)).xy_gain == values["PDA_FIX_XY_P"] == 3.0
    assert pad_frame_from_params(values | {"PDA_FIX_XY_P": 0.0}, (0.0, 0.0, 0.0)).xy_gain == 0.0
