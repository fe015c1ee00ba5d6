"""The air unit's pad-offset filter: exact results on small synthetic fixes (pure, no I/O)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from air.pad_fix import PadFixConfig, PadFixFilter, PositionHistory, ReceivedFix
from panodock.drone_fix_codec import DroneFix

PAD = (0.0, 0.0, 0.0)  # take-off point in local NED
CFG = PadFixConfig(beacon_landed_m=0.0, height_sd_m=0.0)


def _fix(rel, *, sd=0.02, latency_ms=0, t_ms=0) -> DroneFix:
    """The fix of a beacon at ``rel`` (pad frame, from the camera)."""
    d = np.asarray(rel, float) / np.linalg.norm(rel)
    cov = tuple(tuple(v) for v in np.diag([sd**2, sd**2, 0.01]))
    return DroneFix(t_ms, 0, latency_ms, 1, tuple(rel), cov, tuple(d), 1.0, 1, 1.0)


def _history(points):
    h = PositionHistory(span_s=60.0)
    for t, p in points:
        h.add(t, p)
    return h


def test_history_interpolates_and_refuses_outside_its_span():
    h = _history([(0.0, (0.0, 0.0, -2.0)), (1.0, (1.0, 2.0, -2.0))])
    assert h.at(0.25).tolist() == [0.25, 0.5, -2.0]
    assert h.at(-0.1) is None
    assert h.at(1.05, hold_s=0.1).tolist() == [1.0, 2.0, -2.0]
    assert h.at(1.2, hold_s=0.1) is None


def test_first_fix_without_prior_sets_the_offset_from_the_vehicle_position_at_capture_time():
    # The vehicle believes it is at (1, 0, -2); the camera sees it 0.5 m north, 2 m up: the pad is at (0.5, 0).
    f = PadFixFilter(CFG, pad_position=PAD, prior=False)
    h = _history([(9.0, (0.0, 0.0, -2.0)), (10.0, (1.0, 0.0, -2.0))])
    v = f.update(ReceivedFix(_fix((0.5, 0.0, -2.0)), received_at=10.1, capture_at=10.0), h, now=10.1)
    assert (v.accepted, v.reason) == (True, "initialised")
    off = f.offset(10.1)
    assert (off.north, off.east) == pytest.approx((0.5, 0.0))
    assert off.valid and off.sigma_m == pytest.approx(math.sqrt(0.02**2 + 0.05**2 * 0.1))


def test_latency_is_compensated_with_the_position_at_capture_time():
    # Moving north at 1 m/s; the frame was taken 0.3 s before it arrived (mapped through TIMESYNC).
    h = _history([(t / 10, (t / 10, 0.0, -2.0)) for t in range(0, 21)])
    f = PadFixFilter(CFG, pad_position=PAD, prior=False)
    f.update(ReceivedFix(_fix((1.7 - 0.2, 0.0, -2.0)), received_at=2.0, capture_at=1.7), h, now=2.0)
    assert f.offset(2.0).north == pytest.approx(0.2)  # not 0.5, which the arrival position would give
    # without TIMESYNC, the pad's own latency is taken off the arrival time
    g = PadFixFilter(CFG, pad_position=PAD, prior=False)
    g.update(ReceivedFix(_fix((1.5 - 0.2, 0.0, -2.0), latency_ms=500), received_at=2.0, capture_at=None), h, now=2.0)
    assert g.offset(2.0).north == pytest.approx(0.2)


def test_own_height_intersection_uses_the_ray_not_the_pads_range():
    # The pad ranged the beacon with a wrong height (1 m), the ray says 45 degrees: at the vehicle's
    # own height of 2 m it is 2 m north of the camera.
    rel = (1.0, 0.0, -1.0)
    fix = _fix(rel)
    h = _history([(0.0, (2.0, 0.0, -2.0)), (1.0, (2.0, 0.0, -2.0))])
    f = PadFixFilter(CFG, pad_position=PAD, prior=False)
    f.update(ReceivedFix(fix, 1.0, 0.5), h, now=1.0)
    assert f.offset(1.0).north == pytest.approx(0.0)
    g = PadFixFilter(PadFixConfig(own_height=False), pad_position=PAD, prior=False)
    g.update(ReceivedFix(fix, 1.0, 0.5), h, now=1.0)
    assert g.offset(1.0).north == pytest.approx(1.0)


def test_stale_fix_is_ignored_and_counted():
    f = PadFixFilter(CFG, pad_position=PAD)
    h = _history([(0.0, (0.0, 0.0, -2.0)), (2.0, (0.0, 0.0, -2.0))])
    v = f.update(ReceivedFix(_fix((0.0, 0.1, -2.0)), received_at=1.9, capture_at=1.2), h, now=1.9)
    assert (v.accepted, v.reason) == (False, "stale")
    assert f.counts["stale"] == 1 and f.events[-1]["decision"] == "stale" and f.events[-1]["age_s"] == 0.7
    assert not f.offset(1.9).valid


def test_fix_outside_the_history_is_ignored():
    f = PadFixFilter(CFG, pad_position=PAD)
    h = _history([(5.0, (0.0, 0.0, -2.0))])
    assert f.update(ReceivedFix(_fix((0.0, 0.1, -2.0)), 4.9, 4.8), h, now=4.9).reason == "no_history"


def test_a_jump_beyond_the_gate_is_rejected_and_logged_then_consistent_jumps_reset():
    cfg = PadFixConfig(beacon_landed_m=0.0, height_sd_m=0.0, reset_after=5)
    f = PadFixFilter(cfg, pad_position=PAD, prior=False)
    h = _history([(0.0, (0.0, 0.0, -2.0)), (10.0, (0.0, 0.0, -2.0))])
    for k in range(20):  # settle on the pad at (0, 0): vehicle right above it
        assert f.update(ReceivedFix(_fix((0.0, 0.0001, -2.0)), k * 0.05, k * 0.05), h, now=k * 0.05).accepted
    v = f.update(ReceivedFix(_fix((0.0, 1.5, -2.0)), 1.0, 1.0), h, now=1.0)  # the pad "moved" 1.5 m
    assert (v.accepted, v.reason) == (False, "gated")
    assert v.innovation_m == pytest.approx(1.5, abs=1e-3) and v.mahalanobis > cfg.gate_sigma
    assert f.counts["gated"] == 1 and f.events[-1]["decision"] == "gated"
    assert f.offset(1.0).east == pytest.approx(0.0, abs=1e-3)
    verdicts = [f.update(ReceivedFix(_fix((0.0, 1.5, -2.0)), 1.0 + k * 0.05, 1.0 + k * 0.05), h,
                         now=1.0 + k * 0.05).reason for k in range(1, 5)]
    assert verdicts == ["gated", "gated", "gated", "reset"]  # five in a row that agree: the frame jumped
    assert f.counts["resets"] == 1
    assert f.offset(1.2).east == pytest.approx(-1.5, abs=1e-3)


def test_validity_needs_a_recent_fix_and_a_small_uncertainty():
    f = PadFixFilter(CFG, pad_position=PAD)
    assert f.offset(0.0).reason == "no fix accepted recently" or not f.offset(0.0).valid
    h = _history([(0.0, (0.0, 0.0, -2.0)), (10.0, (0.0, 0.0, -2.0))])
    f.update(ReceivedFix(_fix((0.0, 0.0001, -2.0), sd=0.5), 0.1, 0.1), h, now=0.1)
    off = f.offset(0.1)
    assert not off.valid and off.reason.startswith("uncertain")
    for k in range(2, 40):
        f.update(ReceivedFix(_fix((0.0, 0.0001, -2.0), sd=0.05), k * 0.05, k * 0.05), h, now=k * 0.05)
    assert f.offset(2.0).valid and f.pad_position_local(2.0) == pytest.approx((0.0, 0.0, 0.0), abs=1e-3)
    assert not f.offset(3.5).valid and f.pad_position_local(3.5) is None  # 1.5 s without a fix
