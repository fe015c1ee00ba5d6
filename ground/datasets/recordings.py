"""A recording on disk: frames with their capture times, and what camera took them.

Layout::

    recording.json     {"recording": id, "source": ..., "camera": {fisheye calibration} | null}
    frames.csv         index, t, file      (t in seconds on the clock the ground truth uses)
    frames/000000.jpg  ...
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

import numpy as np
from numpy.typing import NDArray

from ground.datasets.records import LabelFormatError
from panodock.fisheye import FisheyeCamera


@dataclass(frozen=True)
class FrameEntry:
    """One saved frame: its index, capture time and file relative to the recording folder."""

    index: int
    t: float
    file: str


@dataclass(frozen=True)
class Recording:
    """A recording read back: id, source, camera calibration if stored, frames in order."""

    folder: str
    recording_id: str
    source: str
    camera: FisheyeCamera | None
    frames: tuple[FrameEntry, ...]

    def path(self, entry: FrameEntry) -> Path:
        return Path(self.folder) / entry.file


class RecordingWriter:
    """Writes frames and ``frames.csv`` as they come; use as a context manager."""

    def __init__(self, folder: str | Path, recording_id: str, *, source: str = "",
                 camera: FisheyeCamera | None = None, jpeg_quality: int = 92) -> None:
        self.folder = Path(folder)
        if (self.folder / "frames.csv").exists():
            raise ValueError(f"{self.folder} already holds a recording (frames.csv exists)")
        (self.folder / "frames").mkdir(parents=True, exist_ok=True)
        meta = {"recording": recording_id, "source": source, "camera": camera.to_dict() if camera else None}
        (self.folder / "recording.json").write_text(json.dumps(meta, indent=1))
        self._csv = (self.folder / "frames.csv").open("w", newline="")
        self._writer = csv.writer(self._csv)
        self._writer.writerow(["index", "t", "file"])
        self._quality = int(jpeg_quality)
        self._last_t = -math.inf
        self.count = 0

    def add(self, image: NDArray[np.uint8], t: float) -> FrameEntry:
        """Save one BGR frame taken at time ``t`` (seconds; must not go backwards)."""
        import cv2

        if not math.isfinite(t) or t < self._last_t:
            raise ValueError(f"frame times must be finite and non-decreasing, got {t} after {self._last_t}")
        name = f"frames/{self.count:06d}.jpg"
        if not cv2.imwrite(str(self.folder / name), image, [cv2.IMWRITE_JPEG_QUALITY, self._quality]):
            raise OSError(f"could not write {self.folder / name}")
        entry = FrameEntry(self.count, float(t), name)
        self._writer.writerow([entry.index, f"{entry.t:.6f}", entry.file])
        self._csv.flush()
        self._last_t = t
        self.count += 1
        return entry

    def close(self) -> None:
        self._csv.close()

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def read_recording(folder: str | Path) -> Recording:
    """Read ``recording.json`` and ``frames.csv`` of a recording folder."""
    root = Path(folder)
    meta_path = root / "recording.json"
    frames_path = root / "frames.csv"
    if not frames_path.is_file():
        raise FileNotFoundError(f"{root}: not a recording (no frames.csv)")
    meta: dict[str, object] = {}
    if meta_path.is_file():
        try:
            meta = json.loads(meta_path.read_text())
        except json.JSONDecodeError as exc:
            raise LabelFormatError(meta_path, f"not valid JSON: {exc}") from None
    calibration = meta.get("camera")
    camera = FisheyeCamera.from_dict(calibration) if isinstance(calibration, dict) else None
    frames = []
    with frames_path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames is None or not {"index", "t", "file"} <= set(reader.fieldnames):
            raise LabelFormatError(frames_path, "header must hold index, t, file", 1)
        for number, row in enumerate(reader, start=2):
            try:
                frames.append(FrameEntry(int(row["index"]), float(row["t"]), str(row["file"])))
            except (TypeError, ValueError):
                raise LabelFormatError(frames_path, f"bad row {row}", number) from None
    return Recording(str(root), str(meta.get("recording", root.name)), str(meta.get("source", "")),
                     camera, tuple(frames))
