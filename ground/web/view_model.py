"""What the operator page shows of one pad, built from what the pad says (pure: times are passed in).

:class:`PadView` takes the same JSON payloads the pad publishes on MQTT (:mod:`ground.mqtt`:
status, persons, landing state), whoever delivers them: the running pipeline, a fleet broker or a
replayed flight. It keeps short trails per track, a bounded timeline of state, health and
parameter events, and bands of the mission state and the health over time; :meth:`PadView.snapshot`
is the JSON object the page draws. :func:`camera_overlay` gives the boxes of one processed frame in
the pixels of the downscaled picture.

The drone's pad-relative fix (the pad camera seeing the drone) has its slot here,
:meth:`PadView.drone_fix`, for the message that will carry it; PX4's own estimate comes from
PANODOCK_LANDING_STATE (``vehicle_north`` / ``vehicle_east`` / ``vehicle_down``). That message
carries the mission state but no reason: the page shows what the state means (the dialect's
description) and, in a replay, the reason the air unit logged.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

TRAIL_S = 3.0
TIMELINE_LEN = 120
BAND_LEN = 400
STALE_S = 2.0  # no persons message for this long: the page says the feed is stale


@dataclass(frozen=True)
class Zones:
    """The air unit's radii the top view draws (metres; None where not known to this view)."""

    r_scan: float | None = None
    r_search: float | None = None
    r_danger: float | None = None

    def as_dict(self) -> dict[str, float | None]:
        return {"r_scan": self.r_scan, "r_search": self.r_search, "r_danger": self.r_danger}


@dataclass(frozen=True)
class DroneFix:
    """Where the pad sees the drone, pad frame (metres; ``up`` above the pad), at time ``t``."""

    north: float
    east: float
    up: float | None = None
    t: float = 0.0
    source: str = "pad camera"


def state_meanings() -> dict[str, str]:
    """Mission state name -> the dialect's description of it."""
    from panodock.dialect import mavlink

    prefix = "PANODOCK_MISSION_STATE_"
    return {e.name[len(prefix):]: e.description for e in mavlink.enums["PANODOCK_MISSION_STATE"].values()
            if not e.name.endswith("ENUM_END")}


