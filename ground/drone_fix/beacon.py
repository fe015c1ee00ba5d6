"""Finding the drone's beacon in a fisheye frame (pure: an image in, a blob out; numpy and OpenCV).

The beacon is a green LED disc under the drone's body. Seen by a colour camera its core saturates
and its halo stays green, so a pixel belongs to it when its green exceeds both red and blue by a
threshold and is at least ``min_green`` bright; the threshold is the window's mean green excess plus
a margin, between ``min_excess_floor`` (a sky or a glare veil, where the veil's white washes the
LED's colour out) and ``min_excess`` (grass); the saturated core next to such pixels joins
them. The sun and its glare are white or warm (no green excess), sky and clouds blue or grey, grass
green but dark. Connected regions are scored by their peak green, how green they are, and how
close they lie to the predicted pixel, and must be greener than a ring around them (the caller checks their size against the range); a region touching the search window's edge is flagged,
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
    split_margin: int = 40  # a region too large for a beacon is thresholded again at its mean plus this
    min_green: int = 150
    core_green: int = 235  # a saturated core pixel next to green ones belongs to the beacon
    min_peak: int = 225  # the region's brightest green: an LED saturates, a shirt rarely does
    min_contrast: float = 15.0  # the green pixels' mean excess over that of a 3-pixel ring around them
    min_area: int = 4  # a beacon at 5 m covers 8 or more with its glow; one or two pixels are noise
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


def beacon_mask(patch: NDArray[np.uint8], config: BeaconConfig
                ) -> tuple[NDArray[np.uint8], NDArray[np.uint8], NDArray[np.uint8]]:
    """The beacon pixels (0/1) of a BGR patch, its green pixels among them (0/255, the core left out),
    and the green excess of every pixel (saturated at 0)."""
    b, g, r = cv2.split(np.ascontiguousarray(patch))
    excess = cv2.subtract(g, cv2.max(r, b))
    threshold = min(config.min_excess, max(config.min_excess_floor, cv2.mean(excess)[0] + config.excess_margin))
    green = cv2.bitwise_and(cv2.compare(excess, threshold, cv2.CMP_GE),
                            cv2.compare(g, config.min_green, cv2.CMP_GE))
    if not cv2.countNonZero(green):
        return green, green, excess
    near = cv2.dilate(green, np.ones((3, 3), np.uint8), iterations=2)
    core = cv2.bitwise_and(near, cv2.compare(g, config.core_green, cv2.CMP_GE))
    return cv2.bitwise_or(green, core) // 255, green, excess


def find_beacon(image: NDArray[np.uint8], window: SearchWindow | None, config: BeaconConfig | None = None,
                *, circle: tuple[float, float, float] | None = None) -> BeaconBlob | None:
    """The best beacon candidate in ``window`` of ``image`` (the whole image when None); None if none.

    ``circle`` ``(cx, cy, radius)`` keeps candidates inside the fisheye circle.
    """
    found = find_beacons(image, window, config, circle=circle)
    return found[0] if found else None


def _ring_excess(excess: NDArray[np.uint8], labels: NDArray[np.int32], k: int,
                 box: tuple[int, int, int, int], pad: int = 3) -> float:
    """Mean green excess of the pixels within ``pad`` of region ``k``'s box that are not the region."""
    bx, by, bw, bh = box
    h, w = excess.shape
    x0, y0, x1, y1 = max(0, bx - pad), max(0, by - pad), min(w, bx + bw + pad), min(h, by + bh + pad)
    around = labels[y0:y1, x0:x1] != k
    if not around.any():
        return 0.0
    return float(excess[y0:y1, x0:x1][around].mean())


def find_beacons(image: NDArray[np.uint8], window: SearchWindow | None, config: BeaconConfig | None = None,
                 *, circle: tuple[float, float, float] | None = None) -> list[BeaconBlob]:
    """Every beacon candidate in ``window``, best first (see :func:`find_beacon`).

    A region too large for a beacon (a green-lit wall the LED may sit on) is thresholded again,
    alone, at its own mean excess plus ``split_margin``: an LED on it is greener than the wall.
    """
    cfg = config or BeaconConfig()
    h, w = image.shape[:2]
    if window is None:
        window = SearchWindow(w / 2.0, h / 2.0, max(w, h) / 2.0 + 1.0)
    x0, y0, x1, y1 = window.bounds(w, h)
    if x1 - x0 < 2 or y1 - y0 < 2:
        return []
    patch = image[y0:y1, x0:x1]
    mask, green_px, excess = beacon_mask(patch, cfg)
    if not cv2.countNonZero(mask):
        return []
    blobs: list[BeaconBlob] = []
    cx, cy, cw, ch = cv2.boundingRect(mask)  # label only where there is something to label
    _collect(np.ascontiguousarray(patch[cy:cy + ch, cx:cx + cw, 1]), excess[cy:cy + ch, cx:cx + cw],
             np.ascontiguousarray(mask[cy:cy + ch, cx:cx + cw]), green_px[cy:cy + ch, cx:cx + cw],
             (x0 + cx, y0 + cy), (x1 - x0, y1 - y0), window, cfg, circle, blobs, split=True)
    blobs.sort(key=lambda b: -b.score)
    return [BeaconBlob(b.u, b.v, b.area, b.diameter_px, b.peak, b.excess, b.score, b.clipped, len(blobs))
            for b in blobs]


