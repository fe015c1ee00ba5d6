"""A synthetic data set on disk: recordings split into train / val / test, every format written.

Layout under the output folder::

    data.yaml                      YOLO data file (val falls back to test)
    images/<split>/<rec>_<frame>.jpg
    labels/<split>/<rec>_<frame>.txt
    annotations/<split>.json       COCO, with distance, position, pose, track id, visibility
    distances/<split>.csv          distance-training table (recording, frame, t, track_id, box, distance)
    trajectories/<rec>.csv         t, id, x (north), y (east) of everyone, every frame
    recordings/<rec>.json          calibration and set-up of each recording
    recordings.csv                 which recording went to which split

A split is made of whole recordings, so train and test never share one. Everything follows from
the seed: the same arguments give the same bytes (with the same numpy and OpenCV versions).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from ground.datasets.coco import write_coco
from ground.datasets.records import Box, Dataset, ImageRecord, ObjectLabel
from ground.datasets.tables import DistanceRow, TrajectoryPoint, write_distance_table, write_trajectories
from ground.datasets.yolo import write_data_yaml, write_labels
from ground.synth.labels import RenderedFrame
from ground.synth.renderer import RecordingRenderer
from ground.synth.scene import RecordingPlan, plan_recording
from panodock.fisheye import DEFAULT_FOV_DEG, EQUIDISTANT

NAMES = ("person",)
OUTPUTS = ("data.yaml", "images", "labels", "annotations", "distances", "trajectories", "recordings", "recordings.csv")


@dataclass(frozen=True)
class SynthConfig:
    """What to generate. ``scene`` None alternates indoor and outdoor recordings."""

    frames: int
    seed: int = 0
    recordings: int = 6
    test_recordings: int = 2
    val_recordings: int = 0
    scene: str | None = None
    people: tuple[int, int] = (1, 4)
    size: tuple[int, int] = (640, 640)
    fps: float = 10.0
    fov_deg: float = DEFAULT_FOV_DEG
    model: str = EQUIDISTANT
    distractors: bool = True
    min_visibility: float = 0.2
    min_pixels: int = 40
    jpeg_quality: int = 92

    def __post_init__(self) -> None:
        if self.recordings < 1:
            raise ValueError(f"need at least one recording, got {self.recordings}")
        if self.test_recordings < 0 or self.val_recordings < 0:
            raise ValueError("test and validation recording counts must not be negative")
        if self.test_recordings + self.val_recordings > self.recordings:
            raise ValueError(
                f"{self.test_recordings} test + {self.val_recordings} validation recordings "
                f"do not fit in {self.recordings} recordings"
            )
        if self.test_recordings + self.val_recordings == self.recordings and self.recordings > 1:
            raise ValueError("no recording is left for training")
        if self.frames < self.recordings:
            raise ValueError(f"{self.frames} frames cannot fill {self.recordings} recordings (one frame each at least)")
        if not 0.0 <= self.min_visibility <= 1.0:
            raise ValueError(f"minimum visibility must be within 0..1, got {self.min_visibility}")


@dataclass(frozen=True)
class RecordingSlot:
    recording_id: str
    split: str
    frames: int
    seed: int
    kind: str | None


@dataclass
class SynthSummary:
    """Counts of what was written."""

    images: dict[str, int] = field(default_factory=dict)
    boxes: dict[str, int] = field(default_factory=dict)
    recordings: dict[str, list[str]] = field(default_factory=dict)


def recording_slots(config: SynthConfig) -> list[RecordingSlot]:
    """Which recording goes to which split, with its frame count, seed and scene kind."""
    n = config.recordings
    base, extra = divmod(config.frames, n)
    slots = []
    n_test, n_val = config.test_recordings, config.val_recordings
    for i in range(n):
        if i >= n - n_test:
            split = "test"
        elif i >= n - n_test - n_val:
            split = "val"
        else:
            split = "train"
        seed = int(np.random.SeedSequence([config.seed, i]).generate_state(1)[0])
        kind = config.scene if config.scene is not None else ("indoor", "outdoor")[i % 2]
        slots.append(RecordingSlot(f"rec{i:04d}", split, base + (1 if i < extra else 0), seed, kind))
    return slots


def plan_for(config: SynthConfig, slot: RecordingSlot) -> RecordingPlan:
    return plan_recording(
        slot.recording_id, slot.seed, slot.frames, size=config.size, kind=slot.kind,
        people=config.people, fps=config.fps, fov_deg=config.fov_deg, model=config.model,
        distractors=config.distractors,
    )


def frame_record(frame: RenderedFrame, file_name: str, split: str, config: SynthConfig) -> ImageRecord:
    """The labels of one frame: people visible enough become objects."""
    h, w = frame.image.shape[:2]
    objects = []
    for p in frame.people:
        if p.box is None or p.visibility < config.min_visibility or p.visible_pixels < config.min_pixels:
            continue
        objects.append(ObjectLabel(
            box=Box(*p.box), category=0, track_id=p.track_id, distance=p.distance,
            north=p.north, east=p.east, height_m=p.height_m, pose=p.pose, visibility=p.visibility,
            box_full=Box(*p.box_full) if p.box_full else None, outline=p.outline,
        ))
    return ImageRecord(
        file_name=file_name, width=w, height=h, objects=tuple(objects),
        recording=frame.recording_id, frame=frame.index, t=frame.t, split=split,
    )


def generate(config: SynthConfig, out: str | Path, *, progress: Callable[[int], None] | None = None) -> SynthSummary:
    """Render every recording and write the data set under ``out``."""
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    slots = recording_slots(config)
    by_split: dict[str, list[ImageRecord]] = {}
    distances: dict[str, list[DistanceRow]] = {}
    summary = SynthSummary()
    for slot in slots:
        plan = plan_for(config, slot)
        renderer = RecordingRenderer(plan)
        points: list[TrajectoryPoint] = []
        image_dir = root / "images" / slot.split
        image_dir.mkdir(parents=True, exist_ok=True)
        for index in range(plan.frames):
            frame = renderer.render(index)
            name = f"{slot.recording_id}_{index:06d}.jpg"
            ok = cv2.imwrite(str(image_dir / name), frame.image, [cv2.IMWRITE_JPEG_QUALITY, config.jpeg_quality])
            if not ok:
                raise OSError(f"could not write {image_dir / name}")
            record = frame_record(frame, f"images/{slot.split}/{name}", slot.split, config)
            by_split.setdefault(slot.split, []).append(record)
            for p in frame.people:
                points.append(TrajectoryPoint(frame.t, p.track_id, p.north, p.east))
            for obj in record.objects:
                b = obj.box
                assert obj.track_id is not None and obj.distance is not None
                distances.setdefault(slot.split, []).append(DistanceRow(
                    slot.recording_id, index, frame.t, obj.track_id, b.cx, b.cy, b.w, b.h, obj.distance,
                ))
            if progress is not None:
                progress(1)
        write_trajectories(root / "trajectories" / f"{slot.recording_id}.csv", points)
        _write_recording_info(root, slot, plan)
        summary.recordings.setdefault(slot.split, []).append(slot.recording_id)
    splits = [s for s in ("train", "val", "test") if s in by_split]
    for split in splits:
        records = by_split[split]
        write_labels(root, records)
        write_coco(root / "annotations" / f"{split}.json", Dataset(NAMES, tuple(records)),
                   description=f"PanoDock synthetic {split} set, seed {config.seed}")
        write_distance_table(root / "distances" / f"{split}.csv", distances.get(split, []))
        summary.images[split] = len(records)
        summary.boxes[split] = sum(len(r.objects) for r in records)
    write_data_yaml(root, NAMES, splits)
    with (root / "recordings.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["recording", "split", "scene", "frames", "seed"])
        for slot in slots:
            w.writerow([slot.recording_id, slot.split, slot.kind, slot.frames, slot.seed])
    return summary


def _write_recording_info(root: Path, slot: RecordingSlot, plan: RecordingPlan) -> None:
    info = {
        "recording": slot.recording_id,
        "split": slot.split,
        "scene": plan.kind,
        "seed": slot.seed,
        "frames": plan.frames,
        "fps": float(1.0 / (plan.times[1] - plan.times[0])) if plan.frames > 1 else None,
        "camera": plan.camera.to_dict(),
        "camera_height_m": plan.camera_height,
        "people": [{"track_id": s.track_id, "height_m": s.height_m, "build": s.build} for s in plan.people],
        "props": [{"kind": p.kind, "north": p.north, "east": p.east} for p in plan.props],
    }
    path = root / "recordings" / f"{slot.recording_id}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(info, indent=1))
