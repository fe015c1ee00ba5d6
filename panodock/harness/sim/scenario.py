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

World realism knobs (all off by default, so a scenario without them is what it always was; the
``REALISTIC_*`` presets below give the measured or published magnitudes, and ``--world realistic``
Monte Carlo draws around them):

* a person may ``"seek": "spot"`` (walk to the landing spot the air unit reports to the pad, or
  the pad when it reports none) or ``"seek": "vehicle"`` (walk under the vehicle's true position),
  at ``"speed"`` m/s, from ``"seek_after_s"`` seconds after its ``start_on`` trigger;
* a seeker with ``"seek_for_s"`` gives up that long after it began seeking and stands where it
  is (default: never gives up);
* a person with ``"absent_until_trigger": true`` is not in the world before its trigger nor
  before the vehicle has first climbed above 1.5 m (an arrival after the take-off); it steps into
  view then, where its path puts it;
* ``perception``: besides independent per-frame misses and white noise, ``occlusion_rate_hz``
  (bursts per person per second) of ``occlusion_min_s``..``occlusion_max_s`` with every frame
  missed; ``distance_bias_std`` (m) and ``bearing_bias_std_deg``, drawn once per person and kept;
  ``id_churn_rate_hz`` (per person: the tracker gives it a new id, the old track lingers
  ``track_hold_s``); ``phantom_rate_hz`` (persistent phantoms at a fixed point for
  ``phantom_min_s``..``phantom_max_s``), besides the one-frame ``false_positive_rate``;
* ``vehicle``: PX4's estimate error (``xy_bias_std``/``z_bias_std`` m, stationary standard deviation
  per axis of a slowly varying bias with correlation times ``xy_bias_tau_s``/``z_bias_tau_s``, plus
  white ``position_std``/``velocity_std``) and wind (``wind_speed`` m/s from ``wind_dir_deg``,
  gusts of ``gust_std`` m/s with correlation time ``gust_tau_s``, linear rotor drag ``drag`` 1/s) and
  how PX4's hold swings about its setpoint (``hold_swing_std`` m per axis, an 8 s swing as PX4 SITL's).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from panodock.harness.px4.estimator import HOLD_SWING_STD_SIH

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
    seek: str | None = None  # "spot" | "vehicle": walks there (the world moves it), else the path
    speed: float = 1.2  # m/s while seeking
    seek_after_s: float = 0.0  # seeking starts this long after the trigger
    absent_until_trigger: bool = False  # not in the world (nor seen) before the trigger: arrives then
    seek_for_s: float = math.inf  # a seeker gives up after this long and stands where it is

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
    occlusion_rate_hz: float = 0.0  # bursts per person per second in which every frame misses
    occlusion_min_s: float = 0.5
    occlusion_max_s: float = 3.0
    distance_bias_std: float = 0.0  # m, drawn once per person
    bearing_bias_std_deg: float = 0.0  # drawn once per person
    id_churn_rate_hz: float = 0.0  # per person: a new track id (the old track lingers track_hold_s)
    phantom_rate_hz: float = 0.0  # persistent phantoms appearing per second
    phantom_min_s: float = 0.5
    phantom_max_s: float = 5.0


@dataclass(frozen=True)
class VehicleWorld:
    """PX4's estimate error and the wind (all zero: a perfect estimate in still air)."""

    xy_bias_std: float = 0.0  # m per axis, stationary std of the slowly varying horizontal bias
    xy_bias_tau_s: float = 60.0
    z_bias_std: float = 0.0
    z_bias_tau_s: float = 30.0
    position_std: float = 0.02  # white, m (only with a bias on)
    velocity_std: float = 0.03  # white, m/s (only with a bias on)
    wind_speed: float = 0.0  # m/s, mean
    wind_dir_deg: float = 0.0  # where it blows from, degrees from north
    gust_std: float = 0.0  # m/s per horizontal axis
    gust_tau_s: float = 2.0
    drag: float = 0.35  # 1/s: linear rotor drag of a small multicopter
    hold_swing_std: float = 0.0  # m per axis: PX4's hold swinging about its setpoint (estimator.HoldSwing)

    @property
    def drifts(self) -> bool:
        return self.xy_bias_std > 0.0 or self.z_bias_std > 0.0 or self.hold_swing_std > 0.0

    @property
    def windy(self) -> bool:
        return self.wind_speed > 0.0 or self.gust_std > 0.0


