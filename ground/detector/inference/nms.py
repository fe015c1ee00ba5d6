"""Box arithmetic and non-maximum suppression in numpy (no torch, no torchvision).

Boxes are ``(n, 4)`` corner boxes ``x1, y1, x2, y2``. ``nms`` keeps, highest score first, every
box whose IoU with each box already kept is at most ``iou_threshold``; ``batched_nms`` does the
same within each class only (boxes of different classes never suppress each other).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.floating]


def xywh_to_xyxy(b: FloatArray) -> NDArray[np.float64]:
    """Centre-size boxes to corner boxes."""
    b = np.asarray(b, dtype=np.float64)
    half = b[..., 2:4] / 2.0
    return np.concatenate((b[..., :2] - half, b[..., :2] + half), axis=-1)


def xyxy_to_xywh(b: FloatArray) -> NDArray[np.float64]:
    b = np.asarray(b, dtype=np.float64)
    return np.concatenate(((b[..., :2] + b[..., 2:4]) / 2.0, b[..., 2:4] - b[..., :2]), axis=-1)


def box_area(b: FloatArray) -> NDArray[np.float64]:
    b = np.asarray(b, dtype=np.float64)
    return np.clip(b[..., 2] - b[..., 0], 0, None) * np.clip(b[..., 3] - b[..., 1], 0, None)


def iou_matrix(a: FloatArray, b: FloatArray) -> NDArray[np.float64]:
    """Pairwise IoU ``(len(a), len(b))``; 0 where both boxes are empty."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.clip(rb - lt, 0, None).prod(axis=2)
    union = box_area(a)[:, None] + box_area(b)[None, :] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def _check(boxes: FloatArray, scores: FloatArray, iou_threshold: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    boxes = np.asarray(boxes, dtype=np.float64)
    scores = np.asarray(scores, dtype=np.float64)
    if boxes.ndim != 2 or boxes.shape[1] != 4:
        raise ValueError(f"boxes must be (n, 4), got shape {boxes.shape}")
    if scores.shape != (boxes.shape[0],):
        raise ValueError(f"scores must be ({boxes.shape[0]},), got shape {scores.shape}")
    if not 0.0 <= iou_threshold <= 1.0:
        raise ValueError(f"iou_threshold must be within [0, 1], got {iou_threshold}")
    return boxes, scores


def nms(boxes: FloatArray, scores: FloatArray, iou_threshold: float) -> NDArray[np.int64]:
    """Indices of the boxes kept, by decreasing score (ties: lower index first)."""
    boxes, scores = _check(boxes, scores, iou_threshold)
    order = np.argsort(-scores, kind="stable")
    areas = box_area(boxes)
    keep: list[int] = []
    while order.size:
        i = int(order[0])
        keep.append(i)
        rest = order[1:]
        if not rest.size:
            break
        lt = np.maximum(boxes[i, :2], boxes[rest, :2])
        rb = np.minimum(boxes[i, 2:], boxes[rest, 2:])
        inter = np.clip(rb - lt, 0, None).prod(axis=1)
        union = areas[i] + areas[rest] - inter
        iou = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
        order = rest[iou <= iou_threshold]
    return np.asarray(keep, dtype=np.int64)


def batched_nms(boxes: FloatArray, scores: FloatArray, classes: NDArray[np.integer],
                iou_threshold: float) -> NDArray[np.int64]:
    """NMS within each class; indices by decreasing score over all classes."""
    boxes, scores = _check(boxes, scores, iou_threshold)
    classes = np.asarray(classes)
    if classes.shape != scores.shape:
        raise ValueError(f"classes must be ({scores.shape[0]},), got shape {classes.shape}")
    if boxes.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    # shift each class to its own region so that one pass never mixes classes
    span = float(np.max(np.abs(boxes))) * 2.0 + 1.0
    shifted = boxes + (classes.astype(np.float64) * span)[:, None]
    return nms(shifted, scores, iou_threshold)
