"""The pad's drone fix: beacon pixels, the ray and its range, the search windows (tiny inputs)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ground.drone_fix.beacon import BeaconConfig, SearchWindow, find_beacon, find_beacons
from ground.drone_fix.fixer import DroneFixer, FixerConfig
from ground.drone_fix.locate import expected_diameter_px, intersect, locate
from panodock.drone_fix_codec import (FLAG_NEAR_HORIZON, FLAG_RANGE_FROM_HEIGHT, FLAG_SEARCH_PREDICTED,
                                      FLAG_SIZE_MISMATCH)
from panodock.fisheye import FisheyeCamera

CAM = FisheyeCamera.centred(320, 320, yaw_rad=math.radians(30.0))
LED = (100, 255, 140)  # BGR


def _sky() -> np.ndarray:
    img = np.zeros((320, 320, 3), np.uint8)
    img[:] = (200, 150, 110)  # blue sky
    return img


def _disc(img, u, v, r, colour=LED):
    """Every pixel whose centre lies within ``r`` of ``(u, v)``."""
    cols = np.arange(img.shape[1]) + 0.5
    rows = np.arange(img.shape[0]) + 0.5
    img[(cols[None, :] - u) ** 2 + (rows[:, None] - v) ** 2 <= r * r] = colour


def test_a_green_disc_is_found_at_its_centre_and_white_or_dark_green_is_not():
    img = _sky()
    _disc(img, 200.5, 120.5, 3)
    _disc(img, 60.5, 60.5, 8, (255, 255, 255))  # the sun: no green excess
    _disc(img, 60.5, 250.5, 8, (40, 140, 50))  # grass: green but dark
    blob = find_beacon(img, None)
    assert blob is not None and blob.candidates == 1
    assert (blob.u, blob.v) == pytest.approx((200.5, 120.5), abs=1e-9)
    assert blob.area == 29 and not blob.clipped


def test_the_window_limits_the_search_and_flags_a_cut_beacon():
    img = _sky()
    _disc(img, 200.5, 120.5, 3)
    assert find_beacon(img, SearchWindow(100.0, 100.0, 30.0)) is None
    edge = find_beacon(img, SearchWindow(190.0, 120.0, 9.0))
    assert edge is not None and edge.clipped
    assert find_beacons(img, SearchWindow(200.0, 120.0, 20.0), BeaconConfig(min_peak=256)) == []


def test_intersection_recovers_the_point_and_the_covariance_is_symmetric():
    point = np.array([0.8, -0.6, -2.5])  # pad frame, 2.5 m above the camera
    u, v = CAM.project(point, frame="pad")
    assert intersect(CAM, u, v, 2.5) == pytest.approx(point, abs=1e-9)
    diam = expected_diameter_px(CAM, u, v, float(np.linalg.norm(point)), 0.05)
    got = locate(CAM, u, v, diameter_px=diam, clipped=False, height_m=2.5, height_sd_m=0.1)
    assert got is not None
    assert got.position == pytest.approx(tuple(point), abs=1e-9)
    assert got.flags == FLAG_RANGE_FROM_HEIGHT and got.size_ratio == pytest.approx(1.0)
    assert np.allclose(got.covariance, got.covariance.T) and np.all(np.linalg.eigvalsh(got.covariance) > 0)
    # the height error moves the point along the ray: down's sd is the height's
    assert math.sqrt(got.covariance[2, 2]) == pytest.approx(0.1, rel=1e-3)
    assert got.bearing_rad == pytest.approx(math.atan2(-0.6, 0.8))


def test_size_check_and_range_from_size():
    point = np.array([3.0, 0.0, -0.6])  # 11 degrees above the horizon
    u, v = CAM.project(point, frame="pad")
    diam = expected_diameter_px(CAM, u, v, float(np.linalg.norm(point)), 0.05)
    big = locate(CAM, u, v, diameter_px=10 * diam + 5, clipped=False, height_m=0.6, height_sd_m=0.1)
    assert big is not None and big.flags == FLAG_RANGE_FROM_HEIGHT | FLAG_SIZE_MISMATCH | FLAG_NEAR_HORIZON
    coarse = locate(CAM, u, v, diameter_px=diam, clipped=False, height_m=None, height_sd_m=0.0)
    assert coarse is not None and not coarse.flags & FLAG_RANGE_FROM_HEIGHT
    assert coarse.position == pytest.approx(tuple(point), abs=1e-6)
    assert locate(CAM, *CAM.project(np.array([3.0, 0.0, -0.1]), frame="pad"), diameter_px=3.0, clipped=False,
                  height_m=0.1, height_sd_m=0.1) is None  # 2 degrees up: no range


def test_fixer_searches_scans_then_predicted_windows_then_tracks():
    fixer = DroneFixer(FixerConfig(scan_every=3))
    assert fixer.plan(CAM, 0.0) == ("scan", None)
    fixer.stats.frames = 1
    assert fixer.plan(CAM, 0.0) is None  # between scans
    fixer.observe_vehicle(1.0, 0.5, -2.0, at=0.0)
    mode, window = fixer.plan(CAM, 0.1)
    assert mode == "predicted" and window.half > 40
    assert (window.u, window.v) == pytest.approx(tuple(CAM.project(np.array([1.0, 0.5, -2.05]), frame="pad")))
    assert fixer.plan(CAM, 2.5) is None  # the report is too old


def test_fixer_finds_a_drawn_beacon_and_ranges_it_with_the_reported_height():
    point = np.array([0.4, 0.3, -2.05])
    u, v = CAM.project(point, frame="pad")
    img = _sky()
    _disc(img, u, v, 1.5)
    fixer = DroneFixer()
    fixer.observe_vehicle(1.5, -0.5, -2.0, at=0.0)  # 1.4 m off, the beacon 5 cm below the report
    first = fixer.process(img, CAM, t=0.05, frame_seq=7, time_boot_ms=50, pad_id=3)
    assert first is not None and first.mode == "predicted"
    assert first.fix.position == pytest.approx(tuple(point), abs=0.01)
    assert first.fix.flags & FLAG_SEARCH_PREDICTED and first.fix.pad_id == 3 and first.fix.time_boot_ms == 50
    second = fixer.process(img, CAM, t=0.1, frame_seq=8, time_boot_ms=100, pad_id=3)
    assert second is not None and second.mode == "tracking"
    assert fixer.stats.found == 2 and fixer.stats.tracked == 1


def test_eval_drone_fix_writes_its_table_between_the_markers(tmp_path):
    from panodock.harness.cli import main

    doc = tmp_path / "drone_fix.md"
    doc.write_text("# title\n\n<!-- drone-fix-table:begin -->\nold\n<!-- drone-fix-table:end -->\n\ntail\n")
    assert main(["eval", "drone-fix", "--recordings", "1", "--frames", "2", "--size", "320",
                 "--markdown", str(doc)]) == 0
    text = doc.read_text()
    assert "old" not in text and text.startswith("# title") and text.endswith("tail\n")
    rows = [line for line in text.splitlines() if line.startswith("| ") and " m | " in line[:10]]
    assert len(rows) == 15  # five heights, three conditions
