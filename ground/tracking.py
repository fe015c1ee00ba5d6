"""Multi-person tracking in the pad frame: constant-velocity Kalman filters and optimal assignment.

Each track's state is ``(north, east, v_north, v_east)`` with white-noise acceleration. Every
processed frame, tracks are predicted to the frame's time, detections are assigned to them one to
one by :func:`scipy.optimize.linear_sum_assignment` on the distance from the predicted position
(pairs farther apart than the gate are never matched), matched tracks are updated, and every
unmatched detection starts a new track. A track that is not matched keeps coasting and is still
reported until ``hold_s`` after its last detection (a person missed for a few frames is still
there), then it is dropped. Track ids are 1..255 (they travel in one byte), reused in turn.

Pure: no clock reads; the caller passes each frame's capture time.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

MAX_TRACK_ID = 255
_INFEASIBLE = 1e9


@dataclass(frozen=True)
class Measurement:
    """One localized detection: pad-frame position (m) and the detector's confidence."""

    north: float
    east: float
    confidence: float = 1.0


@dataclass(frozen=True)
class TrackedPerson:
    """A track as reported for one frame."""

    track_id: int
    north: float
    east: float
    v_north: float
    v_east: float
    confidence: float
    last_seen: float
    detected: bool  # matched in this frame (False: held since ``last_seen``)
    hits: int

    @property
    def distance(self) -> float:
        return math.hypot(self.north, self.east)


@dataclass(frozen=True)
class TrackerConfig:
    """``hold_s``: report a track this long after its last detection. ``gate_m``: farthest match."""

    hold_s: float = 1.0
    gate_m: float = 1.5
    accel_std: float = 2.0  # m/s^2, white-noise acceleration
    meas_std_m: float = 0.15  # position noise of a detection near the camera
    meas_std_per_m: float = 0.06  # ... growing with distance
    init_speed_std: float = 1.5  # m/s, velocity uncertainty of a new track

    def __post_init__(self) -> None:
        if not (self.hold_s >= 0 and self.gate_m > 0 and self.accel_std >= 0 and self.meas_std_m > 0
                and self.meas_std_per_m >= 0 and self.init_speed_std > 0):
            raise ValueError(f"tracker settings out of range: {self}")


class _Track:
    __slots__ = ("track_id", "x", "p", "t", "last_seen", "confidence", "hits")

    def __init__(self, track_id: int, m: Measurement, t: float, cfg: TrackerConfig) -> None:
        r = _meas_std(m, cfg)
        self.track_id = track_id
        self.x = np.array([m.north, m.east, 0.0, 0.0])
        self.p = np.diag([r * r, r * r, cfg.init_speed_std**2, cfg.init_speed_std**2])
        self.t = t
        self.last_seen = t
        self.confidence = m.confidence
        self.hits = 1

    def predict(self, t: float, cfg: TrackerConfig) -> None:
        dt = t - self.t
        if dt <= 0:
            return
        f = np.eye(4)
        f[0, 2] = f[1, 3] = dt
        q1 = cfg.accel_std**2 * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
        q = np.zeros((4, 4))
        q[np.ix_([0, 2], [0, 2])] = q1
        q[np.ix_([1, 3], [1, 3])] = q1
        self.x = f @ self.x
        self.p = f @ self.p @ f.T + q
        self.t = t

    def update(self, m: Measurement, cfg: TrackerConfig) -> None:
        r = _meas_std(m, cfg) ** 2
        h = np.zeros((2, 4))
        h[0, 0] = h[1, 1] = 1.0
        s = h @ self.p @ h.T + r * np.eye(2)
        k = self.p @ h.T @ np.linalg.inv(s)
        self.x = self.x + k @ (np.array([m.north, m.east]) - h @ self.x)
        self.p = (np.eye(4) - k @ h) @ self.p
        self.last_seen = self.t
        self.confidence = m.confidence
        self.hits += 1


def _meas_std(m: Measurement, cfg: TrackerConfig) -> float:
    return cfg.meas_std_m + cfg.meas_std_per_m * math.hypot(m.north, m.east)


def assign(cost: NDArray[np.float64], gate: float) -> list[tuple[int, int]]:
    """Optimal one-to-one pairs ``(row, col)`` of ``cost``, leaving out pairs costlier than ``gate``."""
    if cost.size == 0:
        return []
    masked = np.where(cost <= gate, cost, _INFEASIBLE)
    rows, cols = linear_sum_assignment(masked)
    return [(int(r), int(c)) for r, c in zip(rows, cols) if masked[r, c] < _INFEASIBLE]


class PersonTracker:
    """Tracks people in the pad frame from one frame's measurements to the next (see module doc)."""

    def __init__(self, config: TrackerConfig | None = None) -> None:
        self.config = config or TrackerConfig()
        self._tracks: list[_Track] = []
        self._last_id = 0
        self._t: float | None = None

    @property
    def active_ids(self) -> tuple[int, ...]:
        return tuple(sorted(tr.track_id for tr in self._tracks))

    def reset(self) -> None:
        self._tracks.clear()
        self._t = None

    def _next_id(self) -> int | None:
        used = {tr.track_id for tr in self._tracks}
        for step in range(1, MAX_TRACK_ID + 1):
            candidate = (self._last_id + step - 1) % MAX_TRACK_ID + 1
            if candidate not in used:
                self._last_id = candidate
                return candidate
        return None

    def update(self, t: float, measurements: Sequence[Measurement]) -> tuple[TrackedPerson, ...]:
        """Advance to frame time ``t`` with its measurements; the people to report, by track id."""
        if not math.isfinite(t):
            raise ValueError(f"frame time must be finite, got {t}")
        if self._t is not None and t < self._t:
            raise ValueError(f"frame times must not go backwards ({t} after {self._t})")
        for m in measurements:
            if not (math.isfinite(m.north) and math.isfinite(m.east)):
                raise ValueError(f"measurement position must be finite, got {m}")
        self._t = t
        cfg = self.config
        for tr in self._tracks:
            tr.predict(t, cfg)
        cost = np.array([[math.hypot(tr.x[0] - m.north, tr.x[1] - m.east) for m in measurements]
                         for tr in self._tracks]).reshape(len(self._tracks), len(measurements))
        pairs = assign(cost, cfg.gate_m)
        matched_tracks = set()
        matched_meas = set()
        for ti, mi in pairs:
            self._tracks[ti].update(measurements[mi], cfg)
            matched_tracks.add(id(self._tracks[ti]))
            matched_meas.add(mi)
        self._tracks = [tr for tr in self._tracks if t - tr.last_seen <= cfg.hold_s]
        untracked: list[TrackedPerson] = []
        for mi, m in enumerate(measurements):
            if mi in matched_meas:
                continue
            new_id = self._next_id()
            if new_id is None:  # all 255 ids in use: report it, untracked
                untracked.append(TrackedPerson(0, m.north, m.east, 0.0, 0.0, m.confidence, t, True, 1))
                continue
            tr = _Track(new_id, m, t, cfg)
            self._tracks.append(tr)
            matched_tracks.add(id(tr))
        out = [TrackedPerson(tr.track_id, float(tr.x[0]), float(tr.x[1]), float(tr.x[2]), float(tr.x[3]),
                             tr.confidence, tr.last_seen, id(tr) in matched_tracks, tr.hits)
               for tr in self._tracks]
        return tuple(sorted(out, key=lambda p: p.track_id)) + tuple(untracked)
