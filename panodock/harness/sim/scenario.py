"""Scenario files: who walks where around the pad, what goes wrong when, and what should happen.

A scenario is a JSON file (see ``panodock/harness/sim/scenarios/*.json`` for the built-in ones)::

    {"name": "person_leaves", "description": "...", "duration_s": 120,
     "params": {"PDA_HOVER_TMO": 15},                 # air-unit parameter overrides
     "people": [{"id": 1, "start_on": "RETREAT",      # path clock starts when the air unit
                 "path": [[0, 2.0, 0.0], [6, 6.0, 0.0]]}],   # first enters that state
     "events": [{"action": "pad_silent", "start_on": "PRELANDING", "t": 0, "duration_s": 30}],
     "perception": {"miss_rate": 0.05, "distance_noise": 0.08},
     "battery": 1.0,
     "waypoints": [[3, 0, -2.5], [0, 0, -2.5]],       # mission: N/E/D offsets from the pad
     "expect": {"outcome": "landed", "touchdown": "pad"}}

Paths are piecewise linear in the pad frame (north, east metres from the camera), ``[t, north,
east]`` with ``t`` seconds after the trigger; before the trigger a person stands at the first
point, after the last point at the last one. ``start_on`` is ``"start"`` or a mission state name.
Event actions: ``pad_silent`` (the pad sends nothing), ``pad_unhealthy`` (status UNHEALTHY),
``spoof_clear`` (the pad goes silent and an unsigned sender claims "nobody here"),
``battery`` (``value``: set the battery fraction), ``pilot_mode`` (``value``: a PX4 main mode, e.g.
3 = POSCTL: the pilot takes over).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

BUILTIN_DIR = Path(__file__).with_name("scenarios")
EVENT_ACTIONS = ("pad_silent", "pad_unhealthy", "spoof_clear", "battery", "pilot_mode")
OUTCOMES = ("landed", "holding", "pilot", "aborted")


class ScenarioError(ValueError):
    """A scenario file that cannot be used (the message names the file and the field)."""


@dataclass(frozen=True)
class PersonPath:
    id: int
    path: tuple[tuple[float, float, float], ...]  # (t, north, east)
    start_on: str = "start"

    def position(self, since_trigger: float | None) -> tuple[float, float]:
        pts = self.path
        if since_trigger is None or since_trigger <= pts[0][0]:
            return pts[0][1], pts[0][2]
        for (t0, n0, e0), (t1, n1, e1) in zip(pts, pts[1:]):
            if since_trigger <= t1:
                a = (since_trigger - t0) / (t1 - t0) if t1 > t0 else 1.0
                return n0 + a * (n1 - n0), e0 + a * (e1 - e0)
        return pts[-1][1], pts[-1][2]

    def velocity(self, since_trigger: float | None) -> tuple[float, float]:
        pts = self.path
        if since_trigger is None:
            return 0.0, 0.0
        for (t0, n0, e0), (t1, n1, e1) in zip(pts, pts[1:]):
            if t0 <= since_trigger < t1 and t1 > t0:
                return (n1 - n0) / (t1 - t0), (e1 - e0) / (t1 - t0)
        return 0.0, 0.0


@dataclass(frozen=True)
class ScenarioEvent:
    action: str
    t: float = 0.0
    start_on: str = "start"
    duration_s: float | None = None  # None = until the end
    value: float | None = None


@dataclass(frozen=True)
class PerceptionConfig:
    """The truth-mode perception error model of the simulated pad."""

    miss_rate: float = 0.0  # per frame, for a person at the camera
    miss_rate_far: float | None = None  # per frame, at range_m (linear in between); None = miss_rate
    range_m: float = 8.0  # farther persons are not seen at all
    distance_noise: float = 0.0  # standard deviation, fraction of the distance
    bearing_noise_deg: float = 0.0  # standard deviation
    false_positive_rate: float = 0.0  # expected phantom persons per frame
    latency_s: float = 0.04  # capture to send
    track_hold_s: float = 1.0  # a missed person is still reported this long (the ground tracker)
    rate_hz: float = 30.0


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str = ""
    duration_s: float = 120.0
    params: dict[str, float] = field(default_factory=dict)
    people: tuple[PersonPath, ...] = ()
    events: tuple[ScenarioEvent, ...] = ()
    perception: PerceptionConfig = PerceptionConfig()
    battery: float = 1.0
    waypoints: tuple[tuple[float, float, float], ...] = ()  # N/E/D offsets from the pad
    expect: dict[str, Any] = field(default_factory=dict)
    source: str = "<memory>"


def builtin_names() -> list[str]:
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.json"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A built-in scenario by name, or a scenario file by path."""
    path = Path(name_or_path)
    if not path.suffix and (BUILTIN_DIR / f"{name_or_path}.json").exists():
        path = BUILTIN_DIR / f"{name_or_path}.json"
    try:
        body = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ScenarioError(f"{name_or_path}: no such scenario file or built-in scenario "
                            f"(built-in: {', '.join(builtin_names())})") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read scenario: {exc}") from None
    return scenario_from_dict(body, source=str(path))


