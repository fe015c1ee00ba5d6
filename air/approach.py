"""Where the people the pad tracks are heading (pure): per-track velocity and closest approach.

The descent to an emergency spot takes a second or two; a person walking at 1.5 m/s covers 2-3 m in
that time, so a watch that only looks at where people are now reacts too late for someone heading
for the spot. :class:`MotionEstimator` fits each tracked person's velocity by least squares over
the last ``window_s`` of positions (per-frame position noise averages out; a single noisy step does
not make a walker), and :func:`closest_approach` says how near that straight path comes to a point
within a horizon.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable

from air.mission_types import Person


class MotionEstimator:
    """Velocity of each tracked person (``track_id`` > 0) from their recent positions."""

    def __init__(self, *, window_s: float = 1.0, min_span_s: float = 0.4, min_samples: int = 5,
                 max_speed: float = 3.0) -> None:
        self.window_s = window_s
        self.min_span_s = min_span_s  # shorter histories give no velocity
        self.min_samples = min_samples
        self.max_speed = max_speed  # faster estimates are clipped to this (noise, not people)
        self._tracks: dict[int, deque[tuple[float, float, float]]] = {}

    def update(self, t: float, persons: Iterable[Person]) -> None:
        """The persons seen at ``t`` (call once per known feed snapshot)."""
        seen = set()
        for p in persons:
            if p.track_id <= 0:
                continue
            seen.add(p.track_id)
            history = self._tracks.setdefault(p.track_id, deque())
            if history and history[-1][0] == t:
                continue  # the same snapshot again
            history.append((t, p.north, p.east))
        for track_id in list(self._tracks):
            history = self._tracks[track_id]
            while history and t - history[0][0] > self.window_s:
                history.popleft()
            if not history or (track_id not in seen and t - history[-1][0] > self.window_s):
                del self._tracks[track_id]

    def clear(self) -> None:
        self._tracks.clear()

    def velocity(self, track_id: int) -> tuple[float, float] | None:
        """(north, east) m/s by least squares over the window, or None without enough history."""
        history = self._tracks.get(track_id)
        if history is None or len(history) < self.min_samples or history[-1][0] - history[0][0] < self.min_span_s:
            return None
        n = len(history)
        mean_t = sum(h[0] for h in history) / n
        mean_n = sum(h[1] for h in history) / n
        mean_e = sum(h[2] for h in history) / n
        var_t = sum((h[0] - mean_t) ** 2 for h in history)
        vn = sum((h[0] - mean_t) * (h[1] - mean_n) for h in history) / var_t
        ve = sum((h[0] - mean_t) * (h[2] - mean_e) for h in history) / var_t
        speed = math.hypot(vn, ve)
        if speed > self.max_speed:
            vn, ve = vn * self.max_speed / speed, ve * self.max_speed / speed
        return vn, ve


def closest_approach(position: tuple[float, float], velocity: tuple[float, float],
                     point: tuple[float, float], horizon_s: float) -> float:
    """Least distance from ``point`` of the straight path ``position + velocity * tau``, tau in
    [0, horizon_s]."""
    dn, de = position[0] - point[0], position[1] - point[1]
    vn, ve = velocity
    speed2 = vn * vn + ve * ve
    tau = 0.0 if speed2 == 0.0 else min(max(0.0, -(dn * vn + de * ve) / speed2), max(0.0, horizon_s))
    return math.hypot(dn + vn * tau, de + ve * tau)
