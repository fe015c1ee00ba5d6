"""Localization: paper eqs. 1-2 on known boxes through the calibrated centre, yaw and camera offset;
APE and cosine similarity with missed frames left out."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ground.datasets.tables import TrajectoryPoint
from ground.localization.evaluate import average_positioning_error, cosine_similarity, evaluate
from ground.localization.locate import localize_boxes
from panodock.fisheye import FisheyeCamera


def cam(yaw_deg: float = 0.0, cx: float = 320.0, cy: float = 320.0) -> FisheyeCamera:
    return FisheyeCamera.centred(640, 640, cx=cx, cy=cy, yaw_rad=math.radians(yaw_deg))


def test_box_above_the_centre_is_north_at_its_distance():
    north, east = localize_boxes([[300.0, 40.0, 340.0, 120.0]], [2.5], cam())  # centre (320, 80)
    assert north.tolist() == pytest.approx([2.5]) and east.tolist() == pytest.approx([0.0], abs=1e-12)


def test_eq1_uses_the_calibrated_centre_not_the_image_centre():
    # box centre (330, 100) is straight "up" from a circle centred at (330, 300): due north
    north, east = localize_boxes([[320.0, 90.0, 340.0, 110.0]], [3.0], cam(cx=330.0, cy=300.0))
    assert (north[0], east[0]) == pytest.approx((3.0, 0.0), abs=1e-12)
    # with the image centre (paper's w/2, h/2) it would be off north by atan(10 / 220)
    north, east = localize_boxes([[320.0, 90.0, 340.0, 110.0]], [3.0], cam())
    assert math.degrees(math.atan2(-east[0], north[0])) == pytest.approx(math.degrees(math.atan2(10, 220)))


def test_left_of_centre_is_camera_plus_y_and_yaw_rotates_it():
    box = [[20.0, 300.0, 60.0, 340.0]]  # centre (40, 320): image left = camera +y
    n0, e0 = localize_boxes(box, [2.0], cam(0.0))
    assert (n0[0], e0[0]) == pytest.approx((0.0, 2.0), abs=1e-12)
    n90, e90 = localize_boxes(box, [2.0], cam(90.0))  # camera x east: camera +y is south
    assert (n90[0], e90[0]) == pytest.approx((-2.0, 0.0), abs=1e-12)
    n45, e45 = localize_boxes([[300.0, 40.0, 340.0, 120.0]], [math.sqrt(2)], cam(45.0))
    assert (n45[0], e45[0]) == pytest.approx((1.0, 1.0))


def test_camera_offset_is_added_after_rotation():
    north, east = localize_boxes([[300.0, 40.0, 340.0, 120.0], [20.0, 300.0, 60.0, 340.0]], [1.0, 2.0],
                                 cam(90.0), camera_ne=(10.0, -5.0))
    np.testing.assert_allclose(north, [10.0, 8.0], atol=1e-12)
    np.testing.assert_allclose(east, [-4.0, -5.0], atol=1e-12)


def test_metrics_on_known_points():
    pred = [[3.0, 0.0], [0.0, 2.0]]
    true = [[4.0, 0.0], [2.0, 2.0]]
    assert average_positioning_error(pred, true) == pytest.approx(1.5)
    assert cosine_similarity(pred, true) == pytest.approx((1.0 + math.sqrt(0.5)) / 2)
    assert cosine_similarity([[1.0, 1.0]], [[3.0, 3.0]], camera_ne=(1.0, 0.0)) == pytest.approx(3 / math.sqrt(13))
    with pytest.raises(ValueError):
        average_positioning_error([[1.0, 2.0]], [])
    with pytest.raises(ValueError, match="undefined"):
        cosine_similarity([[0.0, 0.0]], [[1.0, 0.0]])


def test_evaluate_leaves_missed_frames_out_and_counts_them():
    truth = [TrajectoryPoint(t, 1, 2.0 + t, 0.0) for t in (0.0, 1.0, 2.0, 3.0)]
    truth += [TrajectoryPoint(t, 2, 0.0, -3.0) for t in (0.0, 1.0, 2.0, 3.0)]
    predicted = [TrajectoryPoint(0.0, 1, 2.5, 0.0), TrajectoryPoint(2.0, 1, 4.0, 0.0),  # t=1, 3 missed
                 TrajectoryPoint(0.0, 2, 0.0, -3.0), TrajectoryPoint(1.0, 2, 0.0, -2.0),
                 TrajectoryPoint(1.0, 9, 5.0, 5.0)]  # an id nobody has: a false positive
    report = evaluate(predicted, truth, frame_times=[0.0, 1.0, 2.0, 3.0])
    by_id = {s.track_id: s for s in report.tracks}
    assert (by_id[1].frames, by_id[1].missed) == (2, 2)
    assert by_id[1].ape == pytest.approx(0.25) and by_id[1].cossim == pytest.approx(1.0)
    assert (by_id[2].frames, by_id[2].missed, by_id[2].ape) == (2, 2, pytest.approx(0.5))
    assert report.unmatched_predictions == 1
    assert report.overall.frames == 4 and report.overall.ape == pytest.approx(0.375)


def test_nearest_matching_pairs_each_prediction_with_one_person_within_the_gate():
    truth = [TrajectoryPoint(0.0, 1, 2.0, 0.0), TrajectoryPoint(0.0, 2, -2.0, 0.0)]
    predicted = [TrajectoryPoint(0.0, 40, -1.8, 0.0), TrajectoryPoint(0.0, 41, 2.3, 0.0),
                 TrajectoryPoint(0.0, 42, 0.0, 6.0)]
    report = evaluate(predicted, truth, match="nearest", gate_m=1.0)
    assert [(s.track_id, round(s.ape, 6)) for s in report.tracks] == [(1, 0.3), (2, 0.2)]
    assert report.unmatched_predictions == 1
    with pytest.raises(ValueError, match="match"):
        evaluate(predicted, truth, match="closest")


def test_ground_truth_is_interpolated_but_not_across_gaps():
    truth = [TrajectoryPoint(0.0, 1, 2.0, 0.0), TrajectoryPoint(0.2, 1, 2.2, 0.0), TrajectoryPoint(5.0, 1, 9.0, 0.0)]
    report = evaluate([TrajectoryPoint(0.1, 1, 2.1, 0.0), TrajectoryPoint(3.0, 1, 6.0, 0.0)], truth, max_gap_s=0.5)
    (score,) = report.tracks
    assert (score.frames, score.missed) == (1, 0) and score.ape == pytest.approx(0.0, abs=1e-12)
    assert report.unmatched_predictions == 1  # t = 3 falls in a 4.8 s gap: no ground truth there


def test_the_live_pipeline_imports_no_evaluation_or_plotting_code():
    script = ("import sys\n"
              "import ground.cli, ground.pipeline.build, ground.pipeline.runner\n"
              "print(sorted(m for m in sys.modules if m.startswith(('ground.localization.evaluate', 'ground.datasets',"
              " 'panodock.figures', 'matplotlib')) or m.endswith(('eval_cli', '.plots'))))\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).resolve().parents[1])
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
