"""Labels of a rendered frame, taken from each person's projected mask.

Boxes are the tight axis-aligned box of the mask's pixels in continuous pixel coordinates
(a mask covering columns ``c0..c1`` spans ``[c0, c1 + 1)``), normalised by the image size as
``(cx, cy, w, h)``. Outlines (:func:`ground.datasets.outlines.mask_outline`) trace the mask's pixel
edges, which is what the rotation augmentation needs to recompute tight boxes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ground.datasets.outlines import Polygon, mask_outline

__all__ = ["DroneLabel", "PersonLabel", "RenderedFrame", "mask_box", "mask_outline", "normalise_box"]
NormBox = tuple[float, float, float, float]


@dataclass(frozen=True)
class PersonLabel:
    """What is known about one person in one frame.

    ``box`` is the visible mask's box, ``box_full`` the box of the person had nothing occluded
    them (both normalised ``(cx, cy, w, h)``, ``None`` when no pixel shows). ``distance`` is the
    2-D ground distance from the camera in metres, ``north`` / ``east`` the pad-frame position.
    ``visibility`` is visible mask pixels over unoccluded mask pixels.
    """

    track_id: int
    box: NormBox | None
    box_full: NormBox | None
    outline: tuple[Polygon, ...]
    north: float
    east: float
    distance: float
    height_m: float
    pose: str
    visibility: float
    visible_pixels: int


@dataclass(frozen=True)
class DroneLabel:
    """What is known about the drone in one frame (scenes with a drone only).

    ``north`` / ``east`` / ``down`` are the beacon's true pad-frame position relative to the
    camera (metres), ``height_m`` its height above the ground. ``box`` / ``box_full`` are the
    visible and unoccluded boxes of the whole drone (body, arms, rotors, beacon), normalised
    ``(cx, cy, w, h)``; ``beacon_pixel`` the true projection of the beacon's centre;
    ``beacon_visibility`` its visible pixels over its unoccluded pixels.
    """

    north: float
    east: float
    down: float
    height_m: float
    box: NormBox | None
    box_full: NormBox | None
    beacon_pixel: tuple[float, float]
    beacon_visibility: float
    visibility: float


@dataclass(frozen=True)
class RenderedFrame:
    """One frame: the BGR image, its time and index, a label for every person in the scene, and
    the drone's label when the scene has a drone."""

    recording_id: str
    index: int
    t: float
    image: NDArray[np.uint8]
    people: tuple[PersonLabel, ...]
    drone: DroneLabel | None = None


def mask_box(mask: NDArray[np.bool_], offset: tuple[int, int] = (0, 0)) -> tuple[float, float, float, float] | None:
    """Tight pixel box ``(x0, y0, x1, y1)`` of a mask placed at ``offset`` (col, row); None if empty."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    ox, oy = offset
    return (float(cols[0] + ox), float(rows[0] + oy), float(cols[-1] + 1 + ox), float(rows[-1] + 1 + oy))


def normalise_box(box: tuple[float, float, float, float], width: int, height: int) -> NormBox:
    """Pixel ``(x0, y0, x1, y1)`` to normalised ``(cx, cy, w, h)``."""
    x0, y0, x1, y1 = box
    return ((x0 + x1) / 2 / width, (y0 + y1) / 2 / height, (x1 - x0) / width, (y1 - y0) / height)
