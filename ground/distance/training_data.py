"""Distance-training examples from a data set folder: boxes, distances, recordings, calibrations.

A data set written by ``panodock synth`` (or assembled from real recordings with the same layout)
holds ``distances/<split>.csv`` and ``recordings/<rec>.json`` with each recording's fisheye
calibration and camera height. Boxes are kept in pixels of their recording's camera so that every
feature set can be computed from them.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ground.datasets.tables import DistanceRow, read_distance_table
from ground.distance.features import compute, normalised_to_pixels
from ground.distance.geometric import DEFAULT_CAMERA_HEIGHT_M
from panodock.fisheye import FisheyeCamera

SPLITS = ("train", "val", "test")


@dataclass(frozen=True)
class RecordingSetup:
    """How one recording was taken."""

    camera: FisheyeCamera
    camera_height_m: float
    split: str = ""


@dataclass(frozen=True)
class DistanceSet:
    """Examples in table order: recording of each, pixel boxes ``(N, 4)``, distances ``(N,)``."""

    recordings: NDArray[np.str_]
    boxes: NDArray[np.float64]
    distances: NDArray[np.float64]
    setups: dict[str, RecordingSetup]

    def __len__(self) -> int:
        return int(self.distances.size)

    def features(self, feature_set: str) -> NDArray[np.float64]:
        """Feature rows of every example, each computed with its own recording's calibration."""
        out = np.zeros((len(self), 0))
        for rec in np.unique(self.recordings):
            sel = self.recordings == rec
            f = compute(feature_set, self.boxes[sel], self.setups[str(rec)].camera)
            if out.shape[1] == 0:
                out = np.zeros((len(self), f.shape[1]))
            out[sel] = f
        return out

    def subset(self, mask: NDArray[np.bool_]) -> DistanceSet:
        kept = {str(r) for r in np.unique(self.recordings[mask])}
        return DistanceSet(self.recordings[mask], self.boxes[mask], self.distances[mask],
                           {k: v for k, v in self.setups.items() if k in kept})

    def split_holdout(self, recording: str) -> tuple[DistanceSet, DistanceSet]:
        """(everything else, the held-out recording)."""
        if recording not in self.setups:
            raise ValueError(f"held-out recording {recording!r} is not in the set (have {sorted(self.setups)})")
        held = self.recordings == recording
        if held.all():
            raise ValueError(f"recording {recording!r} is the only one; nothing is left to train on")
        return self.subset(~held), self.subset(held)


def from_rows(rows: Sequence[DistanceRow], setups: dict[str, RecordingSetup]) -> DistanceSet:
    """Examples from table rows; every row's recording needs a setup."""
    missing = sorted({r.recording for r in rows} - set(setups))
    if missing:
        raise ValueError(f"no calibration for recording(s) {missing}")
    recs = np.array([r.recording for r in rows], dtype=str)
    boxes = np.zeros((len(rows), 4))
    for rec in np.unique(recs):
        sel = np.flatnonzero(recs == rec)
        cam = setups[str(rec)].camera
        norm = np.array([[rows[i].cx, rows[i].cy, rows[i].w, rows[i].h] for i in sel])
        boxes[sel] = normalised_to_pixels(norm, cam.width, cam.height)
    return DistanceSet(recs, boxes, np.array([r.distance for r in rows], dtype=float), dict(setups))


def read_setup(path: str | Path) -> RecordingSetup:
    """A ``recordings/<rec>.json`` (synth layout) or a bare calibration dictionary."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{p}: cannot read recording set-up: {exc}") from None
    cam = data.get("camera", data)
    if not isinstance(cam, dict):
        raise ValueError(f"{p}: no camera calibration in it")
    return RecordingSetup(FisheyeCamera.from_dict(cam),
                          float(data.get("camera_height_m", DEFAULT_CAMERA_HEIGHT_M)), str(data.get("split", "")))


def load_dataset(root: str | Path, splits: Sequence[str] = SPLITS) -> DistanceSet:
    """All distance rows of ``splits`` present under ``root`` with their recordings' set-ups."""
    base = Path(root)
    if not (base / "distances").is_dir():
        raise FileNotFoundError(f"{base}: no distances/ folder (is it a data set written by 'panodock synth'?)")
    rows: list[DistanceRow] = []
    for split in splits:
        table = base / "distances" / f"{split}.csv"
        if table.is_file():
            rows.extend(read_distance_table(table))
    if not rows:
        raise ValueError(f"{base}: the distance tables hold no rows")
    setups = {}
    for rec in sorted({r.recording for r in rows}):
        info = base / "recordings" / f"{rec}.json"
        if not info.is_file():
            raise FileNotFoundError(f"{info}: missing; the calibration of recording {rec} is needed")
        setups[rec] = read_setup(info)
    return from_rows(rows, setups)


def default_holdout(data: DistanceSet) -> str:
    """The first test-split recording, else the last recording."""
    tests = sorted(r for r, s in data.setups.items() if s.split == "test")
    return tests[0] if tests else sorted(data.setups)[-1]
