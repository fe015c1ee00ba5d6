"""From a beacon's pixel to the drone's pad-frame position and its covariance (pure; numpy only).

The calibrated fisheye model gives the ray of the beacon's centre (:meth:`FisheyeCamera.unproject`,
pad frame): its bearing and elevation. The range comes from the beacon's height above the camera,
which the pad learns from the vehicle's PANODOCK_LANDING_STATE: the position is the ray intersected
with that height. The covariance is the first-order propagation of the centre's pixel error and the
height's error through that intersection (a numerical Jacobian). The beacon's apparent size is the
check: a disc of known radius, facing down, at that range, should cover about so many pixels; when
no height is known it gives a coarse range by itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from panodock.drone_fix_codec import (FLAG_CLIPPED, FLAG_NEAR_HORIZON, FLAG_RANGE_FROM_HEIGHT,
                                      FLAG_SIZE_MISMATCH)
from panodock.fisheye import FisheyeCamera

_MIN_ELEVATION_RAD = math.radians(3.0)  # below this a height gives no useful range
_NEAR_HORIZON_RAD = math.radians(20.0)


@dataclass(frozen=True)
class LocateConfig:
    """The beacon's size and how well its centre and height are known."""

    beacon_radius_m: float = 0.05
    pixel_sd: float = 0.35  # centroid error floor, pixels
    pixel_sd_per_px: float = 0.08  # plus this much per pixel of beacon diameter (blur, bloom)
    size_low: float = 0.4  # apparent / expected diameter below this: size mismatch
    size_high: float = 5.0  # (the bloom makes a small beacon look larger, the more so in glare)
    size_slack_px: float = 2.5
    size_range_sd: float = 0.35  # relative range error of a range from the apparent size


@dataclass(frozen=True)
class Located:
    """A beacon located in the pad frame (metres, relative to the camera)."""

    position: tuple[float, float, float]
    covariance: NDArray[np.float64]  # 3x3
    direction: tuple[float, float, float]
    elevation_rad: float
    bearing_rad: float
    size_ratio: float
    flags: int
    quality: float


def ray(camera: FisheyeCamera, u: float, v: float) -> NDArray[np.float64]:
    """Unit pad-frame direction of pixel ``(u, v)``."""
    return camera.unproject(np.array([u, v]), frame="pad")


def intersect(camera: FisheyeCamera, u: float, v: float, height_m: float) -> NDArray[np.float64]:
    """The point on the ray of ``(u, v)`` that lies ``height_m`` above the camera."""
    d = ray(camera, u, v)
    return d * (height_m / -d[2])


def expected_diameter_px(camera: FisheyeCamera, u: float, v: float, range_m: float, radius_m: float) -> float:
    """Diameter (pixels, of the equal-area disc) of a downward-facing disc at ``range_m`` on the ray
    of ``(u, v)``: tangential scale ``r / sin(theta)``, radial ``dr / dtheta``, foreshortening ``cos``."""
    r = math.hypot(u - camera.cx, v - camera.cy)
    theta = float(camera.inverse_radial(r))
    eps = 1e-4
    radial = float(camera.radial(theta + eps) - camera.radial(max(theta - eps, 0.0))) / (theta + eps - max(theta - eps, 0.0))
    tangential = r / math.sin(theta) if theta > 1e-6 else radial
    angular = radius_m / max(range_m, 1e-6)
    return 2.0 * angular * math.sqrt(max(tangential * radial * abs(math.cos(theta)), 0.0))


def locate(camera: FisheyeCamera, u: float, v: float, *, diameter_px: float, clipped: bool,
           height_m: float | None, height_sd_m: float, config: LocateConfig | None = None) -> Located | None:
    """The beacon at pixel ``(u, v)``; None when the ray gives no usable range.

    ``height_m`` is the beacon's height above the camera (None: unknown, range from the apparent
    size, coarse) and ``height_sd_m`` its standard deviation.
    """
    cfg = config or LocateConfig()
    d = ray(camera, u, v)
    elevation = math.asin(max(-1.0, min(1.0, -float(d[2]))))
    if elevation < _MIN_ELEVATION_RAD:
        return None
    flags = 0
    unit_range_diam = expected_diameter_px(camera, u, v, 1.0, cfg.beacon_radius_m)
    if height_m is not None and height_m > 0:
        flags |= FLAG_RANGE_FROM_HEIGHT
        h, h_sd = float(height_m), float(height_sd_m)
    else:
        if diameter_px <= 0:
            return None
        rng = unit_range_diam / diameter_px
        h, h_sd = rng * -float(d[2]), cfg.size_range_sd * rng * -float(d[2])
    pos = d * (h / -d[2])
    range_m = float(np.linalg.norm(pos))
    expected = unit_range_diam / range_m
    ratio = diameter_px / expected if expected > 0 else 0.0
    if flags & FLAG_RANGE_FROM_HEIGHT and not (
            cfg.size_low * expected - cfg.size_slack_px <= diameter_px <= cfg.size_high * expected + cfg.size_slack_px):
        flags |= FLAG_SIZE_MISMATCH
    if elevation < _NEAR_HORIZON_RAD:
        flags |= FLAG_NEAR_HORIZON
    if clipped:
        flags |= FLAG_CLIPPED
    sd_px = cfg.pixel_sd + cfg.pixel_sd_per_px * max(diameter_px, 0.0)
    cov = _covariance(camera, u, v, h, sd_px, h_sd)
    quality = 1.0
    if not flags & FLAG_RANGE_FROM_HEIGHT:
        quality *= 0.5
    if flags & FLAG_SIZE_MISMATCH:
        quality *= 0.4
    if flags & FLAG_NEAR_HORIZON:
        quality *= 0.7
    if flags & FLAG_CLIPPED:
        quality *= 0.7
    return Located(
        position=(float(pos[0]), float(pos[1]), float(pos[2])), covariance=cov,
        direction=(float(d[0]), float(d[1]), float(d[2])), elevation_rad=elevation,
        bearing_rad=math.atan2(float(d[1]), float(d[0])), size_ratio=float(ratio), flags=flags, quality=quality,
    )


def _covariance(camera: FisheyeCamera, u: float, v: float, h: float, sd_px: float, sd_h: float) -> NDArray[np.float64]:
    """First-order covariance of the intersection for pixel and height errors (the rays of four
    neighbouring pixels, unprojected at once; the height's column is exact)."""
    step = 0.25
    rays = camera.unproject(np.array([[u + step, v], [u - step, v], [u, v + step], [u, v - step], [u, v]]),
                            frame="pad")
    points = rays * (h / -rays[:, 2:3])
    jac = np.stack([(points[0] - points[1]) / (2 * step), (points[2] - points[3]) / (2 * step),
                    rays[4] / -rays[4, 2]], axis=1)
    sigma = np.diag([sd_px**2, sd_px**2, sd_h**2])
    cov = jac @ sigma @ jac.T
    return 0.5 * (cov + cov.T) + np.eye(3) * 1e-6
