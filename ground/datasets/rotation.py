"""Rotational augmentation of circular fisheye images about the fisheye centre.

Turning the image about the circle's centre is what turning the camera on the pad does, so it is
valid for training and test sets alike (the paper uses 90, 180 and 270 degrees; any angle works).
Angles are counter-clockwise as the image is displayed. Boxes are recomputed from each object's
outline when it has one (exact: the tight box of the rotated mask), otherwise from the ellipse
inscribed in the old box, never from the old box's corners (which inflates it). Pad-frame
positions turn with the image (by ``+angle`` from north towards east), so that localising the
rotated box with the unchanged camera yaw still gives the labelled position.
"""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
from numpy.typing import NDArray

from ground.datasets.outlines import Polygon, outline_bounds
from ground.datasets.records import Box, ImageRecord, ObjectLabel


def _centre(record: ImageRecord, centre: tuple[float, float] | None) -> tuple[float, float]:
    if centre is not None:
        return (float(centre[0]), float(centre[1]))
    if record.width <= 0 or record.height <= 0:
        raise ValueError(f"{record.file_name}: image size unknown; give the fisheye centre")
    return (record.width / 2.0, record.height / 2.0)


def rotate_points(points: NDArray[np.float64], angle_deg: float, centre: tuple[float, float]) -> NDArray[np.float64]:
    """Rotate ``(N, 2)`` pixel points counter-clockwise (as displayed) about ``centre``."""
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    if abs(angle_deg % 90.0) < 1e-12:  # exact signs for quarter turns
        c, s = round(c), round(s)
    d = np.asarray(points, dtype=float) - centre
    return np.stack([d[:, 0] * c + d[:, 1] * s, -d[:, 0] * s + d[:, 1] * c], axis=1) + centre


def rotate_image(image: NDArray[np.generic], angle_deg: float, centre: tuple[float, float]) -> NDArray[np.generic]:
    """The image turned about ``centre`` (continuous pixel coordinates); outside is filled with 0.

    Quarter turns of a square image about its middle are exact pixel permutations.
    """
    h, w = image.shape[:2]
    quarter = angle_deg % 90.0 == 0.0
    if quarter and w == h and centre == (w / 2.0, h / 2.0):
        return np.ascontiguousarray(np.rot90(image, int(angle_deg // 90.0) % 4))
    m = cv2.getRotationMatrix2D((centre[0] - 0.5, centre[1] - 0.5), float(angle_deg), 1.0)
    flags = cv2.INTER_NEAREST if quarter else cv2.INTER_LINEAR
    return cv2.warpAffine(image, m, (w, h), flags=flags, borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def rotate_object(
    obj: ObjectLabel, angle_deg: float, centre: tuple[float, float], width: int, height: int
) -> ObjectLabel | None:
    """The object after the image is turned; None when it leaves the image entirely."""
    outline: tuple[Polygon, ...] = tuple(
        tuple((float(x), float(y)) for x, y in rotate_points(np.asarray(poly), angle_deg, centre))
        for poly in obj.outline if poly
    )
    if outline:
        bounds = outline_bounds(outline)
        assert bounds is not None
        box = _clipped(bounds, width, height)
    else:
        box = _ellipse_box(obj.box, angle_deg, centre, width, height)
    if box is None:
        return None
    north, east = obj.north, obj.east
    if north is not None and east is not None:
        a = math.radians(angle_deg)
        north, east = north * math.cos(a) - east * math.sin(a), north * math.sin(a) + east * math.cos(a)
    full = _ellipse_box(obj.box_full, angle_deg, centre, width, height) if obj.box_full else None
    return replace(obj, box=box, outline=outline, north=north, east=east, box_full=full)


def _clipped(bounds: tuple[float, float, float, float], width: int, height: int) -> Box | None:
    x0, y0, x1, y1 = bounds
    x0, x1 = max(0.0, x0), min(float(width), x1)
    y0, y1 = max(0.0, y0), min(float(height), y1)
    if x1 <= x0 or y1 <= y0:
        return None
    return Box.from_pixels_xyxy(x0, y0, x1, y1, width, height)


def _ellipse_box(box: Box, angle_deg: float, centre: tuple[float, float], width: int, height: int) -> Box | None:
    """Box of the rotated ellipse inscribed in ``box`` (no outline known)."""
    x0, y0, x1, y1 = box.to_pixels_xyxy(width, height)
    (cx, cy), = rotate_points(np.array([[(x0 + x1) / 2, (y0 + y1) / 2]]), angle_deg, centre)
    a, b = (x1 - x0) / 2, (y1 - y0) / 2
    t = math.radians(angle_deg)
    c, s = abs(math.cos(t)), abs(math.sin(t))
    if abs(angle_deg % 90.0) < 1e-12:
        c, s = float(round(c)), float(round(s))
    ex = math.sqrt((a * c) ** 2 + (b * s) ** 2)
    ey = math.sqrt((a * s) ** 2 + (b * c) ** 2)
    return _clipped((cx - ex, cy - ey, cx + ex, cy + ey), width, height)


def rotate_record(record: ImageRecord, angle_deg: float, *, centre: tuple[float, float] | None = None,
                  suffix: str | None = None) -> ImageRecord:
    """The labels of ``record`` after turning its image by ``angle_deg`` about the fisheye centre.

    ``suffix`` (default ``_rot<angle>``) is added to the file name's stem.
    """
    c = _centre(record, centre)
    objects = []
    for obj in record.objects:
        turned = rotate_object(obj, angle_deg, c, record.width, record.height)
        if turned is not None:
            objects.append(turned)
    tag = suffix if suffix is not None else f"_rot{angle_deg:g}"
    stem, dot, ext = record.file_name.rpartition(".")
    name = f"{stem}{tag}.{ext}" if dot else f"{record.file_name}{tag}"
    return replace(record, file_name=name, objects=tuple(objects))


def rotate_sample(image: NDArray[np.generic], record: ImageRecord, angle_deg: float, *,
                  centre: tuple[float, float] | None = None) -> tuple[NDArray[np.generic], ImageRecord]:
    """Turn an image and its labels together."""
    h, w = image.shape[:2]
    if (record.width, record.height) != (w, h):
        raise ValueError(
            f"{record.file_name}: labels are for {record.width}x{record.height} but the image is {w}x{h}"
        )
    c = _centre(record, centre)
    return rotate_image(image, angle_deg, c), rotate_record(record, angle_deg, centre=c)
