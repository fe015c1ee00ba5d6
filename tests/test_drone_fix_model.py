"""The modelled pad camera: its fixes carry the measured ray error and feed the air unit's filter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from air.pad_fix import PadFixConfig, PadFixFilter, PositionHistory, ReceivedFix
from panodock.drone_fix_codec import decode_fix, encode_fix
from panodock.harness.sim.drone_fix_model import DroneFixModel


def test_ray_error_has_the_measured_median_and_nothing_is_seen_near_the_horizon():
    model = DroneFixModel(miss_rate=0.0, wrong_rate=0.0)
    rng = np.random.default_rng(0)
    beacon = np.array([0.6, -0.4, -2.0])
    truth = beacon / np.linalg.norm(beacon)
    angles = []
    for k in range(2000):
        fix = model.fix(tuple(beacon), 2.0, time_boot_ms=k, frame_seq=k, pad_id=1, rng=rng)
        angles.append(math.degrees(math.acos(min(1.0, float(np.dot(fix.direction, truth))))))
        assert decode_fix(encode_fix(fix)).pad_id == 1  # fits the wire format
    assert float(np.median(angles)) == pytest.approx(0.08, rel=0.08)
    assert model.fix((5.0, 0.0, -0.5), 0.5, time_boot_ms=0, frame_seq=0, pad_id=1, rng=rng) is None


def test_modelled_fixes_recover_a_drifted_pad_position_through_the_filter():
    # The vehicle hovers 1 cm north of the pad, 2 m up, but PX4 places it at (0.8, -0.3): the pad is
    # at (0.79, -0.3) in PX4's local frame, not at the take-off point (0, 0) it was given.
    model = DroneFixModel(miss_rate=0.0, wrong_rate=0.0)
    rng = np.random.default_rng(1)
    history = PositionHistory()
    filt = PadFixFilter(PadFixConfig(beacon_landed_m=0.0), pad_position=(0.0, 0.0, 0.0))
    for k in range(60):
        t = k / 30
        history.add(t, (0.8, -0.3, -2.0))
        fix = model.fix((0.01, 0.0, -2.0), 2.0, time_boot_ms=int(t * 1000), frame_seq=k, pad_id=1, rng=rng)
        filt.update(ReceivedFix(fix, t + 0.03, t), history, now=t + 0.03)
    off = filt.offset(2.0)
    assert off.valid
    assert (off.north, off.east) == pytest.approx((0.79, -0.3), abs=0.03)
