"""Regressor inputs computed from person boxes: the paper's normalised box, and fisheye features.

Boxes arrive as pixel corners ``(x1, y1, x2, y2)`` (one row per box) in the full camera image.

- **paper**: the box centre and size normalised by the image width and height, ``(cx, cy, w, h)``,
  exactly what the paper's XGBoost reads. These depend on where in the image a person stands, so a
  model learns the lens anew for every camera yaw it has (not) seen.
- **fisheye**: quantities that do not change when the camera turns about its axis, from the
  calibrated circle: where the ray from the circle centre through the box centre enters and leaves
  the box, as angles from the optical axis (``theta_inner``, the person's head for someone standing
  on the ground; ``theta_outer``, their feet); the box centre's radius over the circle radius; the
  azimuth the box spans seen from the centre; its size over the radius; and how oblique its bearing
  is to the image axes (an axis-aligned box of a radial figure is widest at 45 degrees).

Everything here is numpy only and pure.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from panodock.fisheye import FisheyeCamera

PAPER = "paper"
FISHEYE = "fisheye"
FEATURE_SETS: dict[str, tuple[str, ...]] = {
    PAPER: ("cx", "cy", "w", "h"),
    FISHEYE: ("theta_inner", "theta_outer", "radius", "azimuth_span", "size", "obliqueness"),
}

FloatArray = NDArray[np.float64]


def as_boxes(boxes: ArrayLike) -> FloatArray:
    """Validate pixel corner boxes into a ``(N, 4)`` float array."""
    b = np.asarray(boxes, dtype=float)
    if b.size == 0:
        return np.zeros((0, 4))
    b = b.reshape(-1, 4) if b.ndim == 1 else b
    if b.ndim != 2 or b.shape[1] != 4:
        raise ValueError(f"boxes must have shape (N, 4) as x1, y1, x2, y2; got {np.shape(boxes)}")
    if not np.all(np.isfinite(b)):
        raise ValueError("boxes must be finite numbers")
    if np.any(b[:, 2] < b[:, 0]) or np.any(b[:, 3] < b[:, 1]):
        raise ValueError("boxes must have x2 >= x1 and y2 >= y1")
    return b


def normalised_to_pixels(cxcywh: ArrayLike, width: int, height: int) -> FloatArray:
    """Normalised ``(cx, cy, w, h)`` rows (the tables' form) to pixel corners."""
    n = np.asarray(cxcywh, dtype=float).reshape(-1, 4)
    cx, cy, w, h = n[:, 0] * width, n[:, 1] * height, n[:, 2] * width, n[:, 3] * height
    return np.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], axis=1)


def paper_features(boxes: ArrayLike, width: int, height: int) -> FloatArray:
    """``(cx, cy, w, h)`` normalised by the image size (paper, DESIGN "Defaults")."""
    if width <= 0 or height <= 0:
        raise ValueError(f"image size must be positive, got {width}x{height}")
    b = as_boxes(boxes)
    return np.stack([
        (b[:, 0] + b[:, 2]) / 2 / width, (b[:, 1] + b[:, 3]) / 2 / height,
        (b[:, 2] - b[:, 0]) / width, (b[:, 3] - b[:, 1]) / height,
    ], axis=1)


def ray_extent(boxes: ArrayLike, cx: float, cy: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Pixels from ``(cx, cy)`` where the ray through each box centre enters and leaves the box.

    Returns ``(r_enter, r_exit, r_centre)``; a box containing the point has ``r_enter = 0``.
    """
    b = as_boxes(boxes)
    mx, my = (b[:, 0] + b[:, 2]) / 2 - cx, (b[:, 1] + b[:, 3]) / 2 - cy
    r_c = np.hypot(mx, my)
    safe = np.where(r_c > 0, r_c, 1.0)
    ux, uy = np.where(r_c > 0, mx / safe, 1.0), np.where(r_c > 0, my / safe, 0.0)
    enter = np.zeros(len(b))
    leave = np.full(len(b), np.inf)
    for lo, hi, origin, u in ((b[:, 0], b[:, 2], cx, ux), (b[:, 1], b[:, 3], cy, uy)):
        with np.errstate(divide="ignore", invalid="ignore"):
            s1, s2 = (lo - origin) / u, (hi - origin) / u
        near, far = np.minimum(s1, s2), np.maximum(s1, s2)
        parallel = np.abs(u) < 1e-12
        near = np.where(parallel, -np.inf, near)
        far = np.where(parallel, np.inf, far)
        enter, leave = np.maximum(enter, near), np.minimum(leave, far)
    return np.maximum(enter, 0.0), np.maximum(leave, 0.0), r_c


def azimuth_span(boxes: ArrayLike, cx: float, cy: float) -> FloatArray:
    """Angle (radians) the box covers seen from ``(cx, cy)``; 2 pi when the box contains it."""
    b = as_boxes(boxes)
    xs = np.stack([b[:, 0], b[:, 2], b[:, 2], b[:, 0]], axis=1) - cx
    ys = np.stack([b[:, 1], b[:, 1], b[:, 3], b[:, 3]], axis=1) - cy
    mid = np.arctan2((b[:, 1] + b[:, 3]) / 2 - cy, (b[:, 0] + b[:, 2]) / 2 - cx)
    rel = np.angle(np.exp(1j * (np.arctan2(ys, xs) - mid[:, None])))
    span = rel.max(axis=1) - rel.min(axis=1)
    inside = (b[:, 0] <= cx) & (cx <= b[:, 2]) & (b[:, 1] <= cy) & (cy <= b[:, 3])
    return np.where(inside, 2 * math.pi, span)


def fisheye_features(boxes: ArrayLike, camera: FisheyeCamera) -> FloatArray:
    """The rotation-invariant features of :data:`FEATURE_SETS` ``["fisheye"]``, one row per box."""
    b = as_boxes(boxes)
    r_in, r_out, r_c = ray_extent(b, camera.cx, camera.cy)
    theta_in = camera.inverse_radial(r_in)
    theta_out = camera.inverse_radial(r_out)
    bearing = np.arctan2((b[:, 1] + b[:, 3]) / 2 - camera.cy, (b[:, 0] + b[:, 2]) / 2 - camera.cx)
    size = np.sqrt((b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])) / camera.radius
    return np.stack([theta_in, theta_out, r_c / camera.radius, azimuth_span(b, camera.cx, camera.cy),
                     size, np.abs(np.sin(2 * bearing))], axis=1)


def compute(feature_set: str, boxes: ArrayLike, camera: FisheyeCamera) -> FloatArray:
    """Features of ``feature_set`` for pixel boxes seen by ``camera``."""
    if feature_set == PAPER:
        return paper_features(boxes, camera.width, camera.height)
    if feature_set == FISHEYE:
        return fisheye_features(boxes, camera)
    raise ValueError(f"unknown feature set {feature_set!r}; expected one of {sorted(FEATURE_SETS)}")
