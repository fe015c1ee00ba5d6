"""Where the pad is in PX4's local frame, from the pad camera's drone fixes (pure; numpy only).

PX4's position estimate drifts (0.4-0.8 m on SIH, 1-3 m on plain GPS), so the pad's position in
the vehicle's local NED frame, taken at take-off, goes stale. The pad camera sees the drone's
beacon (PANODOCK_DRONE_FIX): the ray from the camera to the beacon, in the pad frame (north-aligned
like local NED). Intersected with the vehicle's own height above the pad at the frame's capture
time, it gives the vehicle's position relative to the pad camera; the vehicle's local position at
that same time, minus it, is one measurement of the camera's position in the local frame.

:class:`PadFixFilter` is a two-state Kalman filter of that position (north, east; the local frame's
drift is a random walk of ``drift_rate`` m/sqrt(s)). Latency is compensated: the fix's capture time
on the pad's clock is mapped through the TIMESYNC offset to the vehicle's clock (or, before the pad
has answered, the arrival time less the pad's own latency) and matched to the vehicle's position
then, interpolated in a short :class:`PositionHistory`. Bad input:

- a fix from an unsigned or foreign sender never gets here (the link and :class:`air.pad_feed.PadFeed`
  drop and count it);
- a fix older than the feed timeout when it is used is ignored (``stale``);
- a fix outside the position history cannot be matched and is ignored (``no_history``);
- a fix whose innovation lies beyond the gate (``gate_sigma`` standard deviations of the innovation
  covariance: a jump the drift cannot make) is rejected and logged; only ``reset_after`` rejected
  fixes in a row that agree with each other (the local frame itself jumped, e.g. an estimator reset)
  start the filter over from them, logged as a reset.

:meth:`PadFixFilter.offset` says whether the estimate is valid (a fix accepted within
``valid_for_s`` and an uncertainty within ``max_sigma_m``) and how uncertain it is.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from panodock.drone_fix_codec import DroneFix

_MIN_RAY_UP = math.sin(math.radians(3.0))


@dataclass(frozen=True)
class PadFixConfig:
    feed_timeout_s: float = 0.5
    gate_sigma: float = 4.0
    drift_rate: float = 0.05  # m / sqrt(s): how fast the local frame wanders from the pad
    valid_for_s: float = 1.0
    max_sigma_m: float = 0.15
    prior_sigma_m: float = 3.0  # the take-off pad position's error, for a filter given a prior
    beacon_landed_m: float = 0.05  # beacon above the camera with the vehicle on the pad
    own_height: bool = True  # intersect the ray with the vehicle's own height (else the pad's)
    height_sd_m: float = 0.1  # the vehicle's own height error above the pad
    reset_after: int = 10
    reset_spread_m: float = 0.3
    history_hold_s: float = 0.1  # a fix this much newer than the newest position still matches it


@dataclass(frozen=True)
class ReceivedFix:
    """A fix as the pad feed received it: ``received_at`` on the vehicle's clock and the frame's
    capture time mapped to that clock (``capture_at``; None before TIMESYNC has an offset)."""

    fix: DroneFix
    received_at: float
    capture_at: float | None

    def capture_time(self) -> float:
        """The capture time on the vehicle's clock: mapped, or the arrival less the pad's latency."""
        if self.capture_at is not None:
            return self.capture_at
        return self.received_at - self.fix.latency_ms / 1000.0


@dataclass(frozen=True)
class FixVerdict:
    accepted: bool
    reason: str  # "accepted", "initialised", "reset", "stale", "no_history", "no_range", "gated"
    innovation_m: float = math.nan
    mahalanobis: float = math.nan


@dataclass(frozen=True)
class PadOffset:
    """The pad camera's horizontal position in the local frame, and how far to trust it."""

    valid: bool
    north: float
    east: float
    sigma_m: float  # square root of the covariance's largest eigenvalue
    age_s: float  # since the last accepted fix (inf: none)
    reason: str


