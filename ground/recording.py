"""Record frames from a camera or a video file into a recording folder, with capture times.

A video file's frames carry their position in the video (seconds from its start, plus
``start_time``); a live camera's frames carry the wall-clock time when they were read, which is
what UWB and motion-capture logs are stamped with, so the join tool can pair them.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ground.datasets.recordings import RecordingWriter
from panodock.fisheye import FisheyeCamera


@dataclass(frozen=True)
class RecordingSummary:
    folder: str
    frames: int
    first_t: float | None
    last_t: float | None


def record(
    source: str | int,
    folder: str | Path,
    *,
    recording_id: str | None = None,
    max_frames: int | None = None,
    max_seconds: float | None = None,
    every: int = 1,
    camera: FisheyeCamera | None = None,
    start_time: float = 0.0,
    wall_clock: Callable[[], float] = time.time,
    on_frame: Callable[[int], None] | None = None,
) -> RecordingSummary:
    """Save frames of ``source`` (a camera index, a device path or a video file) to ``folder``.

    Stops at the end of a video, after ``max_frames`` saved frames or ``max_seconds`` of capture
    time. ``every`` keeps one frame in that many.
    """
    import cv2

    if every < 1:
        raise ValueError(f"'every' must be at least 1, got {every}")
    is_file = isinstance(source, str) and Path(source).is_file()
    cap = cv2.VideoCapture(source if not isinstance(source, str) or not source.isdigit() else int(source))
    if not cap.isOpened():
        raise ValueError(f"cannot open video source {source!r}")
    name = recording_id or Path(str(folder)).name
    first = last = None
    saved = 0
    read = 0
    try:
        with RecordingWriter(folder, name, source=str(source), camera=camera) as writer:
            while max_frames is None or saved < max_frames:
                ok, image = cap.read()
                if not ok:
                    break
                if is_file:
                    t = start_time + float(cap.get(cv2.CAP_PROP_POS_MSEC)) / 1000.0
                else:
                    t = wall_clock()
                read += 1
                if first is not None and max_seconds is not None and t - first > max_seconds:
                    break
                if (read - 1) % every:
                    continue
                if first is None:
                    first = t
                if camera is not None and (image.shape[1], image.shape[0]) != (camera.width, camera.height):
                    raise ValueError(
                        f"frames are {image.shape[1]}x{image.shape[0]} but the calibration is for "
                        f"{camera.width}x{camera.height}"
                    )
                writer.add(image, max(t, last) if last is not None else t)
                last = max(t, last) if last is not None else t
                saved += 1
                if on_frame is not None:
                    on_frame(saved)
    finally:
        cap.release()
    return RecordingSummary(str(folder), saved, first, last)
