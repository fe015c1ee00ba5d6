"""The air unit's pad-position filter: exact results on small synthetic fixes (pure, no I/O)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from air.pad_fix import PadFixConfig, PadFixFilter, PositionHistory, ReceivedFix
from panodock.drone_fix_codec import DroneFix

PAD = (0.0, 0.0, 0.0)  # take-off point in local NED
CFG = PadFixConfig(beacon_landed_m=0.0)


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


def test_first_fix_without_prior_sets_the_pad_from_the_vehicle_position_at_capture_time():
    # The vehicle believes it is at (1, 0, -2); the camera sees it straight above: the pad is at (1, 0).
    f = PadFixFilter(CFG, pad_position=PAD, prior=False)
    h = _history([(9.0, (0.0, 0.0, -2.0)), (10.0, (1.0, 0.0, -2.0))])
    v = f.update(ReceivedFix(_fix((0.0, 0.0, -2.0)), received_at=10.1, capture_at=10.0), h, now=10.1)
    assert (v.accepted, v.reason) == (True, "initialised")
    off = f.offset(10.1)
    assert (off.north, off.east) == pytest.approx((1.0, 0.0), abs=0.002)  # 0.1 s of pull to the take-off point
    # across the ray: the fix's 0.01 rad at 2 m and the estimate's jitter, plus 0.1 s of drift
    assert off.valid and off.sigma_m == pytest.approx(math.sqrt(0.02**2 + 0.03**2 + (1 - math.exp(-0.2 / CFG.tau_s)) * CFG.stationary_sigma_m**2),
                                                   rel=1e-3)


def test_latency_is_compensated_with_the_position_at_capture_time():
    # Moving north at 1 m/s; the frame was taken 0.3 s before it arrived (mapped through TIMESYNC).
    h = _history([(t / 10, (t / 10, 0.0, -2.0)) for t in range(0, 21)])
    f = PadFixFilter(CFG, pad_position=PAD, prior=False)
    f.update(ReceivedFix(_fix((1.7 - 0.2, 0.0, -2.0)), received_at=2.0, capture_at=1.7), h, now=2.0)
    assert f.offset(2.0).north == pytest.approx(0.2, abs=0.002)  # not 0.5, which the arrival position would give
    # without TIMESYNC, the pad's own latency is taken off the arrival time
    g = PadFixFilter(CFG, pad_position=PAD, prior=False)
    g.update(ReceivedFix(_fix((1.5 - 0.2, 0.0, -2.0), latency_ms=500), received_at=2.0, capture_at=None), h, now=2.0)
    assert g.offset(2.0).north == pytest.approx(0.2, abs=0.002)


def test_the_ray_counts_not_the_range_the_pad_gave():
    # The pad ranged the beacon with a wrong height (1 m); the ray says 45 degrees: at the vehicle's
    # own height of 2 m it is 2 m north of the camera, so the camera is at the local origin.
    h = _history([(0.0, (2.0, 0.0, -2.0)), (1.0, (2.0, 0.0, -2.0))])
    f = PadFixFilter(CFG, pad_position=PAD, prior=False)
    f.update(ReceivedFix(_fix((1.0, 0.0, -1.0)), 1.0, 0.5), h, now=1.0)
    assert f.offset(1.0).north == pytest.approx(0.0, abs=1e-9)


def test_rays_from_beside_the_pad_triangulate_a_wrong_height():
    # PX4's height is 0.5 m off (the camera sits at local down +0.5) and its position 0.4 m north,
    # 0.2 m west of the truth. The vehicle flies around beside the pad at 1.5-2.5 m: a ray met with
    # the believed height would put the pad up to 0.3 m off; together the rays find it.
    camera = np.array([0.4, -0.2, 0.5])
    f = PadFixFilter(PadFixConfig(beacon_landed_m=0.0, tau_s=600.0), pad_position=PAD)
    h = PositionHistory(span_s=60.0)
    worst_single = 0.0
    for k in range(300):
        t = k / 30
        a = 2 * math.pi * k / 150
        vehicle = camera + np.array([1.2 * math.cos(a), 1.2 * math.sin(a), -2.0 - 0.5 * math.sin(2 * a) - 0.5])
        h.add(t, tuple(vehicle))
        rel = vehicle - camera
        along = (vehicle[2] - 0.0) / (rel[2] / np.linalg.norm(rel))  # met at the believed pad height 0
        worst_single = max(worst_single, float(np.linalg.norm(vehicle[:2] - along * rel[:2] / np.linalg.norm(rel)
                                                              - camera[:2])))
        f.update(ReceivedFix(_fix(tuple(rel), sd=0.0), t, t), h, now=t)
    off = f.offset(10.0)
    assert f.counts["accepted"] == 299 and f.counts["held"] == 1  # the first, far from the prior, waits for the next
    assert worst_single > 0.25
    assert off.valid and (off.north, off.east, off.down) == pytest.approx(tuple(camera), abs=0.01)
    assert off.sigma_down_m < 0.25  # from 1 m: the parallax measures it, the drift keeps it from zero


def test_stale_fix_is_ignored_and_counted():
    f = PadFixFilter(CFG, pad_position=PAD)
    h = _history([(0.0, (0.0, 0.0, -2.0)), (2.0, (0.0, 0.0, -2.0))])
    v = f.update(ReceivedFix(_fix((0.0, 0.1, -2.0)), received_at=1.9, capture_at=1.2), h, now=1.9)
    assert (v.accepted, v.reason) == (False, "stale")
    assert f.counts["stale"] == 1 and f.events[-1]["decision"] == "stale" and f.events[-1]["age_s"] == 0.7
    assert not f.offset(1.9).valid and not f.has_fix


def test_fix_outside_the_history_or_near_the_horizon_is_ignored():
    f = PadFixFilter(CFG, pad_position=PAD)
    h = _history([(5.0, (0.0, 0.0, -2.0))])
    assert f.update(ReceivedFix(_fix((0.0, 0.1, -2.0)), 4.9, 4.8), h, now=4.9).reason == "no_history"
    assert f.update(ReceivedFix(_fix((5.0, 0.0, -0.1)), 5.0, 5.0), h, now=5.0).reason == "no_range"
    assert f.counts["no_history"] == 1 and f.counts["no_range"] == 1


def test_a_jump_beyond_the_gate_is_rejected_and_logged_then_consistent_jumps_reset():
    # The vehicle hovers right above the pad; at 1 s PX4's estimate jumps 1.5 m west (an estimator
    # reset) while the camera still sees it straight above: the pad "moved" to (0, -1.5).
    cfg = PadFixConfig(beacon_landed_m=0.0, reset_after=5)
    f = PadFixFilter(cfg, pad_position=PAD, prior=False)
    h = _history([(0.0, (0.0, 0.0, -2.0)), (0.99, (0.0, 0.0, -2.0)), (1.0, (0.0, -1.5, -2.0)),
                  (10.0, (0.0, -1.5, -2.0))])
    above = _fix((0.0, 0.0, -2.0))
    for k in range(20):
        assert f.update(ReceivedFix(above, k * 0.05, k * 0.05), h, now=k * 0.05).accepted
    v = f.update(ReceivedFix(above, 1.0, 1.0), h, now=1.0)
    assert (v.accepted, v.reason) == (False, "gated")
    assert v.innovation_m == pytest.approx(1.5, abs=1e-6) and v.mahalanobis > cfg.gate_sigma
    assert f.counts["gated"] == 1 and f.events[-1]["decision"] == "gated"
    assert f.offset(1.0).east == pytest.approx(0.0, abs=1e-6) and f.offset(1.0).valid
    verdicts = [f.update(ReceivedFix(above, 1.0 + k * 0.05, 1.0 + k * 0.05), h, now=1.0 + k * 0.05).reason
                for k in range(1, 3)]
    assert verdicts == ["gated", "gated"]
    off = f.offset(1.1)  # three in a row disagree: not valid, and by how much
    assert not off.valid and off.disagreement_m == pytest.approx(1.5, abs=1e-6)
    verdicts = [f.update(ReceivedFix(above, 1.0 + k * 0.05, 1.0 + k * 0.05), h, now=1.0 + k * 0.05).reason
                for k in range(3, 5)]
    assert verdicts == ["gated", "reset"]  # five in a row that agree: the frame jumped
    assert f.counts["resets"] == 1
    assert f.offset(1.2).east == pytest.approx(-1.5, abs=1e-6)


def test_validity_needs_a_recent_fix_and_a_small_uncertainty():
    f = PadFixFilter(CFG, pad_position=PAD)
    assert not f.offset(0.0).valid
    h = _history([(0.0, (0.0, 0.0, -2.0)), (10.0, (0.0, 0.0, -2.0))])
    f.update(ReceivedFix(_fix((0.0, 0.0001, -2.0), sd=0.5), 0.1, 0.1), h, now=0.1)
    off = f.offset(0.1)
    assert not off.valid and off.reason.startswith("uncertain")
    for k in range(2, 40):
        f.update(ReceivedFix(_fix((0.0, 0.0001, -2.0), sd=0.05), k * 0.05, k * 0.05), h, now=k * 0.05)
    assert f.offset(2.0).valid and f.pad_position_local(2.0) == pytest.approx((0.0, 0.0, 0.0), abs=1e-3)
    assert not f.offset(3.5).valid and f.pad_position_local(3.5) is None  # 1.5 s without a fix


def test_a_single_far_fix_is_held_and_two_that_agree_are_taken():
    # Settled on the pad at (0, 0); one frame sees a lamp 0.5 m east (within the gate, far beyond the
    # fix's own noise): held, the estimate does not move. Then the pad really is 0.2 m east for two frames.
    f = PadFixFilter(CFG, pad_position=PAD, prior=False)
    h = _history([(0.0, (0.0, 0.0, -2.0)), (10.0, (0.0, 0.0, -2.0))])
    above = _fix((0.0, 0.0, -2.0), sd=0.01)
    for k in range(20):
        f.update(ReceivedFix(above, k * 0.05, k * 0.05), h, now=k * 0.05)
    f._p = f._p + np.diag([0.04, 0.04, 0.0])  # as after a second without fixes
    assert f.update(ReceivedFix(_fix((0.0, 0.5, -2.0), sd=0.01), 1.0, 1.0), h, now=1.0).reason == "held"
    assert f.offset(1.0).east == pytest.approx(0.0, abs=1e-6) and f.counts["held"] == 1
    shifted = _fix((0.0, -0.2, -2.0), sd=0.01)  # the vehicle seen 0.2 m west of the camera: the camera is east
    assert f.update(ReceivedFix(shifted, 1.3, 1.3), h, now=1.3).reason == "held"  # too late to confirm the lamp
    assert f.update(ReceivedFix(shifted, 1.33, 1.33), h, now=1.33).reason == "accepted"
    assert f.offset(1.33).east > 0.1
