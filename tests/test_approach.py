"""Per-track velocity by least squares, and the closest approach of a straight path."""

from __future__ import annotations

import pytest

from air.approach import MotionEstimator, closest_approach
from air.mission_types import Person


def test_velocity_needs_enough_history_and_averages_noise():
    est = MotionEstimator(window_s=1.0, min_span_s=0.4, min_samples=5)
    noise = (0.1, -0.1, 0.1, -0.1, 0.1, -0.1, 0.1, -0.1, 0.1)
    for k, wobble in enumerate(noise[:4]):
        est.update(k * 0.125, [Person(1.0 + 0.125 * k + wobble, 2.0, track_id=7)])
    assert est.velocity(7) is None  # 4 samples
    for k, wobble in enumerate(noise[4:], start=4):
        est.update(k * 0.125, [Person(1.0 + 0.125 * k + wobble, 2.0, track_id=7)])
    vn, ve = est.velocity(7)
    assert vn == pytest.approx(1.0, abs=0.15) and ve == 0.0  # +-0.1 m per frame; 1 m/s walker
    est.update(1.0, [Person(0.0, 0.0, track_id=0)])  # untracked people have no history
    assert est.velocity(0) is None


def test_old_samples_leave_the_window_and_gone_tracks_are_dropped():
    est = MotionEstimator(window_s=1.0, min_samples=2, min_span_s=0.1)
    est.update(0.0, [Person(0.0, 0.0, track_id=1)])
    est.update(0.5, [Person(0.0, 0.0, track_id=1)])
    est.update(1.25, [Person(1.0, 0.0, track_id=1)])  # the sample at 0.0 is out: (0.5, 0) -> (1.25, 1)
    assert est.velocity(1) == pytest.approx((4 / 3, 0.0))
    est.update(2.5, [])
    assert est.velocity(1) is None


def test_fast_estimates_are_clipped():
    est = MotionEstimator(min_samples=2, min_span_s=0.1, max_speed=3.0)
    est.update(0.0, [Person(0.0, 0.0, track_id=1)])
    est.update(0.5, [Person(0.0, 5.0, track_id=1)])
    assert est.velocity(1) == pytest.approx((0.0, 3.0))


def test_closest_approach_within_the_horizon():
    assert closest_approach((3.0, 0.0), (-1.0, 0.0), (0.0, 0.0), 2.0) == pytest.approx(1.0)
    assert closest_approach((3.0, 0.0), (-1.0, 0.0), (0.0, 0.0), 5.0) == pytest.approx(0.0)
    assert closest_approach((2.0, -2.0), (0.0, 1.0), (0.0, 0.0), 10.0) == pytest.approx(2.0)
    assert closest_approach((1.0, 0.0), (1.0, 0.0), (0.0, 0.0), 3.0) == pytest.approx(1.0)  # walking away
    assert closest_approach((1.0, 0.0), (0.0, 0.0), (0.0, 0.0), 3.0) == pytest.approx(1.0)
