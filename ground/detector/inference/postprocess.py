"""From the network's decoded output to detections in original-image pixels (numpy only).

The network gives, per candidate, centre x, centre y, width, height (input pixels), objectness
and class probabilities. A candidate's score is objectness times its best class probability;
candidates under the confidence threshold are dropped, the rest go through per-class NMS, and
the survivors are mapped back through the letterbox.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ground.detector.inference.letterbox import Letterbox
from ground.detector.inference.nms import batched_nms, xywh_to_xyxy

MAX_WH = 7680.0  # boxes wider or taller than this (input pixels) are nonsense


@dataclass(frozen=True)
class Detection:
    """One detected object: corner box in original-image pixels, score, class index."""

    x1: float
    y1: float
    x2: float
    y2: float
    score: float
    class_id: int = 0

    @property
    def width(self) -> float:
        return self.x2 - self.x1

    @property
    def height(self) -> float:
        return self.y2 - self.y1

    def normalised_xywh(self, image_w: int, image_h: int) -> tuple[float, float, float, float]:
        """``(cx, cy, w, h)`` as fractions of the image (the distance model's input)."""
        if image_w <= 0 or image_h <= 0:
            raise ValueError(f"image size must be positive, got {image_w}x{image_h}")
        return ((self.x1 + self.x2) / 2 / image_w, (self.y1 + self.y2) / 2 / image_h,
                self.width / image_w, self.height / image_h)

    def normalised_area(self, image_w: int, image_h: int) -> float:
        return self.width * self.height / float(image_w * image_h)


def filter_predictions(pred: NDArray[np.floating], *, conf_threshold: float, iou_threshold: float,
                       max_detections: int = 300, classes: tuple[int, ...] | None = None) -> NDArray[np.float64]:
    """``(n, 6)`` rows ``x1, y1, x2, y2, score, class`` in input pixels, best first."""
    pred = np.asarray(pred)
    if pred.ndim != 2 or pred.shape[1] < 6:
        raise ValueError(f"predictions must be (candidates, 5 + classes), got shape {pred.shape}")
    if not 0.0 <= conf_threshold <= 1.0:
        raise ValueError(f"conf_threshold must be within [0, 1], got {conf_threshold}")
    pred = pred[pred[:, 4] > conf_threshold]
    if pred.shape[0] == 0:
        return np.zeros((0, 6))
    cls_prob = pred[:, 5:].astype(np.float64) * pred[:, 4:5].astype(np.float64)
    cls = cls_prob.argmax(1)
    score = cls_prob[np.arange(cls.shape[0]), cls]
    wh_ok = (pred[:, 2] < MAX_WH) & (pred[:, 3] < MAX_WH)
    keep = (score > conf_threshold) & wh_ok
    if classes is not None:
        keep &= np.isin(cls, np.asarray(classes))
    boxes = xywh_to_xyxy(pred[keep, :4])
    score, cls = score[keep], cls[keep]
    idx = batched_nms(boxes, score, cls, iou_threshold)[:max_detections]
    return np.concatenate((boxes[idx], score[idx, None], cls[idx, None].astype(np.float64)), 1)


def to_detections(rows: NDArray[np.floating], lb: Letterbox) -> list[Detection]:
    """Rows from :func:`filter_predictions` as detections in original-image pixels."""
    if rows.shape[0] == 0:
        return []
    boxes = lb.to_original(rows[:, :4])
    return [Detection(float(b[0]), float(b[1]), float(b[2]), float(b[3]), float(r[4]), int(r[5]))
            for b, r in zip(boxes, rows)]
