"""Annotated output video: the fisheye circle, each box with its track id and distance."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ground.pipeline.types import ProcessedFrame
from panodock.fisheye import FisheyeCamera


def draw(image: NDArray[np.uint8], processed: ProcessedFrame, camera: FisheyeCamera) -> NDArray[np.uint8]:
    """A copy of ``image`` with the circle, boxes, distances and track ids drawn on it."""
    import cv2

    out = image.copy()
    cv2.circle(out, (int(round(camera.cx)), int(round(camera.cy))), int(round(camera.radius)), (90, 90, 90), 1)
    tracks = {t.track_id: t for t in processed.tracks}
    for box, dist in zip(processed.boxes, processed.distances):
        colour = (0, 0, 255) if dist <= 3.0 else (0, 200, 0)
        p1, p2 = (int(box.x1), int(box.y1)), (int(box.x2), int(box.y2))
        cv2.rectangle(out, p1, p2, colour, 2)
        near = min(tracks.values(), key=lambda t: abs(t.distance - dist), default=None)
        label = f"{dist:.1f} m" + (f" #{near.track_id}" if near is not None else "")
        cv2.putText(out, label, (p1[0], max(12, p1[1] - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv2.LINE_AA)
    cv2.putText(out, f"frame {processed.seq}  persons {len(processed.persons)}  "
                f"latency {processed.latency_s * 1000:.0f} ms", (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                (255, 255, 255), 1, cv2.LINE_AA)
    return out


class AnnotatedVideo:
    """An MP4 (``mp4v``) or AVI (``MJPG``) writer opened on the first frame."""

    def __init__(self, path: str | Path, *, fps: float = 15.0) -> None:
        self.path = Path(path)
        self.fps = fps
        self._writer = None
        self.frames = 0

    def write(self, image: NDArray[np.uint8], processed: ProcessedFrame, camera: FisheyeCamera) -> None:
        import cv2

        frame = draw(image, processed, camera)
        if self._writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fourcc = cv2.VideoWriter_fourcc(*("MJPG" if self.path.suffix.lower() == ".avi" else "mp4v"))
            self._writer = cv2.VideoWriter(str(self.path), fourcc, self.fps, (frame.shape[1], frame.shape[0]))
            if not self._writer.isOpened():
                raise OSError(f"{self.path}: OpenCV cannot write this video (try .avi)")
        self._writer.write(frame)
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None
