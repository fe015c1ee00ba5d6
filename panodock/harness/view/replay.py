"""A recorded flight on the operator page: ``panodock view --log air_events.jsonl [--recording DIR]``.

:func:`load_flight` reads the air unit's event log (the lines ``panodock log summary`` reads; a
torn or foreign line is skipped and counted) into key frames: each transition and decision with its
time, state, reason, the vehicle's position relative to the pad where the line gives one (the
``start`` line's pad position is subtracted from local NED), the chosen spot (pad frame) and the
nearest person. :class:`ReplayPlayer` plays them into a :class:`~ground.web.feed.PadFeed` as
PANODOCK_LANDING_STATE payloads on the recorded time line (``speed`` times real time), with the
vehicle moved linearly between the positions the log gives, and the frames of a recording folder
(``frames.csv`` times, from the first frame) as the camera picture. The feed runs on the player's
:meth:`ReplayPlayer.clock`, so the page's times are the flight's. The log has no person positions:
the top view shows the vehicle, the spot, the zones and the reasons.
"""

from __future__ import annotations

import json
import math
import threading
import time
from bisect import bisect_right
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ground.web.feed import PadFeed

TICK_S = 0.1  # real seconds between updates of the feed


@dataclass(frozen=True)
class KeyFrame:
    t: float
    state: str
    reason: str
    vehicle: tuple[float, float, float] | None  # pad-relative north, east, down
    spot: tuple[float, float] | None
    nearest_m: float | None


@dataclass(frozen=True)
class Flight:
    frames: tuple[KeyFrame, ...]
    skipped: int
    duration_s: float


def _point(value: Any, n: int) -> tuple[float, ...] | None:
    if not isinstance(value, list) or len(value) < n:
        return None
    out = []
    for v in value[:n]:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            return None
        out.append(float(v))
    return tuple(out)


def load_flight(path: str | Path) -> Flight:
    """The key frames of an event log (ValueError when it holds none)."""
    pad = (0.0, 0.0, 0.0)
    frames: list[KeyFrame] = []
    skipped = 0
    state, spot = "INIT", None
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            try:
                record = json.loads(line)
                t = float(record["t"])
                if not math.isfinite(t):
                    raise ValueError("t")
            except (ValueError, KeyError, TypeError):
                skipped += 1
                continue
            if not isinstance(record, dict):
                skipped += 1
                continue
            event = record.get("event")
            if event == "start":
                pad = _point(record.get("pad_position"), 3) or pad
                continue
            if event != "transition":
                continue
            data = record.get("data") if isinstance(record.get("data"), dict) else {}
            state = str(record.get("to") or state)
            position = _point(data.get("position"), 3)
            vehicle = None if position is None else tuple(p - c for p, c in zip(position, pad))
            chosen = _point(data.get("spot") or data.get("target"), 2)
            spot = chosen if chosen is not None else (None if state in ("TAKEOFF", "MISSION", "PRELANDING") else spot)
            nearest = data.get("nearest_m")
            frames.append(KeyFrame(t, state, str(record.get("reason", "")), vehicle, spot,
                                   float(nearest) if isinstance(nearest, (int, float)) else None))
    if not frames:
        raise ValueError(f"{path}: no transitions in this event log ({skipped} unreadable lines)")
    return Flight(tuple(frames), skipped, frames[-1].t)


def vehicle_at(flight: Flight, t: float) -> tuple[float, float, float] | None:
    """The vehicle's pad-relative position at ``t``: linear between the positions the log gives."""
    known = [(k.t, k.vehicle) for k in flight.frames if k.vehicle is not None]
    if not known:
        return None
    times = [k[0] for k in known]
    i = bisect_right(times, t)
    if i == 0:
        return known[0][1]
    if i == len(known):
        return known[-1][1]
    (t0, a), (t1, b) = known[i - 1], known[i]
    w = 0.0 if t1 <= t0 else (t - t0) / (t1 - t0)
    return tuple(x + w * (y - x) for x, y in zip(a, b))  # type: ignore[return-value]


def landing_payload(flight: Flight, t: float) -> tuple[dict[str, Any], KeyFrame]:
    """The PANODOCK_LANDING_STATE payload (as :mod:`ground.mqtt` gives it) at ``t``, and its key frame."""
    i = max(0, bisect_right([k.t for k in flight.frames], t) - 1)
    key = flight.frames[i]
    vehicle = vehicle_at(flight, t)
    return ({"state": key.state, "spot_north": key.spot[0] if key.spot else None,
             "spot_east": key.spot[1] if key.spot else None,
             "vehicle_north": vehicle[0] if vehicle else None, "vehicle_east": vehicle[1] if vehicle else None,
             "vehicle_down": vehicle[2] if vehicle else None, "nearest_person_m": key.nearest_m}, key)


class ReplayPlayer:
    """Plays a :class:`Flight` (and a recording's frames) into a feed on its own thread."""

    def __init__(self, flight: Flight, *, recording: str | Path | None = None, speed: float = 1.0,
                 loop: bool = False) -> None:
        if not 0.05 <= speed <= 100.0:
            raise ValueError(f"--speed {speed}: use 0.05 to 100")
        self.flight = flight
        self.feed: PadFeed | None = None
        self._pass_started = time.monotonic()
        self.speed = speed
        self.loop = loop
        self.recording = None
        if recording is not None:
            from ground.datasets.recordings import read_recording

            self.recording = read_recording(recording)
            if not self.recording.frames:
                raise ValueError(f"{recording}: the recording has no frames")
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="replay", daemon=True)
        self.passes = 0

    def clock(self) -> float:
        """The flight's time now (seconds of the event log's ``t``): the feed's clock in a replay."""
        return (time.monotonic() - self._pass_started) * self.speed

    def start(self, feed: PadFeed) -> ReplayPlayer:
        """Play into ``feed`` (made with ``clock=self.clock``, so its times are the flight's)."""
        self.feed = feed
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)

    def _run(self) -> None:
        while not self._stop.is_set():
            self._play_once()
            self.passes += 1
            if not self.loop:
                return

    def _play_once(self) -> None:
        import cv2

        assert self.feed is not None
        self._pass_started = time.monotonic()
        rec = self.recording
        frames = rec.frames if rec is not None else ()
        t0_frames = frames[0].t if frames else 0.0
        end = max(self.flight.duration_s, (frames[-1].t - t0_frames) if frames else 0.0) + 1.0
        shown_key, next_frame, shown_frame = None, 0, -1
        self.feed.on_status({"health": "REPLAY", "online": True, "faults": []})
        while not self._stop.is_set():
            t = self.clock()
            payload, key = landing_payload(self.flight, t)
            self.feed.on_landing_state(payload, reason=key.reason if key is not shown_key else None)
            shown_key = key
            while rec is not None and next_frame < len(frames) and frames[next_frame].t - t0_frames <= t:
                next_frame += 1
            if rec is not None and next_frame and next_frame - 1 != shown_frame:
                shown_frame = next_frame - 1
                image = cv2.imread(str(rec.path(frames[shown_frame])))
                if image is not None:
                    self.feed.on_camera(image, None, None)
            if t >= end:
                return
            self._stop.wait(TICK_S)
