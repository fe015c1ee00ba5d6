"""The pad's drone fixes, frame by frame: where to look, the beacon found there, the fix to send.

:class:`DroneFixer` is pure apart from the image it is handed (no clock, no sockets): the pipeline
tells it the vehicle's reported position (:meth:`DroneFixer.observe_vehicle`, from the air unit's
PANODOCK_LANDING_STATE) and hands it each frame with its capture time (:meth:`DroneFixer.process`).

Where it looks, cheapest first:

1. **tracking**: a fix in the last ``track_timeout_s``: a window around it, as large as the drone
   can move since (``max_speed`` plus a margin) at its range;
2. **predicted**: a recent vehicle report: a window around where the vehicle says it is, as large as
   its estimate can be off (``drift_m``, PX4 outdoors) at that range;
3. **scan**: neither: the whole circle, on one frame in ``scan_every`` (the vehicle is far, or the
   air unit silent; a found beacon then starts tracking).

The range comes from the reported height (the vehicle's height above the pad plus the beacon's
height above the camera when the vehicle stands on the pad), or, without a report, from the
beacon's apparent size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ground.drone_fix.beacon import BeaconBlob, BeaconConfig, SearchWindow, find_beacons
from ground.drone_fix.locate import Located, LocateConfig, locate
from panodock.drone_fix_codec import FLAG_SEARCH_PREDICTED, FLAG_SIZE_MISMATCH, DroneFix
from panodock.fisheye import FisheyeCamera


_MODE_COUNTERS = {"scan": "scans", "tracking": "tracked", "predicted": "predicted"}


@dataclass(frozen=True)
class FixerConfig:
    """How the pad searches for the drone and ranges it."""

    beacon_landed_m: float = 0.05  # beacon above the camera with the vehicle on the pad
    drift_m: float = 3.0  # how far the vehicle's own estimate may be off horizontally
    max_speed: float = 3.0  # m/s the drone may move between frames while tracked
    track_timeout_s: float = 0.5
    report_timeout_s: float = 2.0  # an older vehicle report predicts nothing
    height_sd_m: float = 0.15  # the reported height's error
    climb_rate: float = 1.0  # m/s: the height's error grows with the report's age
    scan_every: int = 5
    min_quality: float = 0.05
    beacon: BeaconConfig = field(default_factory=BeaconConfig)
    locate: LocateConfig = field(default_factory=LocateConfig)


@dataclass
class FixerStats:
    frames: int = 0
    searched: int = 0
    found: int = 0
    scans: int = 0
    tracked: int = 0
    predicted: int = 0
    searched_pixels: int = 0


@dataclass(frozen=True)
class FixResult:
    """A fix with what was found, for the evaluation (the pipeline sends ``fix``)."""

    fix: DroneFix
    located: Located
    blob: BeaconBlob
    mode: str


class DroneFixer:
    def __init__(self, config: FixerConfig | None = None) -> None:
        self.config = config or FixerConfig()
        self.stats = FixerStats()
        self._vehicle: tuple[float, NDArray[np.float64]] | None = None  # (time, beacon position)
        self._last: tuple[float, NDArray[np.float64]] | None = None

    def observe_vehicle(self, north: float, east: float, down: float, at: float) -> None:
        """The vehicle's reported position relative to the pad (its LANDING_STATE, metres) at ``at``."""
        if all(math.isfinite(x) for x in (north, east, down)):
            beacon = np.array([north, east, down - self.config.beacon_landed_m])
            self._vehicle = (at, beacon)

    def _window(self, camera: FisheyeCamera, centre: NDArray[np.float64], margin_m: float) -> SearchWindow | None:
        u, v = camera.project(centre, frame="pad")
        if not (math.isfinite(u) and math.isfinite(v)):
            return None
        # two points at the same height h, margin_m apart, are at most 2 atan(margin / 2h) apart as
        # seen from the camera (symmetric about the zenith); the point may be nearer, never lower
        height = max(float(-centre[2]), 0.05)
        angle = 2.0 * math.atan2(margin_m, 2.0 * height)
        slope = camera.radius / camera.theta_max
        return SearchWindow(float(u), float(v), min(camera.radius, 1.3 * slope * angle + 8.0))

    def plan(self, camera: FisheyeCamera, t: float) -> tuple[str, SearchWindow | None] | None:
        """Where to look in a frame captured at ``t``: (mode, window); None to skip the frame."""
        cfg = self.config
        if self._last is not None and t - self._last[0] <= cfg.track_timeout_s:
            dt = max(t - self._last[0], 0.0)
            return "tracking", self._window(camera, self._last[1], cfg.max_speed * dt + 0.3)
        if self._vehicle is not None and t - self._vehicle[0] <= cfg.report_timeout_s:
            return "predicted", self._window(camera, self._vehicle[1], cfg.drift_m)
        if self.stats.frames % max(1, cfg.scan_every) == 0:
            return "scan", None
        return None

    def height(self, t: float) -> tuple[float | None, float]:
        """The beacon's height above the camera at ``t`` and its error (None: no recent report)."""
        cfg = self.config
        if self._vehicle is None or t - self._vehicle[0] > cfg.report_timeout_s:
            return None, math.inf
        age = max(0.0, t - self._vehicle[0])
        return float(-self._vehicle[1][2]), cfg.height_sd_m + cfg.climb_rate * age

    def process(self, image: NDArray[np.uint8], camera: FisheyeCamera, *, t: float, frame_seq: int,
                time_boot_ms: int, pad_id: int, flags: int = 0) -> FixResult | None:
        """The fix of one frame captured at ``t`` (``time_boot_ms`` on the pad's clock); None if
        the drone was not found or the frame was skipped."""
        stats = self.stats
        planned = self.plan(camera, t)
        stats.frames += 1
        if planned is None:
            return None
        mode, window = planned
        if mode != "scan" and window is None:
            return None
        stats.searched += 1
        counter = _MODE_COUNTERS[mode]
        setattr(stats, counter, getattr(stats, counter) + 1)
        if window is not None:
            x0, y0, x1, y1 = window.bounds(camera.width, camera.height)
            stats.searched_pixels += (x1 - x0) * (y1 - y0)
        else:
            stats.searched_pixels += camera.width * camera.height
        blobs = find_beacons(image, window, self.config.beacon, circle=(camera.cx, camera.cy, camera.radius))
        height, height_sd = self.height(t)  # always the report: a fix's own range came from it
        chosen = self._first_consistent(camera, blobs, height, height_sd, t)
        if chosen is None:
            if mode == "tracking" and self._last is not None and t - self._last[0] > self.config.track_timeout_s / 2:
                self._last = None  # lost: fall back to the prediction on the next frame
            return None
        blob, located = chosen
        quality = located.quality * min(1.0, blob.score / 0.5) * (0.8 if blob.candidates > 1 else 1.0)
        if quality < self.config.min_quality:
            return None
        stats.found += 1
        self._last = (t, np.array(located.position))
        fix_flags = located.flags | flags | (FLAG_SEARCH_PREDICTED if mode != "scan" else 0)
        fix = DroneFix(
            time_boot_ms=int(time_boot_ms), frame_seq=int(frame_seq) & 0xFFFF, latency_ms=0, pad_id=pad_id,
            position=located.position, covariance=tuple(tuple(float(x) for x in row) for row in located.covariance),
            direction=located.direction, quality=quality, flags=fix_flags, size_ratio=located.size_ratio,
        )
        return FixResult(fix, located, blob, mode)

    def _first_consistent(self, camera: FisheyeCamera, blobs: list[BeaconBlob], height: float | None,
                          height_sd: float, t: float) -> tuple[BeaconBlob, Located] | None:
        """The best candidate that fits what the vehicle reports, when it reports: an apparent size
        that fits the range (a green shirt or a lamp is too large or too small for a beacon there)
        and a position within the drift margin of the report (the vehicle is not 6 m from where it
        thinks it is); the best candidate when there is no report."""
        cfg = self.config
        for blob in blobs:
            located = locate(camera, blob.u, blob.v, diameter_px=blob.diameter_px, clipped=blob.clipped,
                             height_m=height, height_sd_m=height_sd, config=cfg.locate)
            if located is None:
                continue
            if height is not None and self._vehicle is not None:
                if located.flags & FLAG_SIZE_MISMATCH:
                    continue
                age = max(0.0, t - self._vehicle[0])
                off = math.hypot(located.position[0] - self._vehicle[1][0], located.position[1] - self._vehicle[1][1])
                if off > cfg.drift_m + cfg.max_speed * age:
                    continue
            return blob, located
        return None