def _collect(green: NDArray[np.uint8], excess: NDArray[np.uint8], mask: NDArray[np.uint8],
             green_px: NDArray[np.uint8], origin: tuple[int, int], span: tuple[int, int], window: SearchWindow,
             cfg: BeaconConfig, circle: tuple[float, float, float] | None, blobs: list[BeaconBlob], *,
             split: bool) -> None:
    """Append the candidates among ``mask``'s regions (arrays of one sub-image at ``origin`` of the
    image, inside a window ``span`` wide and high from the window's own origin)."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    ox, oy = origin
    for k in range(1, count):
        area = int(stats[k, cv2.CC_STAT_AREA])
        bx, by, bw, bh = (int(stats[k, i]) for i in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP,
                                                      cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
        sel = labels[by:by + bh, bx:bx + bw] == k
        ek = excess[by:by + bh, bx:bx + bw][sel].astype(np.float64)
        if area > cfg.max_area:
            if split:
                _split(green, excess, sel, (bx, by, bw, bh), float(ek.mean()), origin, span, window, cfg, circle,
                       blobs)
            continue
        if area < cfg.min_area:
            continue
        gk = green[by:by + bh, bx:bx + bw][sel].astype(np.float64)
        coloured = green_px[by:by + bh, bx:bx + bw][sel] > 0
        peak = int(gk[coloured].max()) if coloured.any() else 0
        if peak < cfg.min_peak:
            continue  # the LED's own green saturates; a white lamp beside a green wall does not
        ys, xs = np.nonzero(sel)
        weight = (gk - cfg.min_green + 1.0) * (ek + 1.0)  # the LED's disc is greener than its glow
        u = ox + bx + float(np.sum((xs + 0.5) * weight) / np.sum(weight))
        v = oy + by + float(np.sum((ys + 0.5) * weight) / np.sum(weight))
        if circle is not None and (u - circle[0]) ** 2 + (v - circle[1]) ** 2 > circle[2] ** 2:
            continue
        if float(ek[coloured].mean()) - _ring_excess(excess, labels, k, (bx, by, bw, bh)) < cfg.min_contrast:
            continue  # as green as what surrounds it: a lit green wall, not a light on it
        ex = float(ek.mean())
        dist = math.hypot(u - window.u, v - window.v) / max(window.half, 1.0)
        score = (peak / 255.0) * min(1.0, max(ex, 0.0) / 120.0 + 0.3) * (1.0 - 0.5 * min(dist, 1.0)) \
            * min(1.0, area / 6.0)
        wx0, wy0 = int(math.floor(window.u - window.half)), int(math.floor(window.v - window.half))
        gx0, gy0 = ox + bx, oy + by
        clipped = gx0 <= max(0, wx0) or gy0 <= max(0, wy0) or gx0 + bw >= max(0, wx0) + span[0] \
            or gy0 + bh >= max(0, wy0) + span[1]
        blobs.append(BeaconBlob(u, v, area, 2.0 * math.sqrt(area / math.pi), peak, ex, score, clipped, 0))


def _split(green: NDArray[np.uint8], excess: NDArray[np.uint8], sel: NDArray[np.bool_],
           box: tuple[int, int, int, int], mean_excess: float, origin: tuple[int, int], span: tuple[int, int],
           window: SearchWindow, cfg: BeaconConfig, circle: tuple[float, float, float] | None,
           blobs: list[BeaconBlob]) -> None:
    """Threshold one large region again at its own mean excess plus ``split_margin``."""
    bx, by, bw, bh = box
    g = np.ascontiguousarray(green[by:by + bh, bx:bx + bw])
    e = np.ascontiguousarray(excess[by:by + bh, bx:bx + bw])
    inside = sel.astype(np.uint8) * 255
    strong = cv2.bitwise_and(cv2.compare(e, min(255.0, mean_excess + cfg.split_margin), cv2.CMP_GE),
                             cv2.compare(g, cfg.min_green, cv2.CMP_GE))
    strong = cv2.bitwise_and(strong, inside)
    if not cv2.countNonZero(strong):
        return
    near = cv2.dilate(strong, np.ones((3, 3), np.uint8), iterations=2)
    core = cv2.bitwise_and(cv2.bitwise_and(near, cv2.compare(g, cfg.core_green, cv2.CMP_GE)), inside)
    _collect(g, e, cv2.bitwise_or(strong, core) // 255, strong, (origin[0] + bx, origin[1] + by), span, window,
             cfg, circle, blobs, split=False)
