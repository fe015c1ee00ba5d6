"""Finding the drone's beacon in a fisheye frame (pure: an image in, a blob out; numpy and OpenCV).

The beacon is a green LED disc under the drone's body. Seen by a colour camera its core saturates
and its halo stays green, so a pixel belongs to it when its green exceeds both red and blue by a
threshold and is at least ``min_green`` bright; the threshold is the window's mean green excess plus
a margin, between ``min_excess_floor`` (a sky or a glare veil, where the veil's white washes the
LED's colour out) and ``min_excess`` (grass); the saturated core next to such pixels joins
them. The sun and its glare are white or warm (no green excess), sky and clouds blue or grey, grass
green but dark. Connected regions are scored by their peak green, how green they are, and how
close they lie to the predicted pixel (the caller checks their size against the range); a region touching the search window's edge is flagged,
since its centre may be biased. The centre is the centroid weighted by brightness and green excess
(sub-pixel), so the LED's disc counts more than its glow over the sky.

The search runs in a window (:class:`SearchWindow`) around the predicted position, so its cost is
that of a few thousand pixels, not of the whole frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class BeaconConfig:
    """What a beacon pixel and a beacon region look like."""

    min_excess: int = 45  # green over max(red, blue), grey levels, over a green background
    min_excess_floor: int = 25  # ... and over a background with no green excess (sky, glare)
    excess_margin: int = 25  # the threshold is the window's mean excess plus this, between the two
    min_green: int = 150
    core_green: int = 235  # a saturated core pixel next to green ones belongs to the beacon
    min_peak: int = 225  # the region's brightest green: an LED saturates, a shirt rarely does
    min_area: int = 2
    max_area: int = 4000


@dataclass(frozen=True)
class SearchWindow:
    """A square window of the image: centre pixel and half side (pixels)."""

    u: float
    v: float
    half: float

    def bounds(self, width: int, height: int) -> tuple[int, int, int, int]:
        x0 = int(max(0, math.floor(self.u - self.half)))
        y0 = int(max(0, math.floor(self.v - self.half)))
        x1 = int(min(width, math.ceil(self.u + self.half)))
        y1 = int(min(height, math.ceil(self.v + self.half)))
        return x0, y0, max(x0, x1), max(y0, y1)


@dataclass(frozen=True)
class BeaconBlob:
    """A beacon candidate: centroid ``(u, v)`` (pixels), area, size and how sure."""

    u: float
    v: float
    area: int
    diameter_px: float  # diameter of the disc with the region's area
    peak: int
    excess: float  # mean green excess over the region
    score: float
    clipped: bool  # touches the window's edge
    candidates: int  # regions that passed the tests (1 = unambiguous)


def beacon_mask(patch: NDArray[np.uint8], config: BeaconConfig) -> tuple[NDArray[np.uint8], NDArray[np.uint8]]:
    """The beacon pixels (0/1) of a BGR patch, and the green excess of every pixel (saturated at 0)."""
    b, g, r = cv2.split(np.ascontiguousarray(patch))
    excess = cv2.subtract(g, cv2.max(r, b))
    threshold = min(config.min_excess, max(config.min_excess_floor, cv2.mean(excess)[0] + config.excess_margin))
    green = cv2.bitwise_and(cv2.compare(excess, threshold, cv2.CMP_GE),
                            cv2.compare(g, config.min_green, cv2.CMP_GE))
    if not cv2.countNonZero(green):
        return green, excess
    near = cv2.dilate(green, np.ones((3, 3), np.uint8), iterations=2)
    core = cv2.bitwise_and(near, cv2.compare(g, config.core_green, cv2.CMP_GE))
    return cv2.bitwise_or(green, core) // 255, excess


def find_beacon(image: NDArray[np.uint8], window: SearchWindow | None, config: BeaconConfig | None = None,
                *, circle: tuple[float, float, float] | None = None) -> BeaconBlob | None:
    """The best beacon candidate in ``window`` of ``image`` (the whole image when None); None if none.

    ``circle`` ``(cx, cy, radius)`` keeps candidates inside the fisheye circle.
    """
    found = find_beacons(image, window, config, circle=circle)
    return found[0] if found else None


def find_beacons(image: NDArray[np.uint8], window: SearchWindow | None, config: BeaconConfig | None = None,
                 *, circle: tuple[float, float, float] | None = None) -> list[BeaconBlob]:
    """Every beacon candidate in ``window``, best first (see :func:`find_beacon`)."""
    cfg = config or BeaconConfig()
    h, w = image.shape[:2]
    if window is None:
        window = SearchWindow(w / 2.0, h / 2.0, max(w, h) / 2.0 + 1.0)
    x0, y0, x1, y1 = window.bounds(w, h)
    if x1 - x0 < 2 or y1 - y0 < 2:
        return []
    patch = image[y0:y1, x0:x1]
    mask, excess = beacon_mask(patch, cfg)
    if not cv2.countNonZero(mask):
        return []
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    green = patch[..., 1]
    blobs: list[BeaconBlob] = []
    for k in range(1, count):
        area = int(stats[k, cv2.CC_STAT_AREA])
        if not cfg.min_area <= area <= cfg.max_area:
            continue
        bx, by, bw, bh = (int(stats[k, i]) for i in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP,
                                                      cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
        sel = labels[by:by + bh, bx:bx + bw] == k
        gk = green[by:by + bh, bx:bx + bw][sel].astype(np.float64)
        peak = int(gk.max())
        if peak < cfg.min_peak:
            continue
        ys, xs = np.nonzero(sel)
        ek = excess[by:by + bh, bx:bx + bw][sel].astype(np.float64)
        weight = (gk - cfg.min_green + 1.0) * (ek + 1.0)  # the LED's disc is greener than its glow
        u = x0 + bx + float(np.sum((xs + 0.5) * weight) / np.sum(weight))
        v = y0 + by + float(np.sum((ys + 0.5) * weight) / np.sum(weight))
        if circle is not None and (u - circle[0]) ** 2 + (v - circle[1]) ** 2 > circle[2] ** 2:
            continue
        ex = float(ek.mean())
        dist = math.hypot(u - window.u, v - window.v) / max(window.half, 1.0)
        score = (peak / 255.0) * min(1.0, max(ex, 0.0) / 120.0 + 0.3) * (1.0 - 0.5 * min(dist, 1.0)) \
            * min(1.0, area / 6.0)
        clipped = bx == 0 or by == 0 or bx + bw >= x1 - x0 or by + bh >= y1 - y0
        blobs.append(BeaconBlob(u, v, area, 2.0 * math.sqrt(area / math.pi), peak, ex, score, clipped, 0))
    blobs.sort(key=lambda b: -b.score)
    return [BeaconBlob(b.u, b.v, b.area, b.diameter_px, b.peak, b.excess, b.score, b.clipped, len(blobs))
            for b in blobs]
