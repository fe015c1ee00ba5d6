"""The simulated world around the pad (pure, seeded): people's true positions (also people who
walk to the landing spot or under the vehicle), the truth-mode perception error model, and the
scenario's events, on simulated time.

Both the socket closed loop (a simulated pad broadcasting over UDP) and the lockstep Monte Carlo
harness use this same world, so they see the same people the same way.
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping

from panodock.persons_codec import PadPerson
from panodock.harness.sim.judge import SafetyRules
from panodock.harness.sim.scenario import PersonPath, Scenario, ScenarioEvent

PHANTOM_TRACK_BASE = 200
CHURN_TRACK_BASE = 100  # new ids after a track-id change: 100..189
ARRIVE_ABOVE_M = SafetyRules.prop_height  # an arriving person comes once the vehicle is above the props' reach


class PadWorld:
    def __init__(self, scenario: Scenario, *, seed: int = 0) -> None:
        self.scenario = scenario
        self.perception = scenario.perception
        self._rng = random.Random(seed)
        self._state_entered: dict[str, float] = {"start": 0.0}
        self._fired: set[int] = set()
        self._last_seen: dict[int, tuple[float, PadPerson]] = {}
        self._rng2 = random.Random(f"world-{seed}")  # the realism knobs' own draws (the base ones unchanged)
        self._seekers: dict[int, tuple[float, float, float]] = {}
        self._occluded_until: dict[int, float] = {}
        self._biases: dict[int, tuple[float, float]] = {}
        self._ids: dict[int, int] = {}
        self._ghosts: list[tuple[float, PadPerson]] = []
        self._next_churn = 0
        self._phantom_list: list[tuple[float, PadPerson]] = []
        self._airborne_at: float | None = None  # when the vehicle first climbed above ARRIVE_ABOVE_M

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

    def due_events(self, t: float, lead_s: Mapping[str, float] | None = None) -> list[ScenarioEvent]:
        """One-shot events (battery, pilot_mode) whose time has come, each returned once;
        ``lead_s`` (action -> seconds) hands an action out that much before its time, never before
        its trigger (what takes that long to show, such as a real PX4's battery report)."""
        due = []
        for index, event in enumerate(self.scenario.events):
            if event.action not in ("battery", "pilot_mode") or index in self._fired:
                continue
            window = self._window(event)
            lead = (lead_s or {}).get(event.action, 0.0)
            if window is not None and t + lead >= window[0] and t >= window[0] - event.t:  # trigger first
                self._fired.add(index)
                due.append(event)
        return due

    def pad_sends(self, t: float) -> bool:
        return not (self.active("pad_silent", t) or self.active("spoof_clear", t))

    def pad_healthy(self, t: float) -> bool:
        return not self.active("pad_unhealthy", t)

    # -- people ----------------------------------------------------------------------------------
    def note_vehicle(self, t: float, position: tuple[float, float, float],
                     spot: tuple[float, float] | None) -> None:
        """What the real pad knows of the vehicle (its true pose as the camera sees it, and the
        landing spot the air unit reports): people who seek the spot or the vehicle walk there.
        Call at a steady rate on a monotonic clock."""
        if self._airborne_at is None and -position[2] > ARRIVE_ABOVE_M:
            self._airborne_at = t
        targets = {"vehicle": (position[0], position[1]), "spot": spot if spot is not None else (0.0, 0.0)}
        for person in self.scenario.people:
            if person.seek is None:
                continue
            start = self.trigger_time(person.start_on)
            if start is None or t < start + person.seek_after_s or not self._arrived(person, t):
                continue
            last = self._seekers.get(person.id)
            if last is None:
                self._seekers[person.id] = (t, *person.position(t - start))
                continue
            if t >= start + person.seek_after_s + person.seek_for_s:
                continue  # given up: stands where it is
            t0, n, e = last
            goal = targets[person.seek]
            gap = math.hypot(goal[0] - n, goal[1] - e)
            step = min(gap, person.speed * max(0.0, t - t0))
            if gap > 1e-9:
                n, e = n + (goal[0] - n) * step / gap, e + (goal[1] - e) * step / gap
            self._seekers[person.id] = (t, n, e)

    def _arrived(self, person: PersonPath, t: float) -> bool:
        """Whether the person is in the world at ``t``: always, or, absent until its trigger, from
        the trigger on, once the vehicle has climbed above ``ARRIVE_ABOVE_M`` (an arrival after the
        take-off: a trigger fired on the ground, as a low battery sends the take-off to the
        pre-landing point, must not make a person appear beside the spinning props)."""
        if not person.absent_until_trigger:
            return True
        start = self.trigger_time(person.start_on)
        return start is not None and t >= start and self._airborne_at is not None and t >= self._airborne_at

    def truth(self, t: float) -> list[tuple[int, float, float]]:
        """(id, north, east) of every person in the pad frame at ``t`` (a seeker: where it is now)."""
        out = []
        for person in self.scenario.people:
            seeking = self._seekers.get(person.id)
            if seeking is not None:
                out.append((person.id, seeking[1], seeking[2]))
                continue
            start = self.trigger_time(person.start_on)
            if not self._arrived(person, t):
                continue
            north, east = person.position(None if start is None else t - start)
            out.append((person.id, north, east))
        return out

    def _occluded(self, pid: int, t: float) -> bool:
        cfg = self.perception
        if cfg.occlusion_rate_hz <= 0:
            return False
        until = self._occluded_until.get(pid, -math.inf)
        if t < until:
            return True
        if self._rng2.random() < cfg.occlusion_rate_hz / cfg.rate_hz:
            self._occluded_until[pid] = t + self._rng2.uniform(cfg.occlusion_min_s, cfg.occlusion_max_s)
            return True
        return False

    def _bias(self, pid: int) -> tuple[float, float]:
        """(distance m, bearing rad) bias of one person, drawn once."""
        cfg = self.perception
        if pid not in self._biases:
            self._biases[pid] = (self._rng2.gauss(0.0, cfg.distance_bias_std) if cfg.distance_bias_std > 0 else 0.0,
                                 math.radians(self._rng2.gauss(0.0, cfg.bearing_bias_std_deg))
                                 if cfg.bearing_bias_std_deg > 0 else 0.0)
        return self._biases[pid]

    def _track_id(self, pid: int, t: float) -> int:
        cfg = self.perception
        if cfg.id_churn_rate_hz > 0 and self._rng2.random() < cfg.id_churn_rate_hz / cfg.rate_hz:
            if pid in self._last_seen:  # the old track lingers as the tracker holds it
                self._ghosts.append(self._last_seen.pop(pid))
            self._ids[pid] = CHURN_TRACK_BASE + self._next_churn % 90
            self._next_churn += 1
        return self._ids.get(pid, pid & 0xFF)

    def perceive(self, t: float) -> tuple[PadPerson, ...]:
        """What the pad reports for the frame captured at ``t - latency``: misses (independent and
        in occlusion bursts), noise and per-person bias, phantoms, track-id churn, and tracks held
        for ``track_hold_s`` after a miss (as the ground unit's tracker does)."""
        cfg = self.perception
        rng = self._rng
        seen: list[PadPerson] = []
        for pid, north, east in self.truth(t - cfg.latency_s):
            d = math.hypot(north, east)
            person = None
            track_id = self._track_id(pid, t)
            if d <= cfg.range_m and not self._occluded(pid, t):
                far = cfg.miss_rate if cfg.miss_rate_far is None else cfg.miss_rate_far
                p_miss = cfg.miss_rate + (far - cfg.miss_rate) * min(d / cfg.range_m, 1.0)
                if rng.random() >= p_miss:
                    d_bias, b_bias = self._bias(pid)
                    d_est = max(0.0, (d + d_bias) * (1.0 + rng.gauss(0.0, cfg.distance_noise)))
                    bearing = math.atan2(east, north) + b_bias + math.radians(rng.gauss(0.0, cfg.bearing_noise_deg))
                    person = PadPerson(d_est * math.cos(bearing), d_est * math.sin(bearing),
                                       confidence=0.5 + 0.5 * rng.random(), track_id=track_id)
            if person is not None:
                self._last_seen[pid] = (t, person)
                seen.append(person)
            elif pid in self._last_seen and t - self._last_seen[pid][0] <= cfg.track_hold_s:
                seen.append(self._last_seen[pid][1])
        self._ghosts = [g for g in self._ghosts if t - g[0] <= cfg.track_hold_s]
        seen.extend(person for _, person in self._ghosts)
        if cfg.false_positive_rate > 0 and rng.random() < cfg.false_positive_rate:
            d, bearing = rng.uniform(0.5, cfg.range_m), rng.uniform(-math.pi, math.pi)
            seen.append(PadPerson(d * math.cos(bearing), d * math.sin(bearing), confidence=0.45,
                                  track_id=PHANTOM_TRACK_BASE + rng.randrange(50)))
        seen.extend(self._phantoms(t))
        return tuple(seen)

    def _phantoms(self, t: float) -> list[PadPerson]:
        """Persistent false detections: a fixed point reported for a while (a bin, a shadow)."""
        cfg = self.perception
        if cfg.phantom_rate_hz <= 0:
            return []
        rng = self._rng2
        if rng.random() < cfg.phantom_rate_hz / cfg.rate_hz:
            d, bearing = rng.uniform(0.5, cfg.range_m), rng.uniform(-math.pi, math.pi)
            self._phantom_list.append((t + rng.uniform(cfg.phantom_min_s, cfg.phantom_max_s),
                                       PadPerson(d * math.cos(bearing), d * math.sin(bearing), confidence=0.55,
                                                 track_id=PHANTOM_TRACK_BASE + 50 + rng.randrange(50))))
        self._phantom_list = [(end, p) for end, p in self._phantom_list if t < end]
        return [p for _, p in self._phantom_list]
