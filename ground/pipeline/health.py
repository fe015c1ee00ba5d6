"""The pad's health, judged from what the pipeline observed (pure: times are passed in).

- No camera frame for longer than the stall timeout (or none at all that long after start):
  CAMERA_STALLED, **unhealthy**.
- Detector or distance model missing: MODEL_MISSING, **unhealthy** (the pipeline still runs and
  sends what it can, so the drone sees an explicit "cannot see" rather than silence).
- Processed frame rate under its minimum, or capture-to-result latency over its maximum:
  DETECTOR_SLOW, **degraded**. Calibration asked for but invalid: CALIBRATION_MISSING, degraded.
- Before the first second of processing: **unknown**.

The air unit descends only on HEALTHY, so each of these makes it treat the feed as unknown.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from ground.broadcaster import PadHealth
from panodock.dialect import mavlink

WARMUP_S = 1.0


@dataclass(frozen=True)
class HealthLimits:
    stall_timeout_s: float = 0.5
    min_rate_hz: float = 5.0
    max_latency_s: float = 0.5


@dataclass(frozen=True)
class Observation:
    """What the health judge looks at."""

    now: float
    started_at: float
    last_frame_at: float | None  # capture time of the newest frame the camera delivered
    first_processed_at: float | None
    rate_hz: float
    latency_s: float
    detector_ok: bool = True
    distance_ok: bool = True
    calibration_ok: bool = True
    simulated: bool = False


def judge(obs: Observation, limits: HealthLimits) -> PadHealth:
    """The health and fault bits for ``obs`` (see module doc)."""
    faults = 0
    unhealthy = False
    degraded = False
    since_frame = obs.now - (obs.last_frame_at if obs.last_frame_at is not None else obs.started_at)
    if since_frame > limits.stall_timeout_s:
        faults |= mavlink.PANODOCK_PAD_FAULT_CAMERA_STALLED
        unhealthy = True
    if not (obs.detector_ok and obs.distance_ok):
        faults |= mavlink.PANODOCK_PAD_FAULT_MODEL_MISSING
        unhealthy = True
    if not obs.calibration_ok:
        faults |= mavlink.PANODOCK_PAD_FAULT_CALIBRATION_MISSING
        degraded = True
    warm = obs.first_processed_at is not None and obs.now - obs.first_processed_at >= WARMUP_S
    if warm and (obs.rate_hz < limits.min_rate_hz or obs.latency_s > limits.max_latency_s):
        faults |= mavlink.PANODOCK_PAD_FAULT_DETECTOR_SLOW
        degraded = True
    if obs.simulated:
        faults |= mavlink.PANODOCK_PAD_FAULT_SIMULATED
    if unhealthy:
        health = mavlink.PANODOCK_PAD_HEALTH_UNHEALTHY
    elif not warm:
        health = mavlink.PANODOCK_PAD_HEALTH_UNKNOWN
    elif degraded:
        health = mavlink.PANODOCK_PAD_HEALTH_DEGRADED
    else:
        health = mavlink.PANODOCK_PAD_HEALTH_HEALTHY
    return PadHealth(health=health, faults=faults, detector_rate_hz=obs.rate_hz,
                     latency_ms=int(round(obs.latency_s * 1000)))


class RateMeter:
    """Events per second over the last ``window_s`` (and the newest latency)."""

    def __init__(self, window_s: float = 1.0) -> None:
        self.window_s = window_s
        self._times: deque[float] = deque()

    def add(self, t: float) -> None:
        self._times.append(t)
        self._trim(t)

    def _trim(self, now: float) -> None:
        while self._times and now - self._times[0] > self.window_s:
            self._times.popleft()

    def rate(self, now: float) -> float:
        self._trim(now)
        return len(self._times) / self.window_s
