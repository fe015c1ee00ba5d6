"""Training augmentations for circular fisheye frames (numpy / OpenCV, seeded).

* rotation about the fisheye centre (the paper's rotational augmentation; any angle, or quarter
  turns only), through :mod:`ground.datasets.rotation` so boxes come from outlines when known;
* multi-resolution: each batch resized to a random multiple of 32 within ``±50 %`` of the base
  size (:func:`multi_resolution_size`, applied to the whole batch by the training loop);
* geometric: small random scale and shift, horizontal and vertical mirroring;
* photometric: hue, saturation and value jitter.

Labels here are ``(n, 5)`` arrays ``class, x1, y1, x2, y2`` in pixels of the current image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from ground.datasets.records import ImageRecord
from ground.datasets.rotation import rotate_sample

MIN_BOX_PIXELS = 2.0


@dataclass(frozen=True)
class AugmentConfig:
    """Probabilities and ranges of each augmentation (all off with :meth:`none`)."""

    rotate_p: float = 0.75
    rotate_quarter_turns_only: bool = False
    scale: float = 0.15          # zoom factor drawn from [1 - scale, 1 + scale]
    translate: float = 0.05      # shift drawn from +- translate of the size
    flip_lr: float = 0.5
    flip_ud: float = 0.5
    hsv_h: float = 0.015
    hsv_s: float = 0.7
    hsv_v: float = 0.4
    multi_resolution: float = 0.5  # batch size factor drawn from [1 - mr, 1 + mr]; 0 = off

    def __post_init__(self) -> None:
        for name in ("rotate_p", "flip_lr", "flip_ud"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"{name} is a probability, got {v}")
        if not 0.0 <= self.multi_resolution < 1.0:
            raise ValueError(f"multi_resolution must be within [0, 1), got {self.multi_resolution}")
        if not 0.0 <= self.scale < 1.0:
            raise ValueError(f"scale must be within [0, 1), got {self.scale}")

    @classmethod
    def none(cls) -> AugmentConfig:
        return cls(rotate_p=0.0, scale=0.0, translate=0.0, flip_lr=0.0, flip_ud=0.0,
                   hsv_h=0.0, hsv_s=0.0, hsv_v=0.0, multi_resolution=0.0)


def record_labels(record: ImageRecord) -> NDArray[np.float64]:
    """``(n, 5)`` class + pixel corner boxes of a record."""
    rows = [(o.category, *o.box.to_pixels_xyxy(record.width, record.height)) for o in record.objects]
    return np.asarray(rows, dtype=np.float64).reshape(-1, 5)


def random_rotation(image: NDArray[np.uint8], record: ImageRecord, rng: np.random.Generator,
                    cfg: AugmentConfig) -> tuple[NDArray[np.uint8], ImageRecord]:
    """Turn the frame and its labels about the fisheye centre (image centre), maybe."""
    if cfg.rotate_p <= 0 or rng.random() >= cfg.rotate_p:
        return image, record
    if cfg.rotate_quarter_turns_only:
        angle = float(rng.integers(1, 4) * 90)
    else:
        angle = float(rng.uniform(0.0, 360.0))
    out, rec = rotate_sample(image, record, angle)
    return np.ascontiguousarray(out), rec


def random_affine(image: NDArray[np.uint8], labels: NDArray[np.float64], rng: np.random.Generator,
                  cfg: AugmentConfig, fill: int = 114) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
    """Zoom about the image centre and shift; boxes move exactly (axis-aligned map)."""
    if cfg.scale <= 0 and cfg.translate <= 0:
        return image, labels
    h, w = image.shape[:2]
    s = float(rng.uniform(1 - cfg.scale, 1 + cfg.scale))
    tx = float(rng.uniform(-cfg.translate, cfg.translate)) * w
    ty = float(rng.uniform(-cfg.translate, cfg.translate)) * h
    m = np.array([[s, 0, (1 - s) * w / 2 + tx], [0, s, (1 - s) * h / 2 + ty]], dtype=np.float64)
    out = cv2.warpAffine(image, m, (w, h), flags=cv2.INTER_LINEAR, borderValue=(fill, fill, fill))
    lab = labels.copy()
    lab[:, [1, 3]] = lab[:, [1, 3]] * s + m[0, 2]
    lab[:, [2, 4]] = lab[:, [2, 4]] * s + m[1, 2]
    return out, clip_labels(lab, w, h)


def clip_labels(labels: NDArray[np.float64], w: int, h: int) -> NDArray[np.float64]:
    """Boxes clipped to the image; those left thinner than ``MIN_BOX_PIXELS`` dropped."""
    lab = labels.copy()
    lab[:, [1, 3]] = np.clip(lab[:, [1, 3]], 0, w)
    lab[:, [2, 4]] = np.clip(lab[:, [2, 4]], 0, h)
    keep = ((lab[:, 3] - lab[:, 1]) >= MIN_BOX_PIXELS) & ((lab[:, 4] - lab[:, 2]) >= MIN_BOX_PIXELS)
    return lab[keep]


def random_flips(image: NDArray[np.uint8], labels: NDArray[np.float64], rng: np.random.Generator,
                 cfg: AugmentConfig) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
    h, w = image.shape[:2]
    lab = labels.copy()
    if cfg.flip_lr > 0 and rng.random() < cfg.flip_lr:
        image = image[:, ::-1]
        lab[:, [1, 3]] = w - lab[:, [3, 1]]
    if cfg.flip_ud > 0 and rng.random() < cfg.flip_ud:
        image = image[::-1]
        lab[:, [2, 4]] = h - lab[:, [4, 2]]
    return np.ascontiguousarray(image), lab


def random_hsv(image: NDArray[np.uint8], rng: np.random.Generator, cfg: AugmentConfig) -> NDArray[np.uint8]:
    """Hue / saturation / value gains drawn from ``1 +- cfg.hsv_*`` (BGR image)."""
    if cfg.hsv_h <= 0 and cfg.hsv_s <= 0 and cfg.hsv_v <= 0:
        return image
    gains = rng.uniform(-1, 1, 3) * np.array([cfg.hsv_h, cfg.hsv_s, cfg.hsv_v]) + 1
    hue, sat, val = cv2.split(cv2.cvtColor(image, cv2.COLOR_BGR2HSV))
    x = np.arange(256, dtype=np.float64)
    lut_h = ((x * gains[0]) % 180).astype(np.uint8)
    lut_s = np.clip(x * gains[1], 0, 255).astype(np.uint8)
    lut_v = np.clip(x * gains[2], 0, 255).astype(np.uint8)
    hsv = cv2.merge((cv2.LUT(hue, lut_h), cv2.LUT(sat, lut_s), cv2.LUT(val, lut_v)))
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)


def multi_resolution_size(base: int, rng: np.random.Generator, factor: float, stride: int = 32) -> int:
    """A random size within ``base * (1 +- factor)``, a multiple of ``stride`` (at least one stride)."""
    if factor <= 0:
        return base
    lo = max(stride, int(math.ceil(base * (1 - factor) / stride)) * stride)
    hi = max(lo, int(math.floor(base * (1 + factor) / stride)) * stride)
    return int(rng.integers(lo // stride, hi // stride + 1)) * stride
