"""The simulated world around the pad (pure, seeded): people's true positions, the truth-mode
perception error model, and the scenario's events, on simulated time.

Both the socket closed loop (a simulated pad broadcasting over UDP) and the lockstep Monte Carlo
harness use this same world, so they see the same people the same way.
"""

from __future__ import annotations

import math
import random

from panodock.persons_codec import PadPerson
from panodock.harness.sim.scenario import Scenario, ScenarioEvent

PHANTOM_TRACK_BASE = 200


class PadWorld:
    def __init__(self, scenario: Scenario, *, seed: int = 0) -> None:
        self.scenario = scenario
        self.perception = scenario.perception
        self._rng = random.Random(seed)
        self._state_entered: dict[str, float] = {"start": 0.0}
        self._fired: set[int] = set()
        self._last_seen: dict[int, tuple[float, PadPerson]] = {}

    # -- triggers and events -------------------------------------------------------------------
    def note_state(self, state: str, t: float) -> None:
        """The air unit entered ``state`` at ``t`` (only the first entry counts)."""
        self._state_entered.setdefault(state, t)

    def trigger_time(self, name: str) -> float | None:
        return self._state_entered.get(name)

    def _window(self, event: ScenarioEvent) -> tuple[float, float] | None:
        start = self.trigger_time(event.start_on)
        if start is None:
            return None
        begin = start + event.t
        return begin, math.inf if event.duration_s is None else begin + event.duration_s

    def active(self, action: str, t: float) -> bool:
        for event in self.scenario.events:
            if event.action == action:
                window = self._window(event)
                if window is not None and window[0] <= t < window[1]:
                    return True
        return False

    def due_events(self, t: float) -> list[ScenarioEvent]:
        """One-shot events (battery, pilot_mode) whose time has come, each returned once."""
        due = []
        for index, event in enumerate(self.scenario.events):
            if event.action not in ("battery", "pilot_mode") or index in self._fired:
                continue
            window = self._window(event)
            if window is not None and t >= window[0]:
                self._fired.add(index)
                due.append(event)
        return due

    def pad_sends(self, t: float) -> bool:
        return not (self.active("pad_silent", t) or self.active("spoof_clear", t))

    def pad_healthy(self, t: float) -> bool:
        return not self.active("pad_unhealthy", t)

    # -- people ----------------------------------------------------------------------------------
    def truth(self, t: float) -> list[tuple[int, float, float]]:
        """(id, north, east) of every person in the pad frame at ``t``."""
        out = []
        for person in self.scenario.people:
            start = self.trigger_time(person.start_on)
            north, east = person.position(None if start is None else t - start)
            out.append((person.id, north, east))
        return out

    def perceive(self, t: float) -> tuple[PadPerson, ...]:
        """What the pad reports for the frame captured at ``t - latency``: misses, noise, phantoms,
        and tracks held for ``track_hold_s`` after a miss (as the ground unit's tracker does)."""
        cfg = self.perception
        rng = self._rng
        seen: list[PadPerson] = []
        for pid, north, east in self.truth(t - cfg.latency_s):
            d = math.hypot(north, east)
            person = None
            if d <= cfg.range_m:
                far = cfg.miss_rate if cfg.miss_rate_far is None else cfg.miss_rate_far
                p_miss = cfg.miss_rate + (far - cfg.miss_rate) * min(d / cfg.range_m, 1.0)
                if rng.random() >= p_miss:
                    d_est = max(0.0, d * (1.0 + rng.gauss(0.0, cfg.distance_noise)))
                    bearing = math.atan2(east, north) + math.radians(rng.gauss(0.0, cfg.bearing_noise_deg))
                    person = PadPerson(d_est * math.cos(bearing), d_est * math.sin(bearing),
                                       confidence=0.5 + 0.5 * rng.random(), track_id=pid & 0xFF)
            if person is not None:
                self._last_seen[pid] = (t, person)
                seen.append(person)
            elif pid in self._last_seen and t - self._last_seen[pid][0] <= cfg.track_hold_s:
                seen.append(self._last_seen[pid][1])
        if cfg.false_positive_rate > 0 and rng.random() < cfg.false_positive_rate:
            d, bearing = rng.uniform(0.5, cfg.range_m), rng.uniform(-math.pi, math.pi)
            seen.append(PadPerson(d * math.cos(bearing), d * math.sin(bearing), confidence=0.45,
                                  track_id=PHANTOM_TRACK_BASE + rng.randrange(50)))
        return tuple(seen)
