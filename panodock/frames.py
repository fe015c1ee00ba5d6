"""Frames and the conversions between them (pure functions; scalars or numpy arrays).

- Image: origin top-left, x right, y down, pixels; fisheye circle centre (cx, cy).
- Camera (paper eq. 1, with the calibrated centre): x_cam = -(y_img - cy), y_cam = -(x_img - cx).
  For a camera looking up this is a right-handed horizontal frame (z down), a pure rotation of the
  pad's north/east: no mirror.
- Pad: north/east metres from the camera = camera axes rotated by the camera's yaw offset ``yaw``
  (the heading of the camera's x axis, clockwise from north seen from above, radians).
- Vehicle local NED (PX4 LOCAL_POSITION_NED): pad north/east plus the pad's local position.
"""

from __future__ import annotations

import math
from typing import TypeVar

import numpy as np

T = TypeVar("T", float, np.ndarray)


def image_to_camera(x_img: T, y_img: T, cx: float, cy: float) -> tuple[T, T]:
    """Paper eq. 1 through the calibrated centre."""
    return -(y_img - cy), -(x_img - cx)


def camera_to_image(x_cam: T, y_cam: T, cx: float, cy: float) -> tuple[T, T]:
    """Inverse of :func:`image_to_camera`."""
    return cx - y_cam, cy - x_cam


def camera_to_pad(x_cam: T, y_cam: T, yaw: float) -> tuple[T, T]:
    """Rotate camera axes by the camera yaw offset into pad north/east."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * x_cam - s * y_cam, s * x_cam + c * y_cam


def pad_to_camera(north: T, east: T, yaw: float) -> tuple[T, T]:
    """Inverse of :func:`camera_to_pad`."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * north + s * east, -s * north + c * east


def pad_to_local(north: T, east: T, pad_ned: tuple[float, float, float]) -> tuple[T, T]:
    """Pad north/east into the vehicle's local NED (horizontal part)."""
    return north + pad_ned[0], east + pad_ned[1]


def local_to_pad(north: T, east: T, pad_ned: tuple[float, float, float]) -> tuple[T, T]:
    """Inverse of :func:`pad_to_local`."""
    return north - pad_ned[0], east - pad_ned[1]


def bearing_unit(x_img: T, y_img: T, cx: float, cy: float, yaw: float) -> tuple[T, T]:
    """Unit pad-frame direction from the camera toward an image point (the paper's eq. 2 vector).

    A point at the centre itself has no bearing: the result is (0, 0) there.
    """
    x_cam, y_cam = image_to_camera(x_img, y_img, cx, cy)
    norm = np.hypot(x_cam, y_cam)
    safe = np.where(norm > 0, norm, 1.0)
    north, east = camera_to_pad(x_cam / safe, y_cam / safe, yaw)
    if np.ndim(norm) == 0:
        return (float(north), float(east)) if norm > 0 else (0.0, 0.0)
    return np.where(norm > 0, north, 0.0), np.where(norm > 0, east, 0.0)


def localize(x_img: T, y_img: T, distance: T, cx: float, cy: float, yaw: float) -> tuple[T, T]:
    """Paper eq. 2: the person at ``distance`` metres along the bearing of the box centre (pad frame)."""
    un, ue = bearing_unit(x_img, y_img, cx, cy, yaw)
    return un * distance, ue * distance
