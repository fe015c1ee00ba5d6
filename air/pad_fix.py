"""Where the pad is in PX4's local frame, from the pad camera's drone fixes (pure; numpy only).

PX4's position estimate drifts (0.4-0.8 m on SIH, 1-3 m on plain GPS), so the pad's position in
the vehicle's local NED frame, taken at take-off, goes stale. The pad camera sees the drone's
beacon (PANODOCK_DRONE_FIX): the unit ray from the camera to the beacon, in the pad frame
(north-aligned like local NED). The beacon's local position at the frame's capture time (the
vehicle's own estimate then) lies on that ray drawn from the camera's local position: each fix is
two linear constraints on the camera's position ``x`` (the beacon's offset from ``x`` has no
component across the ray), and every ray from a new place of the vehicle triangulates it further.

:class:`PadFixFilter` is a three-state Kalman filter of ``x`` (north, east, down; the local frame's
error is mean-reverting: it wanders from the take-off point with correlation time ``tau_s`` and
stays within a stationary spread, ``stationary_sigma_m`` horizontally and ``stationary_sigma_down_m``
vertically, which the caller keeps at PX4's reported accuracy). It needs no range: straight above the
camera the rays fix north and east whatever the height, and a slanted ray (the vehicle beside the
pad, where a wrong height would shift the intersection most) also measures the height, from the
parallax between rays. A fix's angular error is the larger of what its covariance says (across the
ray, at the range the pad gave) and ``ray_sd_min_deg``; the vehicle's own estimate jitters by
``position_sd_m`` horizontally and by ``height_sd_m`` in height. A ray low over the horizon
measures mostly height across it, and the height PX4 reports wanders by tens of centimetres near
the ground: taken as exactly as a horizontal offset, it slid the estimate along the ray (on PX4
SITL, a descent to a spot 1 m from the camera: the correction moved 0.14 m along the ray in the
last second, and the vehicle touched down 0.30 m off the spot). Weighted by ``height_sd_m``, a
steep ray keeps its weight and a low one moves the estimate along it little.

Latency is compensated: the fix's capture time on the pad's clock is mapped through the TIMESYNC
offset to the vehicle's clock (or, before the pad has answered, the arrival time less the pad's own
latency) and matched to the vehicle's position then, interpolated in a short
:class:`PositionHistory`. Bad input:

- a fix from an unsigned or foreign sender never gets here (the link and :class:`air.pad_feed.PadFeed`
  drop and count it);
- a fix older than the feed timeout when it is used is ignored (``stale``);
- a fix outside the position history cannot be matched and is ignored (``no_history``);
- a ray too near the horizon, or pointing below the camera, is ignored (``no_range``);
- a fix whose innovation lies beyond the gate (``gate_sigma`` standard deviations of the innovation
  covariance: a jump the drift cannot make) is rejected and logged; only ``reset_after`` rejected
  fixes in a row that agree with each other (the local frame itself jumped, e.g. an estimator reset)
  start the horizontal estimate over from them, logged as a reset;
- a fix within the gate but farther from the estimate than its own noise allows is ``held`` until
  the next frame's fix agrees with it: a single frame's lamp or reflection is never taken.

:meth:`PadFixFilter.offset` says whether the estimate is valid (a fix accepted within
``valid_for_s``, an uncertainty within ``max_sigma_m`` and no run of rejected fixes: a fix that
keeps disagreeing is reported as ``disagreement_m``) and how uncertain it is.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from panodock.drone_fix_codec import DroneFix

_MIN_RAY_UP = math.sin(math.radians(3.0))
_MIN_RANGE_M = 0.3


def _across(dx: float, dy: float, dz: float) -> NDArray[np.float64]:
    """Two unit vectors across the unit ray (dx, dy, dz), as the rows of a 2 x 3 basis."""
    rx, ry, rz = (1.0, 0.0, 0.0) if abs(dx) < 0.9 else (0.0, 1.0, 0.0)
    ux, uy, uz = dy * rz - dz * ry, dz * rx - dx * rz, dx * ry - dy * rx
    n = math.sqrt(ux * ux + uy * uy + uz * uz)
    ux, uy, uz = ux / n, uy / n, uz / n
    return np.array([[ux, uy, uz], [dy * uz - dz * uy, dz * ux - dx * uz, dx * uy - dy * ux]])


@dataclass(frozen=True)
class PadFixConfig:
    feed_timeout_s: float = 0.5
    gate_sigma: float = 4.0
    tau_s: float = 60.0  # correlation time of PX4's estimate error (GPS-grade; SIH about 10 s)
    stationary_sigma_m: float = 1.0  # how far PX4's frame can be from the take-off point, 1 sigma per axis ...
    stationary_sigma_down_m: float = 0.7  # ... and vertically (PX4's reported accuracy, kept by the caller)
    valid_for_s: float = 1.0
    max_sigma_m: float = 0.15
    prior_sigma_m: float = 0.5  # the take-off pad position's horizontal error, for a filter given a prior
    prior_sigma_down_m: float = 0.5  # ... and its vertical error (PX4's height at boot)
    beacon_landed_m: float = 0.05  # beacon above the camera with the vehicle on the pad
    ray_sd_min_deg: float = 0.15  # the smallest angular error a fix is trusted to (rendered frames: p95 0.14-0.36)
    position_sd_m: float = 0.03  # the vehicle's own estimate's jitter between fixes, horizontally ...
    height_sd_m: float = 0.15  # ... and of its height, which wanders by tens of cm near the ground
    reset_after: int = 10
    reset_spread_m: float = 0.3
    reset_sigma_m: float = 0.3  # the horizontal uncertainty a reset starts from
    disagree_after: int = 3  # rejected fixes in a row that make the estimate invalid (and say by how much)
    history_hold_s: float = 0.1  # a fix this much newer than the newest position still matches it
    confirm_within_s: float = 0.15  # a fix far off the estimate waits this long for another that agrees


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
    sigma_m: float  # square root of the horizontal covariance's largest eigenvalue
    age_s: float  # since the last accepted fix (inf: none)
    reason: str
    down: float = math.nan  # the camera's local down, and its standard deviation
    sigma_down_m: float = math.inf
    disagreement_m: float = 0.0  # the latest rejected innovation while fixes keep disagreeing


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
    """Kalman filter of the pad camera's position in the local frame (see the module)."""

    def __init__(self, config: PadFixConfig | None = None, *, pad_position: tuple[float, float, float],
                 prior: bool = True) -> None:
        self.config = config or PadFixConfig()
        self.pad_position = tuple(float(v) for v in pad_position)  # the take-off point (local NED)
        self._x: NDArray[np.float64] | None = None
        self._p: NDArray[np.float64] | None = None
        self._t: float | None = None  # capture time of the state
        if prior:
            self._x = np.array(self.pad_position)
            self._p = self._prior_covariance(self.config.prior_sigma_m)
        self._last_accepted: float | None = None
        self._rejected: list[NDArray[np.float64]] = []
        self._last_rejected_m = 0.0
        self._held: tuple[float, NDArray[np.float64]] | None = None  # a far fix waiting for the next to agree
        cfg = self.config
        self._stationary = np.array([cfg.stationary_sigma_m, cfg.stationary_sigma_m, cfg.stationary_sigma_down_m]) ** 2
        self.counts = {"accepted": 0, "stale": 0, "no_history": 0, "no_range": 0, "gated": 0, "held": 0,
                       "resets": 0}
        self.events: deque[dict[str, object]] = deque(maxlen=256)

    def _prior_covariance(self, horizontal_sd: float) -> NDArray[np.float64]:
        return np.diag([horizontal_sd**2, horizontal_sd**2, self.config.prior_sigma_down_m**2])

    @property
    def has_fix(self) -> bool:
        """Whether any fix has been accepted (the estimate is more than the take-off point)."""
        return self.counts["accepted"] > 0

    # ------------------------------------------------------------------ the measurement
    def _beacon(self, vehicle: NDArray[np.float64]) -> NDArray[np.float64]:
        """The beacon's local position for the vehicle's (the beacon is ``beacon_landed_m`` above
        the camera with the vehicle on the pad: below the vehicle's reference point by less)."""
        return np.array([vehicle[0], vehicle[1], vehicle[2] - self.config.beacon_landed_m])

    def _ray_sd(self, fix: DroneFix, basis: NDArray[np.float64]) -> float:
        """The fix's angular error (radians): across the ray at the pad's own range, or the floor."""
        floor = math.radians(self.config.ray_sd_min_deg)
        pad_range = math.sqrt(sum(v * v for v in fix.position))
        if pad_range <= 0.0:
            return floor
        across = basis @ fix.covariance_matrix @ basis.T
        return max(floor, math.sqrt(max(0.0, float(np.trace(across))) / 2.0) / pad_range)

    def measure(self, rf: ReceivedFix, vehicle: NDArray[np.float64],
                x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]] | None:
        """For one fix and the vehicle's local position at its capture time, with the camera
        estimated at ``x``: the basis across the ray (2 x 3), the beacon's offset from ``x`` along
        it (the innovation: zero on the ray) and its covariance; None when the ray is unusable."""
        d = np.asarray(rf.fix.direction, dtype=float)
        norm = float(np.linalg.norm(d))
        if not math.isfinite(norm) or norm < 0.5 or -d[2] / norm < _MIN_RAY_UP:
            return None
        d = d / norm
        basis = _across(float(d[0]), float(d[1]), float(d[2]))
        offset = self._beacon(vehicle) - x
        rng = max(_MIN_RANGE_M, float(offset @ d))
        cfg = self.config
        own = np.diag([cfg.position_sd_m**2, cfg.position_sd_m**2, cfg.height_sd_m**2])  # the vehicle's estimate
        r = np.eye(2) * (self._ray_sd(rf.fix, basis) * rng) ** 2 + basis @ own @ basis.T
        return basis, basis @ offset, r

    def _implied(self, rf: ReceivedFix, vehicle: NDArray[np.float64]) -> NDArray[np.float64]:
        """The camera's horizontal position that one fix implies at the estimated height."""
        assert self._x is not None
        d = np.asarray(rf.fix.direction, dtype=float)
        b = self._beacon(vehicle)
        along = (b[2] - self._x[2]) / d[2]
        return b[:2] - along * d[:2]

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
        if self._x is None or self._p is None:
            return self._initialise(rf, vehicle, tc, now)
        measured = self.measure(rf, vehicle, self._x)
        if measured is None:
            return self._verdict(now, False, "no_range")
        basis, y, r = measured
        self._predict(tc)
        s = basis @ self._p @ basis.T + r
        m2 = float(y @ np.linalg.solve(s, y))
        innovation = float(np.linalg.norm(y))
        if m2 > cfg.gate_sigma**2:
            self._rejected.append(self._implied(rf, vehicle))
            self._last_rejected_m = innovation
            if self._should_reset():
                self._x = np.array([*np.mean(self._rejected[-cfg.reset_after:], axis=0), self._x[2]])
                self._p = np.diag([cfg.reset_sigma_m**2, cfg.reset_sigma_m**2, float(self._p[2, 2])])
                self._rejected.clear()
                self.counts["resets"] += 1
                return self._verdict(now, True, "reset", innovation_m=innovation, mahalanobis=math.sqrt(m2))
            return self._verdict(now, False, "gated", innovation_m=innovation, mahalanobis=math.sqrt(m2))
        if float(y @ np.linalg.solve(r, y)) > cfg.gate_sigma**2 and not self._confirms(rf, vehicle, r, tc):
            return self._verdict(now, False, "held", innovation_m=innovation, mahalanobis=math.sqrt(m2))
        gain = self._p @ basis.T @ np.linalg.inv(s)
        self._x = self._x + gain @ y
        i_kh = np.eye(3) - gain @ basis
        self._p = i_kh @ self._p @ i_kh.T + gain @ r @ gain.T  # Joseph form: stays symmetric, positive
        self._rejected.clear()
        return self._verdict(now, True, "accepted", innovation_m=innovation, mahalanobis=math.sqrt(m2))

    def _initialise(self, rf: ReceivedFix, vehicle: NDArray[np.float64], tc: float, now: float) -> FixVerdict:
        """No prior: the camera where the first ray meets the take-off point's height."""
        self._x = np.array(self.pad_position)
        if self.measure(rf, vehicle, self._x) is None:
            self._x = None
            return self._verdict(now, False, "no_range")
        self._x = np.array([*self._implied(rf, vehicle), self.pad_position[2]])
        basis, _, r = self.measure(rf, vehicle, self._x)
        d = np.asarray(rf.fix.direction, dtype=float) / float(np.linalg.norm(rf.fix.direction))
        along = d * (self.config.prior_sigma_down_m / -d[2])  # the height's error slides it along the ray
        self._p = basis.T @ r @ basis + np.outer(along, along) + np.eye(3) * 1e-9
        self._t = tc
        return self._verdict(now, True, "initialised", innovation_m=0.0, mahalanobis=0.0)

    def _confirms(self, rf: ReceivedFix, vehicle: NDArray[np.float64], r: NDArray[np.float64], tc: float) -> bool:
        """Whether a fix far off the estimate (beyond its own noise) agrees with the one before it: a
        correction is taken from two frames in a row, never from one (a lamp or a reflection for a
        frame moves the estimate along the rays' weak direction otherwise)."""
        implied = self._implied(rf, vehicle)
        pending, self._held = self._held, (tc, implied)
        if pending is None or tc - pending[0] > self.config.confirm_within_s:
            return False
        agree = float(np.linalg.norm(implied - pending[1])) <= self.config.gate_sigma * math.sqrt(float(r[0, 0])) * 2.0
        if agree:
            self._held = None
        return agree

    def _should_reset(self) -> bool:
        cfg = self.config
        if len(self._rejected) < cfg.reset_after:
            return False
        recent = np.array(self._rejected[-cfg.reset_after:])
        spread = float(np.max(np.linalg.norm(recent - recent.mean(axis=0), axis=1)))
        if spread <= cfg.reset_spread_m:
            return True
        del self._rejected[: len(self._rejected) - cfg.reset_after + 1]  # keep a sliding window
        return False

    def set_stationary(self, horizontal_m: float, down_m: float) -> None:
        """PX4's reported accuracy: how far its frame may wander from the take-off point."""
        self._stationary = np.array([horizontal_m, horizontal_m, down_m]) ** 2

    def _predicted(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The state and covariance carried to ``t``: the error decays towards the take-off point
        while its uncertainty grows towards the stationary spread."""
        assert self._x is not None and self._p is not None
        dt = 0.0 if self._t is None else max(0.0, t - self._t)
        if dt == 0.0:
            return self._x, self._p
        a = math.exp(-dt / self.config.tau_s)
        pad = np.asarray(self.pad_position)
        return pad + a * (self._x - pad), a * a * self._p + np.diag((1.0 - a * a) * self._stationary)

    def _predict(self, t: float) -> None:
        self._x, self._p = self._predicted(t)
        self._t = t if self._t is None else max(self._t, t)

    def _verdict(self, now: float, accepted: bool, reason: str, *, innovation_m: float = math.nan,
                 mahalanobis: float = math.nan, age_s: float | None = None) -> FixVerdict:
        key = "accepted" if accepted else reason
        if key in self.counts:
            self.counts[key] += 1
        if accepted:
            self._last_accepted = now
        if reason not in ("accepted", "held"):  # every decision but a plain update (or a held frame) is logged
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
        """The estimate at ``now``: the camera's local position, its uncertainty, whether valid."""
        cfg = self.config
        if self._x is None or self._p is None:
            return PadOffset(False, math.nan, math.nan, math.inf, math.inf, "no fix yet")
        x3, p = self._predicted(now)
        sigma = math.sqrt(float(np.max(np.linalg.eigvalsh(p[:2, :2]))))
        age = math.inf if self._last_accepted is None else max(0.0, now - self._last_accepted)
        disagreement = self._last_rejected_m if len(self._rejected) >= cfg.disagree_after else 0.0
        x = (float(x3[0]), float(x3[1]))
        extra = {"down": float(x3[2]), "sigma_down_m": math.sqrt(float(p[2, 2])), "disagreement_m": disagreement}
        if age > cfg.valid_for_s:
            reason = "no fix accepted recently" if math.isfinite(age) else "no fix yet"
            return PadOffset(False, *x, sigma, age, reason, **extra)
        if disagreement > 0.0:
            return PadOffset(False, *x, sigma, age, f"fixes disagree by {disagreement:.2f} m", **extra)
        if sigma > cfg.max_sigma_m:
            return PadOffset(False, *x, sigma, age, f"uncertain ({sigma:.2f} m)", **extra)
        return PadOffset(True, *x, sigma, age, "valid", **extra)

    def pad_position_local(self, now: float) -> tuple[float, float, float] | None:
        """The pad position (as :attr:`air.pad_feed.PadFeed.pad_position` holds it) corrected by the
        fixes horizontally, or None while the estimate is not valid."""
        off = self.offset(now)
        if not off.valid:
            return None
        return (off.north, off.east, self.pad_position[2])
