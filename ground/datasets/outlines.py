"""Object outlines: polygons along the pixel edges of a mask, and the tight boxes they give.

An outline traces the outer boundary of a mask's pixels through their corners (continuous pixel
coordinates, so pixel ``(col, row)`` spans ``[col, col + 1) x [row, row + 1)``). Its vertices are
corners of mask pixels and it contains the mask, so its convex hull is the mask's: the box of an
outline, rotated by any angle, is exactly the tight box of the rotated mask.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

Polygon = tuple[tuple[float, float], ...]


def mask_outline(mask: NDArray[np.bool_], offset: tuple[int, int] = (0, 0)) -> tuple[Polygon, ...]:
    """Outer outlines of a mask placed at ``offset`` (col, row), largest first; () if empty."""
    m = np.asarray(mask, dtype=bool)
    if m.ndim != 2:
        raise ValueError(f"a mask must be 2-D, got shape {m.shape}")
    if not m.any():
        return ()
    h, w = m.shape
    corners = np.zeros((h + 1, w + 1), np.uint8)
    corners[:h, :w] |= m
    corners[1:, :w] |= m
    corners[:h, 1:] |= m
    corners[1:, 1:] |= m
    contours, _ = cv2.findContours(corners, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    ox, oy = offset
    polys = []
    for c in sorted(contours, key=lambda c: -cv2.contourArea(c)):
        pts = c.reshape(-1, 2).astype(float) + (ox, oy)
        polys.append(tuple((float(x), float(y)) for x, y in pts))
    return tuple(polys)


def outline_bounds(outline: tuple[Polygon, ...]) -> tuple[float, float, float, float] | None:
    """``(x0, y0, x1, y1)`` of all outline vertices, or None without any."""
    pts = [p for poly in outline for p in poly]
    if not pts:
        return None
    xs = [p[0] for p in pts]
    ys = [p[1] for p in pts]
    return (min(xs), min(ys), max(xs), max(ys))
