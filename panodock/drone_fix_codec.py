"""PANODOCK_DRONE_FIX encoding and decoding (pure: no sockets, no clock reads).

A :class:`DroneFix` is what the pad camera learnt about the drone in one frame: the beacon's
position relative to the camera in the pad frame (north, east, down, metres), its 3x3 covariance,
the unit direction of the ray from the camera (so that the air unit can intersect it with its own
height), the frame's capture time on the pad's clock, and how far to trust it. On the wire the
position travels in centimetres, the direction in 1e-4 and the covariance as three standard
deviations in millimetres with three correlation coefficients in hundredths; :func:`decode_fix`
refuses a message whose numbers cannot be a fix (a direction that is not a unit vector, an unknown
or zero standard deviation), so that a receiver counts it as malformed instead of using it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from panodock.dialect import mavlink

FLAG_RANGE_FROM_HEIGHT = mavlink.PANODOCK_DRONE_FIX_FLAGS_RANGE_FROM_HEIGHT
FLAG_SIZE_MISMATCH = mavlink.PANODOCK_DRONE_FIX_FLAGS_SIZE_MISMATCH
FLAG_NEAR_HORIZON = mavlink.PANODOCK_DRONE_FIX_FLAGS_NEAR_HORIZON
FLAG_CLIPPED = mavlink.PANODOCK_DRONE_FIX_FLAGS_CLIPPED
FLAG_SEARCH_PREDICTED = mavlink.PANODOCK_DRONE_FIX_FLAGS_SEARCH_PREDICTED
FLAG_SIMULATED = mavlink.PANODOCK_DRONE_FIX_FLAGS_SIMULATED

_INT16 = 32767
_SD_UNKNOWN = 0xFFFF
_DIR_SCALE = 10000.0
_DIR_TOLERANCE = 0.01  # quantisation leaves |dir| within 1e-3 of 1; more is not a unit vector


@dataclass(frozen=True)
class DroneFix:
    """The drone seen in one pad frame (pad frame: north, east, down from the camera, metres)."""

    time_boot_ms: int
    frame_seq: int
    latency_ms: int
    pad_id: int
    position: tuple[float, float, float]
    covariance: tuple[tuple[float, float, float], ...]  # 3x3, m^2
    direction: tuple[float, float, float]  # unit vector, camera to beacon
    quality: float  # 0..1
    flags: int
    size_ratio: float  # apparent beacon size / expected; 0 = not measured

    @property
    def covariance_matrix(self) -> np.ndarray:
        return np.array(self.covariance, dtype=float)

    @property
    def elevation_rad(self) -> float:
        """Angle of the ray above the horizontal plane of the camera."""
        return math.asin(max(-1.0, min(1.0, -self.direction[2])))

    @property
    def bearing_rad(self) -> float:
        """Pad-frame bearing ``atan2(east, north)`` of the ray."""
        return math.atan2(self.direction[1], self.direction[0])


def _clamp_int(value: float, lo: int, hi: int) -> int:
    if not math.isfinite(value):
        return hi
    return int(max(lo, min(hi, round(value))))


def encode_fix(fix: DroneFix) -> mavlink.MAVLink_panodock_drone_fix_message:
    """The message of ``fix``. Positions saturate at +-327.67 m; unknown standard deviations
    (not finite) travel as 65535."""
    cov = fix.covariance_matrix
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    n, e, d = fix.position
    dn, de, dd = fix.direction
    return mavlink.MAVLink_panodock_drone_fix_message(
        time_boot_ms=int(fix.time_boot_ms) & 0xFFFFFFFF,
        north_cm=_clamp_int(n * 100.0, -_INT16, _INT16),
        east_cm=_clamp_int(e * 100.0, -_INT16, _INT16),
        down_cm=_clamp_int(d * 100.0, -_INT16, _INT16),
        dir_north=_clamp_int(dn * _DIR_SCALE, -_INT16, _INT16),
        dir_east=_clamp_int(de * _DIR_SCALE, -_INT16, _INT16),
        dir_down=_clamp_int(dd * _DIR_SCALE, -_INT16, _INT16),
        sd_north_mm=_clamp_int(sd[0] * 1000.0, 1, _SD_UNKNOWN),
        sd_east_mm=_clamp_int(sd[1] * 1000.0, 1, _SD_UNKNOWN),
        sd_down_mm=_clamp_int(sd[2] * 1000.0, 1, _SD_UNKNOWN),
        latency_ms=_clamp_int(fix.latency_ms, 0, 0xFFFF),
        frame_seq=int(fix.frame_seq) & 0xFFFF,
        corr_ne=_clamp_int(corr[0, 1] * 100.0, -100, 100),
        corr_nd=_clamp_int(corr[0, 2] * 100.0, -100, 100),
        corr_ed=_clamp_int(corr[1, 2] * 100.0, -100, 100),
        pad_id=int(fix.pad_id) & 0xFF,
        quality=_clamp_int(fix.quality * 100.0, 0, 100),
        flags=int(fix.flags) & 0xFF,
        size_ratio=_clamp_int(fix.size_ratio * 100.0, 0, 255),
    )


def decode_fix(msg) -> DroneFix:
    """The fix a PANODOCK_DRONE_FIX message carries; ValueError if it cannot be one."""
    direction = np.array([msg.dir_north, msg.dir_east, msg.dir_down], dtype=float) / _DIR_SCALE
    norm = float(np.linalg.norm(direction))
    if abs(norm - 1.0) > _DIR_TOLERANCE:
        raise ValueError(f"drone fix direction is not a unit vector (norm {norm:.4f})")
    sds = (msg.sd_north_mm, msg.sd_east_mm, msg.sd_down_mm)
    if any(s in (0, _SD_UNKNOWN) for s in sds):
        raise ValueError(f"drone fix covariance unknown or zero (sd {sds} mm)")
    corr = np.array([[100, msg.corr_ne, msg.corr_nd], [msg.corr_ne, 100, msg.corr_ed],
                     [msg.corr_nd, msg.corr_ed, 100]], dtype=float) / 100.0
    if np.any(np.abs(corr) > 1.0):
        raise ValueError("drone fix correlation outside -1..1")
    sd = np.array(sds, dtype=float) / 1000.0
    cov = corr * np.outer(sd, sd)
    direction = direction / norm
    return DroneFix(
        time_boot_ms=int(msg.time_boot_ms), frame_seq=int(msg.frame_seq), latency_ms=int(msg.latency_ms),
        pad_id=int(msg.pad_id),
        position=(msg.north_cm / 100.0, msg.east_cm / 100.0, msg.down_cm / 100.0),
        covariance=tuple(tuple(float(v) for v in row) for row in cov),
        direction=(float(direction[0]), float(direction[1]), float(direction[2])),
        quality=msg.quality / 100.0, flags=int(msg.flags), size_ratio=msg.size_ratio / 100.0,
    )
