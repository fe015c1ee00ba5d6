"""Values that travel between the pipeline's stages, and the detector protocol the pipeline needs."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from ground.tracking import TrackedPerson
from panodock.fisheye import FisheyeCamera
from panodock.persons_codec import PadPerson

if TYPE_CHECKING:
    from ground.synth.labels import PersonLabel


@dataclass(frozen=True)
class CameraFrame:
    """One captured frame: BGR image, capture time on the pipeline's clock, sequence number.

    ``truth`` holds the renderer's labels when the frame is synthetic (what an oracle detector reads);
    ``camera`` the calibration the source knows the frame was taken with, if any.
    """

    seq: int
    capture_time: float
    image: NDArray[np.uint8]
    truth: tuple[PersonLabel, ...] | None = None
    camera: FisheyeCamera | None = None


@dataclass(frozen=True)
class DetectedBox:
    """A person box in original-image pixels; ``truth_id`` is the labelled person (oracle only)."""

    x1: float
    y1: float
    x2: float
    y2: float
    score: float
    truth_id: int = 0

    def as_row(self) -> tuple[float, float, float, float]:
        return (self.x1, self.y1, self.x2, self.y2)

    @property
    def centre(self) -> tuple[float, float]:
        return ((self.x1 + self.x2) / 2, (self.y1 + self.y2) / 2)


class FrameDetector(Protocol):
    """What the pipeline asks of a detector: person boxes in a :class:`CameraFrame`."""

    name: str

    def detect(self, frame: CameraFrame) -> list[DetectedBox]:
        """Person boxes in ``frame``, in its pixels."""


class DistanceEstimator(Protocol):
    name: str

    def predict(self, boxes: NDArray[np.float64], camera: FisheyeCamera) -> NDArray[np.float64]:
        """Ground distances (m) of pixel boxes ``(N, 4)``."""


@dataclass(frozen=True)
class ProcessedFrame:
    """Everything the pipeline learnt from one frame, ready to send."""

    seq: int
    capture_time: float
    detected_time: float
    done_time: float
    boxes: tuple[DetectedBox, ...]
    distances: tuple[float, ...]
    tracks: tuple[TrackedPerson, ...]
    persons: tuple[PadPerson, ...]

    @property
    def latency_s(self) -> float:
        return self.done_time - self.capture_time