# Measured or published magnitudes, with their sources:
# perception: the paper's XGBoost distance MAE 0.199 m (Table "tuned"; Gaussian MAE = 0.8 sigma, so
# sigma ~ 0.25 m in all = 0.2 m per person + 5 % white) and its localization cosine similarity
# 0.922-0.963 (E[cos e] = exp(-sigma^2 / 2): bearing sigma 15.6-23 deg, here 15 deg per person +
# 13 deg white = 20 deg); occlusion bursts of 0.5-3 s.
REALISTIC_PERCEPTION = PerceptionConfig(
    miss_rate=0.05, miss_rate_far=0.25, range_m=8.0, distance_noise=0.05, bearing_noise_deg=13.0,
    false_positive_rate=0.01, latency_s=0.08, track_hold_s=1.0, occlusion_rate_hz=0.05,
    distance_bias_std=0.2, bearing_bias_std_deg=15.0, id_churn_rate_hz=0.05, phantom_rate_hz=0.02)
# vehicle: GPS-grade EKF2 error, horizontal 0.5-2 m (sigma 0.8 m per axis: radial median 0.94 m,
# 95 % 1.96 m; PX4 SIH shows 0.4-0.7 m p95, a u-blox M8N datasheet 2.5 m CEP), vertical +-1 m
# (95 %, sigma 0.5 m; SIH +-0.85 m), varying over tens of seconds; wind 4 m/s mean with 25 %
# turbulence intensity (low-altitude Dryden / MIL-F-8785C magnitudes).
REALISTIC_VEHICLE = VehicleWorld(xy_bias_std=0.8, xy_bias_tau_s=60.0, z_bias_std=0.5, z_bias_tau_s=30.0,
                                 wind_speed=4.0, gust_std=1.0, gust_tau_s=2.0, hold_swing_std=HOLD_SWING_STD_SIH)


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str = ""
    duration_s: float = 120.0
    params: dict[str, float] = field(default_factory=dict)
    people: tuple[PersonPath, ...] = ()
    events: tuple[ScenarioEvent, ...] = ()
    perception: PerceptionConfig = PerceptionConfig()
    vehicle: VehicleWorld = VehicleWorld()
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


def _knobs(section: Any, cls: type, where: str) -> dict[str, float]:
    if not isinstance(section, dict):
        raise ScenarioError(f"{where} must be an object")
    fields = cls.__dataclass_fields__
    bad = set(section) - set(fields)
    if bad:
        raise ScenarioError(f"{where}: unknown {where.rsplit(' ', 1)[-1]} keys {sorted(bad)} (known: {sorted(fields)})")
    return {k: _number(v, f"{where}.{k}", minimum=0) for k, v in section.items()}


def scenario_from_dict(body: Any, *, source: str = "<memory>") -> Scenario:
    if not isinstance(body, dict) or not isinstance(body.get("name"), str):
        raise ScenarioError(f"{source}: a scenario is a JSON object with a 'name'")
    known = {"name", "description", "duration_s", "params", "people", "events", "perception",
             "battery", "waypoints", "expect", "vehicle"}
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
        seek = person.get("seek")
        if seek not in (None, "spot", "vehicle"):
            raise ScenarioError(f"{where}.seek: expected 'spot' or 'vehicle', got {seek!r}")
        absent = person.get("absent_until_trigger", False)
        if not isinstance(absent, bool):
            raise ScenarioError(f"{where}.absent_until_trigger: expected true or false, got {absent!r}")
        people.append(PersonPath(pid, tuple(pts), str(person.get("start_on", "start")), seek,
                                 _number(person.get("speed", 1.2), f"{where}.speed", minimum=0),
                                 _number(person.get("seek_after_s", 0.0), f"{where}.seek_after_s", minimum=0),
                                 absent, _number(person["seek_for_s"], f"{where}.seek_for_s", minimum=0)
                                 if "seek_for_s" in person else math.inf))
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
    perception_cfg = PerceptionConfig(**_knobs(perception, PerceptionConfig, f"{source}: perception"))
    vehicle_cfg = VehicleWorld(**_knobs(body.get("vehicle", {}), VehicleWorld, f"{source}: vehicle"))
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
                    perception=perception_cfg, vehicle=vehicle_cfg,
                    battery=_number(body.get("battery", 1.0), f"{source}: battery", minimum=0),
                    waypoints=tuple(waypoints), expect=dict(expect), source=source)


def px4_options(vehicle: VehicleWorld) -> dict[str, Any]:
    """``Px4Model`` keyword arguments for a scenario's estimate error and wind."""
    from panodock.harness.px4.dynamics import WindConfig
    from panodock.harness.px4.estimator import EstimatorNoise

    options: dict[str, Any] = {}
    if vehicle.drifts:
        options["noise"] = EstimatorNoise(vehicle.xy_bias_std, vehicle.xy_bias_tau_s, vehicle.z_bias_std,
                                          vehicle.z_bias_tau_s, vehicle.position_std, vehicle.velocity_std,
                                          hold_swing_std=vehicle.hold_swing_std)
    if vehicle.windy:
        options["wind"] = WindConfig(vehicle.wind_speed, vehicle.wind_dir_deg, vehicle.gust_std, vehicle.gust_tau_s,
                                     vehicle.drag)
    return options