class PositionHistory:
    """The vehicle's local NED positions over the last ``span_s`` seconds, for latency compensation."""

    def __init__(self, span_s: float = 2.0) -> None:
        self.span_s = span_s
        self._samples: deque[tuple[float, NDArray[np.float64]]] = deque()

    def add(self, t: float, position: tuple[float, float, float]) -> None:
        if self._samples and t <= self._samples[-1][0]:
            return  # not newer: keep the history ordered
        self._samples.append((t, np.asarray(position, dtype=float)))
        while self._samples and t - self._samples[0][0] > self.span_s:
            self._samples.popleft()

    def at(self, t: float, *, hold_s: float = 0.1) -> NDArray[np.float64] | None:
        """The position at ``t`` (linear between samples); None outside the history."""
        s = self._samples
        if not s or t < s[0][0]:
            return None
        if t >= s[-1][0]:
            return s[-1][1].copy() if t - s[-1][0] <= hold_s else None
        times = [x[0] for x in s]
        k = int(np.searchsorted(times, t, side="right"))
        (t0, p0), (t1, p1) = s[k - 1], s[k]
        w = (t - t0) / (t1 - t0) if t1 > t0 else 0.0
        return p0 + w * (p1 - p0)


class PadFixFilter:
    """Kalman filter of the pad camera's horizontal position in the local frame (see the module)."""

    def __init__(self, config: PadFixConfig | None = None, *, pad_position: tuple[float, float, float],
                 prior: bool = True) -> None:
        self.config = config or PadFixConfig()
        self.pad_position = tuple(float(v) for v in pad_position)  # the take-off point (local NED)
        self._x: NDArray[np.float64] | None = None
        self._p: NDArray[np.float64] | None = None
        self._t: float | None = None  # capture time of the state
        if prior:
            self._x = np.array(self.pad_position[:2])
            self._p = np.eye(2) * self.config.prior_sigma_m**2
        self._last_accepted: float | None = None
        self._rejected: list[NDArray[np.float64]] = []
        self.counts = {"accepted": 0, "stale": 0, "no_history": 0, "no_range": 0, "gated": 0, "resets": 0}
        self.events: deque[dict[str, object]] = deque(maxlen=256)

    # ------------------------------------------------------------------ the measurement
    def measure(self, rf: ReceivedFix, vehicle: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        """The camera's horizontal position implied by one fix and the vehicle's local position at its
        capture time, and its covariance; None when the ray gives no usable range."""
        cfg = self.config
        fix = rf.fix
        d = np.asarray(fix.direction, dtype=float)
        cov = fix.covariance_matrix[:2, :2]
        if cfg.own_height:
            if -d[2] < _MIN_RAY_UP:
                return None
            height = (self.pad_position[2] - float(vehicle[2])) + cfg.beacon_landed_m
            if height <= 0.0:
                return None
            rel = d[:2] * (height / -d[2])
            slope = math.hypot(d[0], d[1]) / -d[2]  # horizontal metres per metre of height
            radial = d[:2] / max(math.hypot(d[0], d[1]), 1e-9)
            cov = cov + np.outer(radial, radial) * (slope * cfg.height_sd_m) ** 2
        else:
            rel = np.asarray(fix.position[:2], dtype=float)
        return vehicle[:2] - rel, cov

    # ------------------------------------------------------------------ updates
    def update(self, rf: ReceivedFix, history: PositionHistory, now: float) -> FixVerdict:
        """Use one received fix at ``now`` (the vehicle's clock)."""
        cfg = self.config
        tc = rf.capture_time()
        age = now - tc
        if age > cfg.feed_timeout_s:
            return self._verdict(now, False, "stale", age_s=age)
        vehicle = history.at(tc, hold_s=cfg.history_hold_s)
        if vehicle is None:
            return self._verdict(now, False, "no_history")
        measured = self.measure(rf, vehicle)
        if measured is None:
            return self._verdict(now, False, "no_range")
        z, r = measured
        if self._x is None or self._p is None:
            self._set(z, r, tc)
            return self._verdict(now, True, "initialised", innovation_m=0.0, mahalanobis=0.0)
        self._predict(tc)
        y = z - self._x
        s = self._p + r
        m2 = float(y @ np.linalg.solve(s, y))
        if m2 > cfg.gate_sigma**2:
            self._rejected.append(z)
            if self._should_reset(r):
                mean = np.mean(self._rejected, axis=0)
                self._set(mean, r, tc)
                self.counts["resets"] += 1
                return self._verdict(now, True, "reset", innovation_m=float(np.linalg.norm(y)),
                                     mahalanobis=math.sqrt(m2))
            return self._verdict(now, False, "gated", innovation_m=float(np.linalg.norm(y)), mahalanobis=math.sqrt(m2))
        gain = self._p @ np.linalg.inv(s)
        self._x = self._x + gain @ y
        self._p = (np.eye(2) - gain) @ self._p
        self._p = 0.5 * (self._p + self._p.T)
        self._rejected.clear()
        self._last_accepted = now
        return self._verdict(now, True, "accepted", innovation_m=float(np.linalg.norm(y)), mahalanobis=math.sqrt(m2))

    def _should_reset(self, r: NDArray[np.float64]) -> bool:
        cfg = self.config
        if len(self._rejected) < cfg.reset_after:
            return False
        recent = np.array(self._rejected[-cfg.reset_after:])
        spread = float(np.max(np.linalg.norm(recent - recent.mean(axis=0), axis=1)))
        if spread <= cfg.reset_spread_m:
            return True
        del self._rejected[: len(self._rejected) - cfg.reset_after + 1]  # keep a sliding window
        return False

    def _set(self, x: NDArray[np.float64], p: NDArray[np.float64], t: float) -> None:
        self._x, self._p, self._t = np.array(x, dtype=float), np.array(p, dtype=float), t
        self._rejected.clear()
        self._last_accepted = None  # set by the verdict below

    def _predict(self, t: float) -> None:
        assert self._p is not None
        dt = 0.0 if self._t is None else max(0.0, t - self._t)
        self._p = self._p + np.eye(2) * self.config.drift_rate**2 * dt
        self._t = t if self._t is None else max(self._t, t)

    def _verdict(self, now: float, accepted: bool, reason: str, *, innovation_m: float = math.nan,
                 mahalanobis: float = math.nan, age_s: float | None = None) -> FixVerdict:
        key = "accepted" if accepted else reason
        if key in self.counts:
            self.counts[key] += 1
        if accepted:
            self._last_accepted = now
        if reason not in ("accepted",):  # every decision but a plain update is logged
            event: dict[str, object] = {"t": now, "event": "pad_fix", "decision": reason}
            if math.isfinite(innovation_m):
                event["innovation_m"] = round(innovation_m, 3)
            if math.isfinite(mahalanobis):
                event["sigmas"] = round(mahalanobis, 2)
            if age_s is not None:
                event["age_s"] = round(age_s, 3)
            self.events.append(event)
        return FixVerdict(accepted, reason, innovation_m, mahalanobis)

    # ------------------------------------------------------------------ the estimate
    def offset(self, now: float) -> PadOffset:
        """The estimate at ``now``: the camera's local north/east, its uncertainty, whether valid."""
        cfg = self.config
        if self._x is None or self._p is None:
            return PadOffset(False, math.nan, math.nan, math.inf, math.inf, "no fix yet")
        dt = 0.0 if self._t is None else max(0.0, now - self._t)
        p = self._p + np.eye(2) * cfg.drift_rate**2 * dt
        sigma = math.sqrt(float(np.max(np.linalg.eigvalsh(p))))
        age = math.inf if self._last_accepted is None else max(0.0, now - self._last_accepted)
        x = (float(self._x[0]), float(self._x[1]))
        if age > cfg.valid_for_s:
            return PadOffset(False, *x, sigma, age, "no fix accepted recently" if math.isfinite(age) else "no fix yet")
        if sigma > cfg.max_sigma_m:
            return PadOffset(False, *x, sigma, age, f"uncertain ({sigma:.2f} m)")
        return PadOffset(True, *x, sigma, age, "valid")

    def pad_position_local(self, now: float) -> tuple[float, float, float] | None:
        """The pad position (as :attr:`air.pad_feed.PadFeed.pad_position` holds it) corrected by the
        fixes, or None while the estimate is not valid."""
        off = self.offset(now)
        if not off.valid:
            return None
        return (off.north, off.east, self.pad_position[2])