def _number(value: Any, where: str, *, minimum: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{where}: expected a finite number, got {value!r}")
    if minimum is not None and value < minimum:
        raise ScenarioError(f"{where}: must be >= {minimum}, got {value}")
    return float(value)


def scenario_from_dict(body: Any, *, source: str = "<memory>") -> Scenario:
    if not isinstance(body, dict) or not isinstance(body.get("name"), str):
        raise ScenarioError(f"{source}: a scenario is a JSON object with a 'name'")
    known = {"name", "description", "duration_s", "params", "people", "events", "perception",
             "battery", "waypoints", "expect"}
    unknown = set(body) - known
    if unknown:
        raise ScenarioError(f"{source}: unknown keys {sorted(unknown)} (known: {sorted(known)})")
    for key in ("people", "events", "waypoints"):
        if not isinstance(body.get(key, []), list):
            raise ScenarioError(f"{source}: '{key}' must be a list")
    if not isinstance(body.get("expect", {}), dict):
        raise ScenarioError(f"{source}: 'expect' must be an object")
    people = []
    for i, person in enumerate(body.get("people", [])):
        where = f"{source}: people[{i}]"
        if not isinstance(person, dict) or not isinstance(person.get("path"), list) or not person["path"]:
            raise ScenarioError(f"{where}: needs a non-empty 'path' of [t, north, east]")
        pts = []
        for k, point in enumerate(person["path"]):
            if not isinstance(point, list) or len(point) != 3:
                raise ScenarioError(f"{where}.path[{k}]: expected [t, north, east]")
            pts.append(tuple(_number(v, f"{where}.path[{k}]") for v in point))
        if any(b[0] < a[0] for a, b in zip(pts, pts[1:])):
            raise ScenarioError(f"{where}: path times must not decrease")
        pid = person.get("id", i + 1)
        if isinstance(pid, bool) or not isinstance(pid, int) or not 0 <= pid <= 255:
            raise ScenarioError(f"{where}.id: expected an integer 0..255, got {pid!r}")
        people.append(PersonPath(pid, tuple(pts), str(person.get("start_on", "start"))))
    events = []
    for i, event in enumerate(body.get("events", [])):
        where = f"{source}: events[{i}]"
        if not isinstance(event, dict) or event.get("action") not in EVENT_ACTIONS:
            raise ScenarioError(f"{where}: 'action' must be one of {', '.join(EVENT_ACTIONS)}")
        duration = event.get("duration_s")
        value = event.get("value")
        events.append(ScenarioEvent(event["action"], _number(event.get("t", 0.0), f"{where}.t", minimum=0),
                                    str(event.get("start_on", "start")),
                                    None if duration is None else _number(duration, f"{where}.duration_s", minimum=0),
                                    None if value is None else _number(value, f"{where}.value")))
    perception = body.get("perception", {})
    if not isinstance(perception, dict):
        raise ScenarioError(f"{source}: 'perception' must be an object")
    fields = PerceptionConfig.__dataclass_fields__
    bad = set(perception) - set(fields)
    if bad:
        raise ScenarioError(f"{source}: unknown perception keys {sorted(bad)} (known: {sorted(fields)})")
    perception_cfg = PerceptionConfig(**{k: _number(v, f"{source}: perception.{k}", minimum=0)
                                         for k, v in perception.items()})
    params = body.get("params", {})
    if not isinstance(params, dict):
        raise ScenarioError(f"{source}: 'params' must be an object of PDA_* values")
    waypoints = []
    for i, point in enumerate(body.get("waypoints", [])):
        if not isinstance(point, list) or len(point) != 3:
            raise ScenarioError(f"{source}: waypoints[{i}]: expected [north, east, down]")
        waypoints.append(tuple(_number(v, f"{source}: waypoints[{i}]") for v in point))
    expect = body.get("expect", {})
    if expect.get("outcome") not in (None, *OUTCOMES):
        raise ScenarioError(f"{source}: expect.outcome must be one of {', '.join(OUTCOMES)}")
    return Scenario(name=body["name"], description=str(body.get("description", "")),
                    duration_s=_number(body.get("duration_s", 120.0), f"{source}: duration_s", minimum=1),
                    params={str(k): v for k, v in params.items()}, people=tuple(people), events=tuple(events),
                    perception=perception_cfg, battery=_number(body.get("battery", 1.0), f"{source}: battery", minimum=0),
                    waypoints=tuple(waypoints), expect=dict(expect), source=source)
