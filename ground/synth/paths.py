"""Where people go: walking paths around the pad, stops in a pose, and people who stay put.

A :class:`Track` holds one person's position, heading, pose and gait phase at every frame time of
a recording, simulated with small time steps: walk towards a waypoint at a steady speed, turning
smoothly; on arrival stop for a while (standing, crouching or sitting) or head for the next one.
Waypoints are drawn inside the walkable area and never on a line that passes over the pad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

BEHAVIOURS = ("wander", "stay")


@dataclass(frozen=True)
class WalkArea:
    """Where people may stand: a box in the pad frame, minus a disc around the camera."""

    north_min: float
    north_max: float
    east_min: float
    east_max: float
    r_min: float = 0.55
    r_max: float = 6.5

    def __post_init__(self) -> None:
        if not (self.north_min < 0 < self.north_max and self.east_min < 0 < self.east_max):
            raise ValueError("the walkable area must surround the camera")
        if not 0 < self.r_min < self.r_max:
            raise ValueError(f"need 0 < r_min < r_max, got {self.r_min}, {self.r_max}")

    def contains(self, north: float, east: float) -> bool:
        r = math.hypot(north, east)
        return (
            self.north_min <= north <= self.north_max
            and self.east_min <= east <= self.east_max
            and self.r_min <= r <= self.r_max
        )


@dataclass(frozen=True)
class Track:
    """One person's state at each frame time ``t`` (all arrays of the same length)."""

    track_id: int
    t: FloatArray
    north: FloatArray
    east: FloatArray
    heading: FloatArray  # radians, clockwise from north seen from above
    pose: tuple[str, ...]
    phase: FloatArray  # gait phase, radians
    speed: FloatArray  # m/s over the ground


def random_track(
    rng: np.random.Generator,
    track_id: int,
    times: FloatArray,
    area: WalkArea,
    height_m: float,
    *,
    behaviour: str | None = None,
    step: float = 0.02,
) -> Track:
    """Simulate one person over ``times`` (seconds, increasing)."""
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or times.size == 0 or np.any(np.diff(times) <= 0):
        raise ValueError("frame times must be a non-empty increasing 1-D array")
    if behaviour is None:
        behaviour = "stay" if rng.random() < 0.2 else "wander"
    if behaviour not in BEHAVIOURS:
        raise ValueError(f"unknown behaviour {behaviour!r}; expected one of {BEHAVIOURS}")
    pos = np.array(_random_point(rng, area))
    heading = float(rng.uniform(-math.pi, math.pi))
    cycle = 0.8 * height_m  # metres per gait cycle
    phase = float(rng.uniform(0, 2 * math.pi))
    n = times.size
    out_n, out_e, out_h, out_ph, out_v = (np.empty(n) for _ in range(5))
    out_pose: list[str] = []

    if behaviour == "stay":
        pose = str(rng.choice(["standing", "sitting", "crouching"], p=[0.5, 0.3, 0.2]))
        sway = rng.uniform(0.0, 0.4)
        for i, t in enumerate(times):
            out_n[i], out_e[i] = pos
            out_h[i] = heading + sway * math.sin(0.3 * t)
            out_ph[i], out_v[i] = 0.0, 0.0
            out_pose.append(pose)
        return Track(track_id, times, out_n, out_e, out_h, tuple(out_pose), out_ph, out_v)

    target = _next_waypoint(rng, area, pos)
    speed = float(rng.uniform(0.6, 1.6))
    stop_left = 0.0
    stop_pose = "standing"
    t = float(times[0]) - float(rng.uniform(0.0, 3.0))  # start mid-walk
    for i, t_frame in enumerate(times):
        moved = 0.0
        elapsed = 0.0
        while t < t_frame - 1e-12:
            dt = min(step, t_frame - t)
            t += dt
            elapsed += dt
            if stop_left > 0:
                stop_left -= dt
                if stop_left <= 0:
                    target = _next_waypoint(rng, area, pos)
                    speed = float(rng.uniform(0.6, 1.6))
                continue
            delta = target - pos
            dist = float(np.hypot(*delta))
            if dist < 0.05:
                if rng.random() < 0.35:
                    stop_pose = str(rng.choice(["standing", "crouching", "sitting"], p=[0.5, 0.25, 0.25]))
                    stop_left = float(rng.uniform(2.0, 8.0) if stop_pose == "sitting" else rng.uniform(0.5, 4.0))
                else:
                    target = _next_waypoint(rng, area, pos)
                continue
            want = math.atan2(delta[1], delta[0])
            turn = _wrap(want - heading)
            heading = _wrap(heading + float(np.clip(turn, -3.0 * dt, 3.0 * dt)))
            slow = 0.35 if abs(turn) > 1.2 else 1.0  # turn nearly on the spot first
            d = min(dist, speed * slow * dt)
            pos = pos + d * np.array([math.cos(heading), math.sin(heading)])
            if not area.contains(float(pos[0]), float(pos[1])):
                pos = pos - d * np.array([math.cos(heading), math.sin(heading)])
                target = _next_waypoint(rng, area, pos)
                continue
            moved += d
            phase = (phase + 2 * math.pi * d / cycle) % (2 * math.pi)
        out_n[i], out_e[i] = pos
        out_h[i] = heading
        out_ph[i] = phase
        out_v[i] = moved / elapsed if elapsed > 0 else 0.0
        out_pose.append(stop_pose if stop_left > 0 else "walking")
    return Track(track_id, times, out_n, out_e, out_h, tuple(out_pose), out_ph, out_v)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _random_point(rng: np.random.Generator, area: WalkArea) -> tuple[float, float]:
    for _ in range(1000):
        r = math.sqrt(rng.uniform(area.r_min**2, area.r_max**2))
        a = rng.uniform(-math.pi, math.pi)
        n, e = r * math.cos(a), r * math.sin(a)
        if area.contains(n, e):
            return (n, e)
    raise ValueError("the walkable area has no room for a person")


def _segment_clear(p: FloatArray, q: FloatArray, r_min: float) -> bool:
    d = q - p
    denom = float(d @ d)
    s = 0.0 if denom == 0 else float(np.clip(-(p @ d) / denom, 0.0, 1.0))
    closest = p + s * d
    return float(np.hypot(*closest)) >= r_min * 0.98


def _next_waypoint(rng: np.random.Generator, area: WalkArea, pos: FloatArray) -> FloatArray:
    for _ in range(200):
        cand = np.array(_random_point(rng, area))
        if np.hypot(*(cand - pos)) > 0.5 and _segment_clear(pos, cand, area.r_min):
            return cand
    return pos.copy()