def _num(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


class PadView:
    """The page's model of one pad (see module doc); every method takes the time it happens at."""

    def __init__(self, *, key: str, title: str, zones: Zones | None = None, started_at: float = 0.0) -> None:
        self.key = key
        self.title = title
        self.zones = zones or Zones()
        self.range_m: float | None = None
        self.started_at = started_at
        self.status: dict[str, Any] | None = None
        self.persons: list[dict[str, Any]] = []
        self.persons_at: float | None = None
        self.frame_seq: int | None = None
        self.latency_ms: float | None = None
        self.landing: dict[str, Any] | None = None
        self.landing_at: float | None = None
        self.landing_reason: str | None = None
        self.fix: DroneFix | None = None
        self._trails: dict[int, deque[tuple[float, float, float]]] = {}
        self._arrivals: deque[float] = deque(maxlen=256)
        self.timeline: deque[dict[str, Any]] = deque(maxlen=TIMELINE_LEN)
        self.state_band: deque[tuple[float, str]] = deque(maxlen=BAND_LEN)
        self.health_band: deque[tuple[float, str]] = deque(maxlen=BAND_LEN)
        self._meanings = state_meanings()

    # -- what comes in ---------------------------------------------------------------------------
    def on_status(self, payload: Mapping[str, Any], now: float) -> None:
        health = str(payload.get("health", "UNKNOWN")) if payload.get("online", True) else "OFFLINE"
        if not self.health_band or self.health_band[-1][1] != health:
            before = self.health_band[-1][1] if self.health_band else "START"
            faults = ", ".join(str(f) for f in payload.get("faults") or ()) or "no faults"
            self.health_band.append((now, health))
            self.note(now, "health", f"health {before} -> {health} ({faults})")
        self.status = dict(payload)

    def on_persons(self, payload: Mapping[str, Any], now: float) -> None:
        persons = []
        for p in payload.get("persons") or ():
            north, east = _num(p.get("north")), _num(p.get("east"))
            if north is None or east is None:
                continue
            track = int(p.get("track_id") or 0)
            persons.append({"track_id": track, "north": north, "east": east,
                            "distance": _num(p.get("distance")) or math.hypot(north, east),
                            "confidence": _num(p.get("confidence"))})
            if track:
                self._trails.setdefault(track, deque(maxlen=64)).append((now, north, east))
        for track in list(self._trails):
            trail = self._trails[track]
            while trail and now - trail[0][0] > TRAIL_S:
                trail.popleft()
            if not trail:
                del self._trails[track]
        self.persons = persons
        self.persons_at = now
        self.frame_seq = payload.get("frame_seq")
        self.latency_ms = _num(payload.get("latency_ms"))
        self._arrivals.append(now)

    def on_landing_state(self, payload: Mapping[str, Any], now: float, *, reason: str | None = None) -> None:
        state = str(payload.get("state", "?"))
        if not self.state_band or self.state_band[-1][1] != state:
            before = self.state_band[-1][1] if self.state_band else "START"
            self.state_band.append((now, state))
            self.note(now, "state", f"{before} -> {state}" + (f": {reason}" if reason else ""))
        elif reason:
            self.note(now, "decision", f"{state}: {reason}")
        if reason is not None or self.landing is None or self.landing.get("state") != state:
            self.landing_reason = reason
        self.landing = dict(payload)
        self.landing_at = now

    def drone_fix(self, fix: DroneFix | None) -> None:
        """The slot for the pad-relative drone fix (see module doc); None clears it."""
        self.fix = fix

    def note(self, now: float, kind: str, text: str) -> None:
        self.timeline.append({"t": round(now - self.started_at, 2), "kind": kind, "text": text})

    # -- what goes out ---------------------------------------------------------------------------
    def feed_rate_hz(self, now: float, window_s: float = 1.0) -> float:
        return sum(1 for t in self._arrivals if 0.0 <= now - t < window_s) / window_s

    def summary(self, now: float) -> dict[str, Any]:
        """What a fleet card shows."""
        status = self.status or {}
        health = status.get("health", "UNKNOWN") if status.get("online", True) else "OFFLINE"
        return {"key": self.key, "title": self.title, "health": health if self.status else "UNKNOWN",
                "persons": len(self.persons), "nearest_m": min((p["distance"] for p in self.persons), default=None),
                "state": (self.landing or {}).get("state"), "feed_rate_hz": round(self.feed_rate_hz(now), 1),
                "age_s": None if self.persons_at is None else round(now - self.persons_at, 1)}

    def snapshot(self, now: float) -> dict[str, Any]:
        """The page's whole picture of the pad at ``now`` (JSON-ready)."""
        trails = {t: [[round(n, 3), round(e, 3)] for _, n, e in trail] for t, trail in self._trails.items()}
        persons = [{**p, "trail": trails.get(p["track_id"], [])} for p in self.persons]
        landing = None
        if self.landing is not None:
            state = str(self.landing.get("state", "?"))
            spot = [_num(self.landing.get("spot_north")), _num(self.landing.get("spot_east"))]
            vehicle = [_num(self.landing.get(k)) for k in ("vehicle_north", "vehicle_east", "vehicle_down")]
            landing = {"state": state, "meaning": self._meanings.get(state, ""), "reason": self.landing_reason,
                       "spot": spot if None not in spot else None,
                       "vehicle": vehicle if None not in vehicle[:2] else None,
                       "nearest_person_m": _num(self.landing.get("nearest_person_m")),
                       "age_s": round(now - (self.landing_at or now), 2)}
        fix = None if self.fix is None else {"north": self.fix.north, "east": self.fix.east, "up": self.fix.up,
                                             "age_s": round(now - self.fix.t, 2), "source": self.fix.source}
        age = None if self.persons_at is None else now - self.persons_at
        return {
            "key": self.key, "title": self.title, "now": round(now - self.started_at, 2),
            "status": self.status, "persons": persons,
            "feed": {"rate_hz": round(self.feed_rate_hz(now), 2), "latency_ms": self.latency_ms,
                     "frame_seq": self.frame_seq, "age_s": None if age is None else round(age, 2),
                     "stale": age is None or age > STALE_S},
            "landing": landing, "drone_fix": fix,
            "zones": {**self.zones.as_dict(), "range": self.range_m},
            "timeline": list(self.timeline),
            "bands": {"state": _band(self.state_band, self.started_at),
                      "health": _band(self.health_band, self.started_at)},
        }


def _band(band: Sequence[tuple[float, str]], started_at: float) -> list[list[Any]]:
    return [[round(t - started_at, 2), name] for t, name in band]


def camera_overlay(processed: Any, camera: Any, scale: float) -> dict[str, Any]:
    """The boxes of a processed frame (``ground.pipeline.types.ProcessedFrame``), each with its
    distance and the track it most likely is, and the fisheye circle, in pixels times ``scale``."""
    tracks = [t for t in processed.tracks if t.detected] or list(processed.tracks)
    free = list(tracks)
    boxes = []
    for box, dist in zip(processed.boxes, processed.distances):
        near = min(free, key=lambda t: abs(t.distance - dist), default=None)
        if near is not None:
            free.remove(near)
        boxes.append({"x1": round(box.x1 * scale, 1), "y1": round(box.y1 * scale, 1),
                      "x2": round(box.x2 * scale, 1), "y2": round(box.y2 * scale, 1),
                      "score": round(float(box.score), 2), "distance": round(float(dist), 2),
                      "track_id": near.track_id if near is not None else None})
    return {"seq": processed.seq, "boxes": boxes, "latency_ms": round(processed.latency_s * 1000.0, 1),
            "circle": [round(camera.cx * scale, 1), round(camera.cy * scale, 1), round(camera.radius * scale, 1)]}
