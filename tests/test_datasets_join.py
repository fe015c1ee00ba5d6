"""Recordings on disk, capture from a video file, and the ground-truth join by time and bearing."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from ground.datasets.gt_join import FrameDetections, JoinSettings, TruthTracks, frames_from_dataset, join
from ground.datasets.records import Box, Dataset, ImageRecord, ObjectLabel
from ground.datasets.recordings import RecordingWriter, read_recording
from ground.datasets.tables import TrajectoryPoint
from ground.recording import record
from ground.synth.renderer import render_frames
from ground.synth.scene import plan_recording
from panodock.fisheye import FisheyeCamera

CAM_N, CAM_E, OFFSET = 5.0, -2.0, 100.0


def _scenario() -> tuple[list[FrameDetections], list[TrajectoryPoint], FisheyeCamera, list[dict[int, float]]]:
    """Boxes at the even frames of a 20 fps recording, world-frame truth at the odd ones."""
    plan = plan_recording("j", 4, 24, size=(320, 320), kind="outdoor", people=(3, 3), fps=20.0, distractors=False)
    frames = render_frames(plan)
    detections, truth, want = [], [], []
    for f in frames:
        if f.index % 2 == 0:
            seen = [p for p in f.people if p.box is not None and p.visibility > 0.95]
            detections.append(FrameDetections("j", f.index, f.t, tuple(Box(*p.box) for p in seen)))
            want.append({p.track_id: p.distance for p in seen})
        else:
            truth += [TrajectoryPoint(f.t + OFFSET, p.track_id, p.north + CAM_N, p.east + CAM_E) for p in f.people]
    return detections[1:-1], truth, plan.camera, want[1:-1]


def test_join_pairs_boxes_with_interpolated_truth() -> None:
    detections, truth, camera, want = _scenario()
    result = join(detections, truth, camera, JoinSettings(camera_north=CAM_N, camera_east=CAM_E, time_offset=OFFSET))
    assert len(result.rows) == sum(len(w) for w in want) > 10
    by_frame = {d.frame: w for d, w in zip(detections, want)}
    for row in result.rows:
        assert row.distance == pytest.approx(by_frame[row.frame][row.track_id], abs=0.05)
    assert result.unmatched_boxes == 0
    # trajectories are relative to the camera, at the frame times
    assert {p.t for p in result.trajectory} == {d.t for d in detections}


def test_join_leaves_out_what_does_not_match() -> None:
    camera = FisheyeCamera.centred(100, 100)
    truth = [TrajectoryPoint(0.0, 1, 2.0, 0.0), TrajectoryPoint(1.0, 1, 2.0, 0.0),
             TrajectoryPoint(0.0, 2, 0.0, 2.0), TrajectoryPoint(5.0, 2, 0.0, 2.0)]
    # one box due north (track 1), one due south (nobody): track 2 is in a gap of its log
    frame = FrameDetections("r", 0, 0.5, (Box(0.5, 0.2, 0.1, 0.1), Box(0.5, 0.8, 0.1, 0.1)))
    result = join([frame], truth, camera, JoinSettings(max_gap=1.0))
    (row,) = result.rows
    assert (row.track_id, row.distance) == (1, pytest.approx(2.0))
    assert result.unmatched_boxes == 1 and result.unmatched_tracks == 0
    assert TruthTracks(truth).at(0.5, 10.0)[2] == pytest.approx((0.0, 2.0))


def test_frames_from_dataset_takes_times_from_frames_csv() -> None:
    ds = Dataset(("person",), (ImageRecord("frames/000003.jpg", 64, 64, (ObjectLabel(Box(0.5, 0.5, 0.1, 0.1)),)),))
    (fd,) = frames_from_dataset(ds, {"000003": 12.5}, recording="bag1")
    assert (fd.recording, fd.frame, fd.t, len(fd.boxes)) == ("bag1", 3, 12.5, 1)
    with pytest.raises(ValueError, match="no capture time"):
        frames_from_dataset(ds)


def test_recording_round_trip(tmp_path: Path) -> None:
    cam = FisheyeCamera.centred(32, 32)
    with RecordingWriter(tmp_path / "r", "pad-a", source="test", camera=cam) as writer:
        for i in range(3):
            writer.add(np.full((32, 32, 3), i * 40, np.uint8), 10.0 + i * 0.1)
        with pytest.raises(ValueError, match="non-decreasing"):
            writer.add(np.zeros((32, 32, 3), np.uint8), 1.0)
    rec = read_recording(tmp_path / "r")
    assert rec.recording_id == "pad-a" and rec.camera == cam
    assert [f.t for f in rec.frames] == pytest.approx([10.0, 10.1, 10.2])
    assert cv2.imread(str(rec.path(rec.frames[2])))[0, 0, 0] == pytest.approx(80, abs=3)
    with pytest.raises(ValueError, match="already holds a recording"):
        RecordingWriter(tmp_path / "r", "again")


def test_record_from_a_video_file(tmp_path: Path) -> None:
    video = tmp_path / "clip.avi"
    out = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48))
    if not out.isOpened():
        pytest.skip("no MJPG video writer in this OpenCV build")
    for i in range(12):
        out.write(np.full((48, 64, 3), 20 * i, np.uint8))
    out.release()
    summary = record(str(video), tmp_path / "rec", max_frames=8, every=2, start_time=50.0)
    rec = read_recording(tmp_path / "rec")
    assert summary.frames == 6 == len(rec.frames)  # 12 frames, every second one
    times = [f.t for f in rec.frames]
    assert all(b > a for a, b in zip(times, times[1:]))
    assert times[1] - times[0] == pytest.approx(0.2, abs=0.011) and times[0] == pytest.approx(50.0, abs=0.11)
    with pytest.raises(ValueError, match="cannot open"):
        record(str(tmp_path / "missing.avi"), tmp_path / "none")


def test_join_files_end_to_end(tmp_path: Path) -> None:
    from ground.datasets.gt_join import join_files
    from ground.datasets.tables import read_distance_table, read_trajectories, write_trajectories
    from ground.datasets.yolo import write_labels

    cam = FisheyeCamera.centred(64, 64, yaw_rad=math.pi / 2)  # camera x points east
    with RecordingWriter(tmp_path / "rec", "bag3", camera=cam) as writer:
        for i in range(3):
            writer.add(np.zeros((64, 64, 3), np.uint8), 20.0 + i)
    # an annotator's YOLO labels beside the frames: one person straight "up" in the image = east
    (tmp_path / "rec" / "labels").mkdir()
    boxes = Dataset(("person",), tuple(
        ImageRecord(f"frames/{i:06d}.jpg", 64, 64, (ObjectLabel(Box(0.5, 0.2, 0.1, 0.1)),)) for i in range(3)
    ))
    write_labels(tmp_path / "rec", boxes.images)  # frames/x.jpg -> frames/x.txt
    write_trajectories(tmp_path / "uwb.csv", [TrajectoryPoint(20.0 + i, 9, 1.0, 3.0 + i) for i in range(3)])
    result = join_files(tmp_path / "rec", tmp_path / "rec", tmp_path / "uwb.csv",
                        distance_table=tmp_path / "d.csv", trajectory_csv=tmp_path / "t.csv",
                        settings=JoinSettings(camera_north=1.0))
    rows = read_distance_table(tmp_path / "d.csv")
    assert [(r.recording, r.frame, r.track_id, r.distance) for r in rows] == [
        ("bag3", 0, 9, 3.0), ("bag3", 1, 9, 4.0), ("bag3", 2, 9, 5.0)]
    assert len(read_trajectories(tmp_path / "t.csv")) == 3 and result.unmatched_boxes == 0
