"""Tracking: a missed person is held for the hold time, a gone one is dropped, ids stay with people."""

from __future__ import annotations

import numpy as np
import pytest

from ground.tracking import Measurement, PersonTracker, TrackerConfig, assign


def test_missed_person_is_held_then_dropped():
    tracker = PersonTracker(TrackerConfig(hold_s=1.0))
    for t in (0.0, 0.1, 0.2):
        out = tracker.update(t, [Measurement(2.0, 0.0, 0.8)])
    assert [p.track_id for p in out] == [1] and out[0].detected
    for t in (0.3, 0.6, 1.0, 1.2):  # missed: still there, not detected, same id, at the same place
        out = tracker.update(t, [])
        assert [p.track_id for p in out] == [1]
        assert not out[0].detected and out[0].last_seen == 0.2 and out[0].confidence == 0.8
        assert out[0].north == pytest.approx(2.0, abs=1e-9) and out[0].east == pytest.approx(0.0, abs=1e-9)
    assert tracker.update(1.2000001, []) == ()  # 1.0 s after the last detection: gone
    assert tracker.active_ids == ()


def test_held_track_is_picked_up_again_with_its_id():
    tracker = PersonTracker(TrackerConfig(hold_s=1.0))
    tracker.update(0.0, [Measurement(3.0, 1.0)])
    tracker.update(0.5, [])
    out = tracker.update(0.9, [Measurement(3.1, 1.0)])
    assert [(p.track_id, p.detected, p.hits) for p in out] == [(1, True, 2)]


def test_walking_person_is_coasted_along_their_velocity():
    tracker = PersonTracker(TrackerConfig(hold_s=2.0, accel_std=0.5))
    for k in range(11):  # 1 m/s east, exactly
        tracker.update(0.1 * k, [Measurement(2.0, 0.1 * k)])
    (held,) = tracker.update(1.5, [])
    assert held.v_east == pytest.approx(1.0, abs=0.05)
    assert held.east == pytest.approx(1.5, abs=0.05) and held.north == pytest.approx(2.0, abs=0.01)


def test_two_people_keep_their_ids_and_a_newcomer_gets_the_next():
    tracker = PersonTracker()
    tracker.update(0.0, [Measurement(2.0, 0.0), Measurement(-2.0, 0.0)])
    out = tracker.update(0.1, [Measurement(-1.9, 0.0), Measurement(2.1, 0.0), Measurement(0.0, 4.0)])
    by_id = {p.track_id: (round(p.north), round(p.east)) for p in out}
    assert by_id == {1: (2, 0), 2: (-2, 0), 3: (0, 4)}


def test_detection_beyond_the_gate_starts_a_new_track():
    tracker = PersonTracker(TrackerConfig(gate_m=1.0, hold_s=0.5))
    tracker.update(0.0, [Measurement(1.0, 0.0)])
    out = tracker.update(0.1, [Measurement(3.0, 0.0)])
    assert [(p.track_id, p.detected) for p in out] == [(1, False), (2, True)]


def test_ids_run_from_1_to_255_then_wrap_skipping_those_in_use():
    tracker = PersonTracker(TrackerConfig(hold_s=0.0))
    t = 0.0
    for _ in range(254):  # each frame a new, unrelated person far from the last
        t += 1.0
        tracker.update(t, [Measurement(float(t % 2) * 5, 0.0)])
    assert tracker.active_ids == (254,)
    for expected in (255, 1, 2):
        t += 1.0
        tracker.update(t, [Measurement(float(t % 2) * 5, 0.0)])
        assert tracker.active_ids == (expected,)
    hold = PersonTracker(TrackerConfig(hold_s=100.0, gate_m=0.1))
    hold.update(0.0, [Measurement(float(i), 0.0) for i in range(255)])
    assert hold.active_ids == tuple(range(1, 256))
    out = hold.update(1.0, [Measurement(1000.0, 0.0)])  # no id left: reported untracked
    assert out[-1].track_id == 0 and len(out) == 256


def test_assignment_is_optimal_and_gated():
    cost = np.array([[1.0, 0.2], [0.3, 5.0]])
    assert sorted(assign(cost, gate=1.5)) == [(0, 1), (1, 0)]
    assert assign(np.array([[2.0]]), gate=1.5) == []
    assert assign(np.zeros((0, 3)), gate=1.0) == []


def test_bad_input_is_refused():
    tracker = PersonTracker()
    tracker.update(1.0, [])
    with pytest.raises(ValueError, match="backwards"):
        tracker.update(0.5, [])
    with pytest.raises(ValueError, match="finite"):
        tracker.update(2.0, [Measurement(float("nan"), 0.0)])
    with pytest.raises(ValueError):
        TrackerConfig(gate_m=0.0)
