"""The per-frame work of the pipeline, apart from threads and I/O.

Stage 1 (:meth:`FrameProcessor.detect`): the detector, then boxes whose centre lies outside the
fisheye circle or under the confidence threshold are dropped. Stage 2 (:meth:`FrameProcessor.localize`):
distance per box, paper eq. 2 through the calibrated centre and yaw into the pad frame, tracking,
and the persons to broadcast (track ids, confidences; every tracked person, held ones included).
"""

from __future__ import annotations

import numpy as np

from ground.localization.locate import localize_boxes
from ground.pipeline.types import CameraFrame, DetectedBox, DistanceEstimator, FrameDetector, ProcessedFrame
from ground.tracking import Measurement, PersonTracker
from panodock.fisheye import FisheyeCamera
from panodock.persons_codec import MAX_PERSONS, PadPerson


class FrameProcessor:
    """Detector, distance estimator, calibration and tracker of one pad."""

    def __init__(self, detector: FrameDetector | None, distance: DistanceEstimator, camera: FisheyeCamera,
                 tracker: PersonTracker, *, conf_threshold: float = 0.4) -> None:
        self.detector = detector
        self.distance = distance
        self.camera = camera
        self.tracker = tracker
        self.conf_threshold = conf_threshold

    def detect(self, frame: CameraFrame) -> list[DetectedBox]:
        """Boxes of ``frame`` worth localizing (none when there is no detector)."""
        if self.detector is None:
            return []
        cam = self.camera
        h, w = frame.image.shape[:2]
        if (w, h) != (cam.width, cam.height):
            raise ValueError(f"frame is {w}x{h} but the calibration is for {cam.width}x{cam.height}")
        kept = []
        for box in self.detector.detect(frame):
            cx, cy = box.centre
            if box.score >= self.conf_threshold and (cx - cam.cx) ** 2 + (cy - cam.cy) ** 2 <= cam.radius**2:
                kept.append(box)
        return kept

    def localize(self, frame: CameraFrame, boxes: list[DetectedBox], *, detected_time: float,
                 now: float) -> ProcessedFrame:
        """Distances, pad-frame positions and tracks for the boxes of ``frame``."""
        rows = np.array([b.as_row() for b in boxes], dtype=float).reshape(-1, 4)
        distances = self.distance.predict(rows, self.camera) if len(rows) else np.zeros(0)
        north, east = localize_boxes(rows, distances, self.camera) if len(rows) else (np.zeros(0), np.zeros(0))
        measurements = [Measurement(float(n), float(e), b.score) for n, e, b in zip(north, east, boxes)]
        tracks = self.tracker.update(frame.capture_time, measurements)
        persons = tuple(PadPerson(t.north, t.east, min(max(t.confidence, 0.0), 1.0), t.track_id)
                        for t in sorted(tracks, key=lambda t: t.distance)[:MAX_PERSONS])
        return ProcessedFrame(frame.seq, frame.capture_time, detected_time, now, tuple(boxes),
                              tuple(float(d) for d in distances), tracks, persons)
