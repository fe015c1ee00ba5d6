"""The pad camera's drone fixes modelled from the true pose, for loops that render nothing (pure, seeded).

:class:`DroneFixModel` turns the beacon's true position relative to the pad camera (pad frame) into
the :class:`~panodock.drone_fix_codec.DroneFix` the ground unit would send, with the errors measured
on rendered frames (``panodock eval drone-fix``, docs/drone_fix.md, held-out seed): the ray off by
a Rayleigh-distributed angle (median ``ray_median_deg``), a miss now and then, a rare wrong fix
somewhere within the drift margin, and the range from the height the vehicle reports (its own
estimate, so PX4's vertical error goes into the position the pad sends, not into the ray).
Beyond ``max_range_m``, nearer than ``min_range_m`` (the vehicle on the pad hides its own beacon
from the lens) or below ``min_elevation_deg`` the pad sees nothing.

:class:`FixStream` is the pad's stream of such fixes to the air unit in a loop without sockets:
captured at the camera rate, received ``latency_ms`` later, the capture time known on the
vehicle's clock (as TIMESYNC maps it).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from air.pad_fix import ReceivedFix
from panodock.drone_fix_codec import FLAG_RANGE_FROM_HEIGHT, FLAG_SEARCH_PREDICTED, FLAG_SIMULATED, DroneFix


@dataclass(frozen=True)
class DroneFixModel:
    ray_median_deg: float = 0.08  # rendered frames, 1-5 m, all conditions: 0.04-0.12
    miss_rate: float = 0.04  # 1 - recall (0.875-1.0 by height and light)
    wrong_rate: float = 0.003  # 8 wrong fixes in 2,829 frames
    drift_m: float = 3.0
    min_elevation_deg: float = 10.0
    max_range_m: float = 12.0
    min_range_m: float = 0.3
    latency_ms: int = 30
    height_sd_m: float = 0.15

    def fix(self, beacon: tuple[float, float, float], reported_height_m: float, *, time_boot_ms: int,
            frame_seq: int, pad_id: int, rng: np.random.Generator) -> DroneFix | None:
        """The fix of a frame showing the beacon at ``beacon`` (pad frame, from the camera, metres)
        when the vehicle reports its beacon ``reported_height_m`` above the camera; None if unseen."""
        p = np.asarray(beacon, dtype=float)
        rng_m = float(np.linalg.norm(p))
        if rng_m < self.min_range_m or rng_m > self.max_range_m or -p[2] / rng_m < math.sin(math.radians(self.min_elevation_deg)):
            return None
        if rng.random() < self.miss_rate:
            return None
        if rng.random() < self.wrong_rate:
            a = rng.uniform(-math.pi, math.pi)
            r = self.drift_m * math.sqrt(rng.random())
            p = p + np.array([r * math.cos(a), r * math.sin(a), 0.0])
        d = p / np.linalg.norm(p)
        d = _tilt(d, math.radians(self.ray_median_deg) / math.sqrt(2 * math.log(2)), rng)
        h = max(float(reported_height_m), 0.05)
        pos = d * (h / max(-d[2], 1e-3))
        slope = math.hypot(d[0], d[1]) / max(-d[2], 1e-3)
        radial = np.array([d[0], d[1], 0.0]) / max(math.hypot(d[0], d[1]), 1e-9)
        along = radial * slope + np.array([0.0, 0.0, -1.0])
        cov = np.outer(along, along) * self.height_sd_m**2 + np.eye(3) * (h * math.radians(self.ray_median_deg)) ** 2
        return DroneFix(
            time_boot_ms=int(time_boot_ms), frame_seq=int(frame_seq) & 0xFFFF, latency_ms=self.latency_ms,
            pad_id=pad_id, position=(float(pos[0]), float(pos[1]), float(pos[2])),
            covariance=tuple(tuple(float(x) for x in row) for row in cov),
            direction=(float(d[0]), float(d[1]), float(d[2])), quality=0.9,
            flags=FLAG_RANGE_FROM_HEIGHT | FLAG_SEARCH_PREDICTED | FLAG_SIMULATED, size_ratio=1.0)


def _tilt(d: np.ndarray, sigma_rad: float, rng: np.random.Generator) -> np.ndarray:
    """``d`` turned by a Rayleigh(``sigma_rad``) angle in a uniformly drawn direction."""
    dx, dy, dz = float(d[0]), float(d[1]), float(d[2])
    rx, ry, rz = (0.0, 0.0, 1.0) if abs(dz) < 0.9 else (1.0, 0.0, 0.0)
    ux, uy, uz = dy * rz - dz * ry, dz * rx - dx * rz, dx * ry - dy * rx
    n = math.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = ux / n, uy / n, uz / n
    vx, vy, vz = dy * uz - dz * uy, dz * ux - dx * uz, dx * uy - dy * ux
    angle = sigma_rad * math.sqrt(-2.0 * math.log(max(1e-12, 1.0 - rng.random())))
    phi = rng.uniform(-math.pi, math.pi)
    c, s, cp, sp = math.cos(angle), math.sin(angle), math.cos(phi), math.sin(phi)
    out = np.array([c * dx + s * (cp * ux + sp * vx), c * dy + s * (cp * uy + sp * vy), c * dz + s * (cp * uz + sp * vz)])
    return out / math.sqrt(float(out @ out))


class FixStream:
    """Modelled fixes of the beacon ``beacon_up_m`` above the vehicle's reference point (where it
    stands on the pad), queued for the pad's latency."""

    def __init__(self, model: DroneFixModel, *, seed: int, pad: tuple[float, float, float], pad_id: int = 1,
                 beacon_up_m: float = 0.05) -> None:
        self.model, self.pad, self.pad_id, self.beacon_up_m = model, pad, pad_id, beacon_up_m
        self._rng = np.random.default_rng(seed)
        self._queue: deque[ReceivedFix] = deque()
        self._seq = 0
        self.captured = 0

    def capture(self, t: float, true_position: tuple[float, float, float],
                estimated_position: tuple[float, float, float]) -> None:
        """One camera frame at ``t``: the vehicle truly at ``true_position`` (the pad's frame with the
        camera at ``pad``), reporting ``estimated_position`` (its height goes into the fix's range)."""
        pad, up = self.pad, self.beacon_up_m
        beacon = (true_position[0] - pad[0], true_position[1] - pad[1], true_position[2] - pad[2] - up)
        fix = self.model.fix(beacon, pad[2] - estimated_position[2] + up, time_boot_ms=int(t * 1000),
                             frame_seq=self._seq, pad_id=self.pad_id, rng=self._rng)
        self._seq += 1
        if fix is not None:
            self.captured += 1
            self._queue.append(ReceivedFix(fix, t + self.model.latency_ms / 1000.0, t))

    def take(self, now: float) -> list[ReceivedFix]:
        """The fixes received by ``now``, oldest first."""
        out = []
        while self._queue and self._queue[0].received_at <= now + 1e-9:
            out.append(self._queue.popleft())
        return out


class DroneFixSender:
    """The simulated pad's camera fixes of a vehicle whose true position (pad frame, metres) the
    harness knows (the simulated PX4's, or SIH's on a real PX4): one per frame, the range from the
    height the vehicle last reported (PANODOCK_LANDING_STATE), as the ground unit does."""

    def __init__(self, model: DroneFixModel, truth, *, seed: int, pad_id: int = 1, beacon_up_m: float = 0.05) -> None:
        self.model, self.truth, self.pad_id, self.beacon_up_m = model, truth, pad_id, beacon_up_m
        self._rng = np.random.default_rng(seed ^ 0x5F1C)
        self._seq = 0

    def frame(self, boot_ms: int, reported_down_m: float | None) -> DroneFix | None:
        """The fix of the frame taken now (``boot_ms`` on the pad's clock), or None (nothing seen,
        no truth yet, or no height reported yet)."""
        position = self.truth()
        if position is None or reported_down_m is None:
            return None
        up = self.beacon_up_m
        beacon = (position[0], position[1], position[2] - up)
        fix = self.model.fix(beacon, up - reported_down_m, time_boot_ms=boot_ms, frame_seq=self._seq,
                             pad_id=self.pad_id, rng=self._rng)
        self._seq += 1
        return fix
