"""A distance estimate from geometry alone: the elevation of a box's inner edge and a height prior.

Looking up, a person standing ``d`` metres away with the top of their head ``H`` metres above the
ground is seen at elevation ``atan((H - h_cam) / d)`` above the horizon, where ``h_cam`` is the
optical centre's height. The inner edge of their box (where the ray from the circle centre through
the box centre enters it; see :func:`ground.distance.features.ray_extent`) is their head, so
``d = (H - h_cam) / tan(pi / 2 - theta_inner)``. It needs no training, only the calibration, the
camera's height and a typical person height; it is wrong for people who sit or crouch (it places
them too far) and for people shorter than the prior (too far) or taller (too near).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ground.distance.features import as_boxes, ray_extent
from panodock.fisheye import FisheyeCamera

DEFAULT_PERSON_HEIGHT_M = 1.72
DEFAULT_CAMERA_HEIGHT_M = 0.12


@dataclass(frozen=True)
class HeightPriorEstimator:
    """``d = (person_height - camera_height) / tan(elevation of the inner edge)``, capped."""

    person_height_m: float = DEFAULT_PERSON_HEIGHT_M
    camera_height_m: float = DEFAULT_CAMERA_HEIGHT_M
    max_distance_m: float = 12.7

    def __post_init__(self) -> None:
        if not self.person_height_m > self.camera_height_m >= 0:
            raise ValueError(
                f"need person height > camera height >= 0, got {self.person_height_m} and {self.camera_height_m}")
        if not self.max_distance_m > 0:
            raise ValueError(f"maximum distance must be positive, got {self.max_distance_m}")

    @property
    def name(self) -> str:
        return "height prior"

    def predict(self, boxes: ArrayLike, camera: FisheyeCamera) -> NDArray[np.float64]:
        """Ground distances (m) of pixel boxes ``(N, 4)`` seen by ``camera``."""
        b = as_boxes(boxes)
        r_in, _, _ = ray_extent(b, camera.cx, camera.cy)
        elevation = math.pi / 2 - camera.inverse_radial(r_in)
        rise = self.person_height_m - self.camera_height_m
        with np.errstate(divide="ignore"):
            d = np.where(elevation > 0, rise / np.tan(np.clip(elevation, 1e-9, math.pi / 2)), np.inf)
        return np.clip(d, 0.0, self.max_distance_m)
