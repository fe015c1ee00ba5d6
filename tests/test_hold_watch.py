"""How well PX4 holds a point (air.hold_watch) and the landing margin it widens; the simulated PX4's
hold swinging about its setpoint as PX4 SITL's does."""

from __future__ import annotations

import math
import random

import pytest

from air.hold_watch import MEMORY_S, SETTLE_S, WINDOW_S, HoldWatch
from air.mission import Mission
from air.mission_types import Setpoint, State
from panodock.harness.px4.estimator import SIH_NOISE, EstimatorNoise, HoldSwing
from tests.mission_rig import RETREAT_PT, FakeSolver, config, hovering, ok, people

SP = Setpoint((0.0, 0.0, -2.5))


def _hold(watch: HoldWatch, t0: float, t1: float, offset, setpoint: Setpoint = SP, *, in_air: bool = True) -> None:
    t = t0
    while t <= t1 + 1e-9:
        north, east = offset(t) if callable(offset) else offset
        position = (setpoint.position[0] + north, setpoint.position[1] + east, setpoint.position[2])
        watch.observe(t, position, setpoint, in_air=in_air)
        t += 0.25


def test_the_swing_counts_once_the_setpoint_has_been_held_for_the_settling_time() -> None:
    watch = HoldWatch()
    _hold(watch, 0.0, SETTLE_S - 0.25, (0.9, 0.0))  # arriving: not the hold
    assert watch.swing(SETTLE_S) == 0.0
    _hold(watch, SETTLE_S, SETTLE_S + 4.0, (0.0, 0.4))
    assert watch.swing(SETTLE_S + 4.0) == pytest.approx(0.4)


def test_the_swing_is_the_largest_distance_in_the_window_and_the_window_slides() -> None:
    watch = HoldWatch()
    _hold(watch, 0.0, 10.0, lambda t: (0.6, 0.0) if t == 5.0 else (0.2, 0.0))
    assert watch.swing(10.0) == pytest.approx(0.6)
    _hold(watch, 10.25, 5.0 + WINDOW_S + 0.25, (0.2, 0.0))  # the 0.6 m sample leaves the window
    assert watch.swing(5.0 + WINDOW_S + 0.25) == pytest.approx(0.2)


def test_a_moved_setpoint_settles_again_and_a_descent_or_the_ground_hold_nothing() -> None:
    watch = HoldWatch()
    _hold(watch, 0.0, 5.0, (0.3, 0.0))
    moved = Setpoint((2.0, 0.0, -2.5))
    _hold(watch, 5.25, 7.0, (1.5, 0.0), moved)  # flying to a new point: settling, not counted
    assert watch.swing(7.0) == pytest.approx(0.3)
    descent = Setpoint((2.0, 0.0, -2.5), velocity=(0.0, 0.0, 0.5), down_by_velocity=True)
    _hold(watch, 7.25, 20.0, (1.2, 0.0), descent)
    grounded = HoldWatch()
    _hold(grounded, 0.0, 10.0, (1.0, 0.0), in_air=False)
    assert watch.swing(20.0) == pytest.approx(0.3) and grounded.swing(10.0) == 0.0


def test_an_old_measurement_is_forgotten() -> None:
    watch = HoldWatch()
    _hold(watch, 0.0, 6.0, (0.5, 0.0))
    assert watch.swing(6.0 + MEMORY_S) == pytest.approx(0.5)
    assert watch.swing(6.0 + MEMORY_S + 0.5) == 0.0


def test_a_swinging_hover_widens_the_emergency_spot_margin() -> None:
    # PX4 (or the pad fix) says 0.3 m, the pad's people good to 0.4 m: k * 0.5 m = 1.0 m; the vehicle
    # held 0.6 m off its hover point for seconds: the margin is hypot(1.0, 0.6) beyond r_d + 0.3
    solver = FakeSolver(ok(-1.0, 0.0))
    m = Mission(config(hover_timeout_s=5.0, accuracy_k=2.0, perception_accuracy=0.4), solver=solver)
    rig = hovering(m)
    rig.hacc, rig.vacc = 0.3, 0.25
    off = (RETREAT_PT[0] + 0.6, RETREAT_PT[1], -3.0)  # the hover point is at the safe height, 2.5 + 2 x 0.25 m
    t = 2.75
    while m.state is State.HOVER:
        rig.step(t, people((1.0, 0.0)), pos=off)
        t += 0.25
    assert m.state is State.EMERGENCY_LANDING
    rig.step(t, people((1.0, 0.0)), pos=off)
    assert [p.r_danger for p in solver.problems] == [pytest.approx(0.5 + 0.3 + math.hypot(1.0, 0.6))]


def test_the_simulated_hold_swings_with_the_measured_size_and_period() -> None:
    swing = HoldSwing(random.Random(3), SIH_NOISE)
    north, dt = [], 0.01
    for _ in range(int(2000 / dt)):
        swing.update(dt)
        north.append(swing.offset[0])
    std = math.sqrt(sum(x * x for x in north) / len(north))
    crossings = sum(1 for a, b in zip(north, north[1:]) if a < 0.0 <= b)
    assert 0.8 * SIH_NOISE.hold_swing_std < std < 1.2 * SIH_NOISE.hold_swing_std
    assert 6.5 < 2000 / crossings < 9.5  # one upward zero crossing per swing: about 8 s
    still = HoldSwing(random.Random(3), EstimatorNoise())
    still.update(dt)
    assert still.offset == (0.0, 0.0)
