"""Pair detections in recorded frames with a ground-truth track log (UWB, motion capture) by time.

The ground truth is a trajectory table (``t, id, x, y``; x north, y east, metres) in its own frame,
in which the camera stands at ``(camera_north, camera_east)``. For each frame, every track is
interpolated at the frame's time (shifted by ``time_offset`` to the ground truth's clock; never
across a gap longer than ``max_gap``), and detections are assigned to tracks by bearing: the
direction of a box centre from the fisheye centre (paper eq. 1, with the camera's yaw) against the
direction of the track from the camera, one-to-one (Hungarian), within ``max_bearing_deg``.
Matched pairs become distance-table rows (the box and the 2-D ground distance) and trajectory
points relative to the camera.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from ground.datasets.records import Box, Dataset
from ground.datasets.tables import DistanceRow, TrajectoryPoint
from panodock.fisheye import FisheyeCamera


@dataclass(frozen=True)
class FrameDetections:
    """The boxes found (or annotated) in one frame of a recording."""

    recording: str
    frame: int
    t: float
    boxes: tuple[Box, ...]


@dataclass(frozen=True)
class JoinSettings:
    """How detections and ground truth are paired."""

    camera_north: float = 0.0
    camera_east: float = 0.0
    time_offset: float = 0.0  # ground-truth time = frame time + offset
    max_gap: float = 0.5  # seconds between ground-truth samples that may be interpolated
    max_bearing_deg: float = 20.0
    max_distance: float = math.inf  # ignore tracks farther than this from the camera


@dataclass(frozen=True)
class JoinResult:
    rows: tuple[DistanceRow, ...]
    trajectory: tuple[TrajectoryPoint, ...]
    unmatched_boxes: int
    unmatched_tracks: int


class TruthTracks:
    """Ground-truth samples grouped by track and sorted by time, for interpolation."""

    def __init__(self, points: Iterable[TrajectoryPoint]) -> None:
        tracks: dict[int, list[TrajectoryPoint]] = {}
        for p in points:
            tracks.setdefault(p.track_id, []).append(p)
        self._t: dict[int, list[float]] = {}
        self._xy: dict[int, list[tuple[float, float]]] = {}
        for tid, pts in tracks.items():
            pts.sort(key=lambda p: p.t)
            self._t[tid] = [p.t for p in pts]
            self._xy[tid] = [(p.north, p.east) for p in pts]

    def at(self, t: float, max_gap: float) -> dict[int, tuple[float, float]]:
        """Positions of the tracks known at time ``t`` (linear between samples)."""
        out = {}
        for tid, times in self._t.items():
            i = bisect.bisect_left(times, t)
            xy = self._xy[tid]
            if i < len(times) and abs(times[i] - t) < 1e-9:
                out[tid] = xy[i]
            elif 0 < i < len(times) and times[i] - times[i - 1] <= max_gap:
                f = (t - times[i - 1]) / (times[i] - times[i - 1])
                (n0, e0), (n1, e1) = xy[i - 1], xy[i]
                out[tid] = (n0 + f * (n1 - n0), e0 + f * (e1 - e0))
        return out


def join(frames: Iterable[FrameDetections], truth: Sequence[TrajectoryPoint], camera: FisheyeCamera,
         settings: JoinSettings = JoinSettings()) -> JoinResult:
    """Pair each frame's boxes with the ground truth (see module doc)."""
    tracks = TruthTracks(truth)
    gate = math.radians(settings.max_bearing_deg)
    rows: list[DistanceRow] = []
    traj: list[TrajectoryPoint] = []
    lost_boxes = lost_tracks = 0
    for fd in frames:
        known = tracks.at(fd.t + settings.time_offset, settings.max_gap)
        rel = {
            tid: (n - settings.camera_north, e - settings.camera_east) for tid, (n, e) in known.items()
            if math.hypot(n - settings.camera_north, e - settings.camera_east) <= settings.max_distance
        }
        ids = sorted(rel)
        for tid in ids:
            traj.append(TrajectoryPoint(fd.t, tid, rel[tid][0], rel[tid][1]))
        if not fd.boxes or not ids:
            lost_boxes += len(fd.boxes)
            lost_tracks += len(ids)
            continue
        centres = np.array([[b.cx * camera.width, b.cy * camera.height] for b in fd.boxes])
        box_bearing = camera.bearing(centres, frame="pad")
        track_bearing = np.array([math.atan2(rel[t][1], rel[t][0]) for t in ids])
        diff = np.abs(np.angle(np.exp(1j * (box_bearing[:, None] - track_bearing[None, :]))))
        cost = np.where(diff <= gate, diff, 1e6)
        r_idx, c_idx = linear_sum_assignment(cost)
        matched = 0
        for r, c in zip(r_idx, c_idx):
            if cost[r, c] >= 1e6:
                continue
            b = fd.boxes[r]
            tid = ids[c]
            rows.append(DistanceRow(fd.recording, fd.frame, fd.t, tid, b.cx, b.cy, b.w, b.h, math.hypot(*rel[tid])))
            matched += 1
        lost_boxes += len(fd.boxes) - matched
        lost_tracks += len(ids) - matched
    return JoinResult(tuple(rows), tuple(traj), lost_boxes, lost_tracks)


def frames_from_dataset(dataset: Dataset, times: dict[str, float] | None = None,
                        recording: str = "") -> list[FrameDetections]:
    """Per-image boxes of a labelled or detected data set, with times from the records or ``times``.

    ``times`` maps an image file's stem (``000042``) to its capture time, as in ``frames.csv``.
    """
    out = []
    for rec in dataset.images:
        stem = rec.file_name.rsplit("/", 1)[-1].rsplit(".", 1)[0]
        t = rec.t if rec.t is not None else (times or {}).get(stem)
        if t is None:
            raise ValueError(f"{rec.file_name}: no capture time (not in the data set nor in frames.csv)")
        frame = rec.frame if rec.frame >= 0 else (int(stem) if stem.isdigit() else -1)
        out.append(FrameDetections(rec.recording or recording, frame, float(t), tuple(o.box for o in rec.objects)))
    return out


def join_files(
    recording_folder: str | Path,
    labels: str | Path,
    truth_csv: str | Path,
    *,
    distance_table: str | Path,
    trajectory_csv: str | Path | None = None,
    camera: FisheyeCamera | None = None,
    settings: JoinSettings = JoinSettings(),
) -> JoinResult:
    """Join a recording's boxes (a YOLO folder / data YAML or a COCO JSON) with a truth CSV, on disk.

    The camera calibration comes from ``camera`` or else the recording's ``recording.json``.
    """
    from ground.datasets.coco import read_coco
    from ground.datasets.recordings import read_recording
    from ground.datasets.tables import read_trajectories, write_distance_table, write_trajectories
    from ground.datasets.yolo import read_yolo

    rec = read_recording(recording_folder)
    cam = camera or rec.camera
    if cam is None:
        raise ValueError(f"{recording_folder}: no camera calibration stored; pass one")
    label_path = Path(labels)
    dataset = read_coco(label_path, root=recording_folder) if label_path.suffix == ".json" else read_yolo(label_path)
    times = {Path(f.file).stem: f.t for f in rec.frames}
    result = join(frames_from_dataset(dataset, times, recording=rec.recording_id),
                  read_trajectories(truth_csv), cam, settings)
    write_distance_table(distance_table, result.rows)
    if trajectory_csv is not None:
        write_trajectories(trajectory_csv, result.trajectory)
    return result
