"""PANODOCK_DRONE_FIX: exact values through the generated bindings' bytes, and refused nonsense."""

from __future__ import annotations

import math

import numpy as np
import pytest

from panodock.dialect import mavlink
from panodock.drone_fix_codec import (FLAG_NEAR_HORIZON, FLAG_RANGE_FROM_HEIGHT, DroneFix, decode_fix,
                                      encode_fix)


def _fix(**over) -> DroneFix:
    values = dict(time_boot_ms=123_456, frame_seq=9, latency_ms=38, pad_id=2, position=(0.5, -1.25, -3.0),
                  covariance=((0.0004, 0.0002, -0.0003), (0.0002, 0.0016, 0.0006), (-0.0003, 0.0006, 0.0225)),
                  direction=(0.6, -0.0, -0.8), quality=0.9, flags=FLAG_RANGE_FROM_HEIGHT | FLAG_NEAR_HORIZON,
                  size_ratio=1.37)
    values.update(over)
    return DroneFix(**values)


def _through_bytes(msg):
    mav = mavlink.MAVLink(None, srcSystem=200, srcComponent=100)
    return mav.decode(bytearray(msg.pack(mav)))


def test_fix_round_trips_through_the_wire_format_exactly():
    got = decode_fix(_through_bytes(encode_fix(_fix())))
    assert (got.time_boot_ms, got.frame_seq, got.latency_ms, got.pad_id) == (123_456, 9, 38, 2)
    assert got.position == (0.5, -1.25, -3.0)
    assert got.direction == pytest.approx((0.6, 0.0, -0.8), abs=1e-12)
    assert got.flags == FLAG_RANGE_FROM_HEIGHT | FLAG_NEAR_HORIZON
    assert (got.quality, got.size_ratio) == (0.9, 1.37)
    sd = np.sqrt(np.diag(got.covariance_matrix))
    assert sd == pytest.approx([0.02, 0.04, 0.15])
    corr = got.covariance_matrix / np.outer(sd, sd)
    assert corr[0, 1] == pytest.approx(0.25) and corr[0, 2] == pytest.approx(-0.1) and corr[1, 2] == pytest.approx(0.1)
    assert got.elevation_rad == pytest.approx(math.asin(0.8))
    assert got.bearing_rad == pytest.approx(0.0)


def test_positions_saturate_and_unknown_spreads_travel_as_unknown():
    msg = encode_fix(_fix(position=(400.0, -400.0, math.nan),
                          covariance=((math.inf, 0, 0), (0, 0.01, 0), (0, 0, 0.01))))
    assert (msg.north_cm, msg.east_cm) == (32767, -32767)
    assert msg.sd_north_mm == 0xFFFF
    with pytest.raises(ValueError, match="covariance unknown"):
        decode_fix(msg)


def test_a_direction_that_is_not_a_unit_vector_is_refused():
    msg = encode_fix(_fix())
    msg.dir_down = 0
    with pytest.raises(ValueError, match="not a unit vector"):
        decode_fix(msg)
