"""The per-frame work of the pipeline, apart from threads and I/O.

Stage 1 (:meth:`FrameProcessor.detect`): the detector, then boxes whose centre lies outside the
fisheye circle or under the confidence threshold are dropped. Stage 2 (:meth:`FrameProcessor.localize`):
distance per box, paper eq. 2 through the calibrated centre and yaw into the pad frame, tracking,
and the persons to broadcast (track ids, confidences; every tracked person, held ones included).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ground.calibration import Calibration
from ground.localization.locate import localize_boxes
from ground.pipeline.detectors import CircleCrop, YoloDetector
from ground.pipeline.types import CameraFrame, DetectedBox, DistanceEstimator, FrameDetector, ProcessedFrame
from ground.tracking import Measurement, PersonTracker
from panodock.fisheye import FisheyeCamera
from panodock.persons_codec import MAX_PERSONS, PadPerson

if TYPE_CHECKING:
    from ground.pipeline.settings import PipelineSettings


class FrameProcessor:
    """Detector, distance estimator, calibration and tracker of one pad.

    ``camera`` is the calibration to start with; ``base_camera`` the one the ``PDG_FISH_*`` and
    ``PDG_CAM_YAW`` parameters override in :meth:`apply` (a calibration file's, or the source's;
    None: the defaults for the frame size).
    """

    def __init__(self, detector: FrameDetector | None, distance: DistanceEstimator, camera: FisheyeCamera,
                 tracker: PersonTracker, *, conf_threshold: float = 0.4,
                 base_camera: FisheyeCamera | None = None) -> None:
        self.detector = detector
        self.distance = distance
        self.calibration = Calibration(camera)
        self.calibration_error: str | None = None
        self.base_camera = base_camera
        self.tracker = tracker
        self.conf_threshold = conf_threshold

    @property
    def camera(self) -> FisheyeCamera:
        """The camera model in use (that of :attr:`calibration`)."""
        return self.calibration.camera

    def apply(self, settings: PipelineSettings) -> None:
        """Take the ``PDG_*`` values the stages use: the confidence and IoU thresholds, the
        calibration (the base camera with the parameters applied, same frame size) and the tracker's
        hold time and gate."""
        cam = self.camera
        camera = settings.camera(cam.width, cam.height, self.base_camera)
        if camera != cam:
            self._take_camera(camera)
        self.conf_threshold = settings.conf_threshold
        if isinstance(self.detector, YoloDetector):
            self.detector.apply(settings)
        self.tracker.config = settings.tracker_config

    def _take_camera(self, camera: FisheyeCamera) -> None:
        """Use ``camera`` for localization and for the detector's circle crop alike; a camera whose
        circle misses the image changes nothing (the reason is kept in :attr:`calibration_error`)."""
        crop = None
        if isinstance(self.detector, YoloDetector) and self.detector.crop is not None:
            try:
                crop = CircleCrop.for_camera(camera)
            except ValueError as exc:
                self.calibration_error = str(exc)
                return
            self.detector.crop = crop
        self.calibration = Calibration(camera)
        self.calibration_error = None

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
