"""Localization (paper eqs. 1-2): pad-frame positions of person boxes at their estimated distances.

A box's centre gives the bearing of the person from the calibrated fisheye centre (eq. 1, then the
camera's yaw offset into the pad frame) and the distance estimate scales that bearing (eq. 2):
``X_p = d_pred * unit(x_cam, y_cam)`` rotated by the yaw, plus the camera's position in the frame
the ground truth uses (``camera_ne``; the pad frame has the camera at its origin).

This is the part the live pipeline runs; the metrics and plots are in
:mod:`ground.localization.evaluate`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ground.distance.features import as_boxes
from panodock.fisheye import FisheyeCamera
from panodock.frames import localize

FloatArray = NDArray[np.float64]


def box_centres(boxes: ArrayLike) -> tuple[FloatArray, FloatArray]:
    b = as_boxes(boxes)
    return (b[:, 0] + b[:, 2]) / 2, (b[:, 1] + b[:, 3]) / 2


def localize_boxes(boxes: ArrayLike, distances: ArrayLike, camera: FisheyeCamera,
                   camera_ne: tuple[float, float] = (0.0, 0.0)) -> tuple[FloatArray, FloatArray]:
    """Pad-frame ``(north, east)`` of pixel boxes ``(N, 4)`` at their estimated distances (eq. 2)."""
    x, y = box_centres(boxes)
    d = np.asarray(distances, dtype=float).reshape(-1)
    if d.shape != x.shape:
        raise ValueError(f"{x.size} boxes but {d.size} distances")
    north, east = localize(x, y, d, camera.cx, camera.cy, camera.yaw_rad)
    return np.asarray(north, dtype=float) + camera_ne[0], np.asarray(east, dtype=float) + camera_ne[1]
