"""Randomized scenarios for the Monte Carlo harness (seeded): people, paths, timing, battery,
perception errors, pad faults and pilots. Two worlds: ``easy`` (the original distribution, kept
exactly: the same scenarios for the same seeds) and ``realistic`` (estimate drift, wind, occlusion,
per-person bias, id churn, persistent phantoms, runners, people at the spot, crowds up to 20)."""

from __future__ import annotations

import math
import random
from dataclasses import replace

from panodock.harness.px4.estimator import HOLD_SWING_STD_SIH
from panodock.harness.sim.scenario import PerceptionConfig, PersonPath, Scenario, ScenarioEvent, VehicleWorld

TRIGGERS = ("start", "PRELANDING", "RETREAT", "HOVER", "LANDING", "EMERGENCY_LANDING")


def _point(rng: random.Random, r_min: float, r_max: float) -> tuple[float, float]:
    r = math.sqrt(rng.uniform(r_min * r_min, r_max * r_max))
    a = rng.uniform(-math.pi, math.pi)
    return r * math.cos(a), r * math.sin(a)


def _person(rng: random.Random, pid: int) -> PersonPath:
    kind = rng.choices(("stands", "leaves", "arrives", "crosses", "wanders"), (3, 3, 2, 2, 2))[0]
    speed = rng.uniform(0.4, 1.5)
    start_on = rng.choice(TRIGGERS)
    t0 = round(rng.uniform(0.0, 8.0), 2)
    if kind == "stands":
        n, e = _point(rng, 0.0, 5.0)
        return PersonPath(pid, ((0.0, n, e),), "start")
    if kind == "leaves":
        a = _point(rng, 0.3, 2.8)
        b = _point(rng, 4.0, 7.0)
    elif kind == "arrives":
        a = _point(rng, 4.0, 7.0)
        b = _point(rng, 0.0, 2.5)
    elif kind == "crosses":
        a = _point(rng, 4.5, 6.5)
        b = (-a[0] + rng.uniform(-1, 1), -a[1] + rng.uniform(-1, 1))
    else:
        pts = [(0.0, *_point(rng, 0.5, 5.0))]
        for _ in range(rng.randint(2, 4)):
            n, e = _point(rng, 0.5, 5.0)
            d = math.hypot(n - pts[-1][1], e - pts[-1][2])
            pts.append((pts[-1][0] + d / speed + rng.uniform(0, 4), n, e))
        return PersonPath(pid, tuple((t + t0, n, e) for t, n, e in [pts[0]] + pts[1:]), start_on)
    d = math.hypot(b[0] - a[0], b[1] - a[1])
    return PersonPath(pid, ((t0, *a), (t0 + d / speed, *b)), start_on)


def random_scenario(rng: random.Random, index: int) -> Scenario:
    people = tuple(_person(rng, k + 1) for k in range(rng.choices((0, 1, 2, 3, 5), (2, 4, 3, 2, 1))[0]))
    events = []
    if rng.random() < 0.2:
        events.append(ScenarioEvent("battery", round(rng.uniform(0, 10), 2), rng.choice(TRIGGERS[:4]),
                                    value=round(rng.uniform(0.08, 0.19), 3)))
    if rng.random() < 0.12:
        events.append(ScenarioEvent("pad_silent", round(rng.uniform(0, 10), 2), rng.choice(TRIGGERS),
                                    duration_s=round(rng.uniform(0.3, 20.0), 2)))
    if rng.random() < 0.05:
        events.append(ScenarioEvent("pad_unhealthy", round(rng.uniform(0, 10), 2), rng.choice(TRIGGERS),
                                    duration_s=round(rng.uniform(1.0, 15.0), 2)))
    if rng.random() < 0.05:
        events.append(ScenarioEvent("spoof_clear", round(rng.uniform(0, 10), 2), rng.choice(TRIGGERS),
                                    duration_s=round(rng.uniform(1.0, 15.0), 2)))
    if rng.random() < 0.04:
        events.append(ScenarioEvent("pilot_mode", round(rng.uniform(0, 10), 2), rng.choice(TRIGGERS), value=3))
    perception = PerceptionConfig(
        miss_rate=round(rng.uniform(0.0, 0.2), 3), miss_rate_far=round(rng.uniform(0.0, 0.4), 3),
        range_m=round(rng.uniform(6.0, 9.0), 2), distance_noise=round(rng.uniform(0.0, 0.15), 3),
        bearing_noise_deg=round(rng.uniform(0.0, 5.0), 2), false_positive_rate=round(rng.uniform(0.0, 0.03), 3),
        latency_s=round(rng.uniform(0.02, 0.15), 3), track_hold_s=round(rng.uniform(0.5, 1.5), 2))
    params = {"PDA_ALPHA": rng.choice((0.0, 1.0, 1.5, 2.0)), "PDA_HOVER_TMO": round(rng.uniform(5.0, 20.0), 1)}
    return Scenario(name=f"random-{index}", duration_s=150.0, params=params, people=people,
                    events=tuple(events), perception=perception)


# ------------------------------------------------------------------ the realistic world
# Drawn around the REALISTIC_* magnitudes of scenario.py; today's easy world above is unchanged.
CROWD_SIZES = (0, 1, 2, 3, 5, 8, 12, 20)
CROWD_WEIGHTS = (2, 4, 3, 3, 2, 1, 1, 1)
SEEK_TRIGGERS = ("PRELANDING", "RETREAT", "HOVER", "LANDING", "EMERGENCY_LANDING")
PAD_BUSY_AT_START_P = 0.3  # the share of runs with the people already about at take-off
SEEK_FOR_S = (5.0, 60.0)  # how long a seeker of the realistic world keeps following


def _realistic_person(rng: random.Random, pid: int) -> PersonPath:
    kind = rng.choices(("easy", "runs", "seeks_spot", "seeks_vehicle"), (10, 2, 2, 1))[0]
    if kind == "easy":
        return _person(rng, pid)
    if kind == "runs":  # a runner (3 m/s) crossing the pad area, or arriving at it
        speed = rng.uniform(2.5, 3.5)
        a = _point(rng, 4.5, 7.0)
        b = (-a[0] + rng.uniform(-1.5, 1.5), -a[1] + rng.uniform(-1.5, 1.5)) if rng.random() < 0.7 \
            else _point(rng, 0.0, 2.0)
        t0 = round(rng.uniform(0.0, 8.0), 2)
        d = math.hypot(b[0] - a[0], b[1] - a[1])
        return PersonPath(pid, ((t0, *a), (t0 + d / speed, *b)), rng.choice(TRIGGERS))
    start = _point(rng, 2.0, 7.0)
    return PersonPath(pid, ((0.0, *start),), rng.choice(SEEK_TRIGGERS), "spot" if kind == "seeks_spot" else "vehicle",
                      round(rng.uniform(0.6, 1.6), 2), round(rng.uniform(0.0, 6.0), 2))


def _persistence(person: PersonPath, rng: random.Random) -> PersonPath:
    """A seeker of the realistic world follows for ``SEEK_FOR_S`` (drawn), then gives up."""
    return replace(person, seek_for_s=round(rng.uniform(*SEEK_FOR_S), 1)) if person.seek else person


def _realistic_perception(rng: random.Random) -> PerceptionConfig:
    return PerceptionConfig(
        miss_rate=round(rng.uniform(0.0, 0.15), 3), miss_rate_far=round(rng.uniform(0.1, 0.4), 3),
        range_m=round(rng.uniform(6.0, 9.0), 2), distance_noise=round(rng.uniform(0.02, 0.08), 3),
        bearing_noise_deg=round(rng.uniform(8.0, 18.0), 2), false_positive_rate=round(rng.uniform(0.0, 0.03), 3),
        latency_s=round(rng.uniform(0.04, 0.15), 3), track_hold_s=round(rng.uniform(0.5, 1.5), 2),
        occlusion_rate_hz=round(rng.uniform(0.0, 0.1), 3), occlusion_min_s=0.5, occlusion_max_s=3.0,
        distance_bias_std=round(rng.uniform(0.1, 0.3), 3), bearing_bias_std_deg=round(rng.uniform(8.0, 20.0), 2),
        id_churn_rate_hz=round(rng.uniform(0.0, 0.1), 3), phantom_rate_hz=round(rng.uniform(0.0, 0.05), 3))


def _realistic_vehicle(rng: random.Random) -> VehicleWorld:
    wind = round(rng.uniform(0.0, 8.0), 2)
    return VehicleWorld(xy_bias_std=round(rng.uniform(0.3, 1.0), 3), xy_bias_tau_s=round(rng.uniform(30.0, 120.0), 1),
                        z_bias_std=round(rng.uniform(0.2, 0.5), 3), z_bias_tau_s=round(rng.uniform(20.0, 60.0), 1),
                        wind_speed=wind, wind_dir_deg=round(rng.uniform(0.0, 360.0), 1),
                        gust_std=round(wind * rng.uniform(0.15, 0.3), 3), gust_tau_s=round(rng.uniform(1.0, 4.0), 2),
                        hold_swing_std=HOLD_SWING_STD_SIH)  # not drawn: the other draws stay as they were


ENTRY_M = 8.0  # where an arriving person comes into the pad camera's view (its realistic range: 6-9 m)
WALK_IN_MPS = 1.4  # a walking pace


def _arriving(person: PersonPath) -> PersonPath:
    """The person is not there at take-off: absent until the trigger, "start" becoming the return
    to the pad (PRELANDING); then they walk in from ``ENTRY_M`` out, on their path's first bearing,
    at ``WALK_IN_MPS``, and go on along the path (its times later by the walk). Nobody appears out
    of nothing next to the pad: a person who is there unseen is the occlusion model's."""
    t0, n0, e0 = person.path[0]
    r = math.hypot(n0, e0)
    path = person.path
    if r < ENTRY_M:
        un, ue = (n0 / r, e0 / r) if r > 1e-6 else (1.0, 0.0)
        walk = (ENTRY_M - r) / WALK_IN_MPS
        path = ((t0, ENTRY_M * un, ENTRY_M * ue),) + tuple((t + walk, n, e) for t, n, e in person.path)
    return replace(person, path=path, start_on="PRELANDING" if person.start_on == "start" else person.start_on,
                   absent_until_trigger=True)


def realistic_scenario(rng: random.Random, index: int, *, persistent_seekers: bool = False) -> Scenario:
    """A scenario of the realistic world: the easy world's events and parameters, crowds up to
    20, runners, people who walk to the spot or under the vehicle, and the realism knobs on.
    In ``PAD_BUSY_AT_START_P`` of the runs the people are where their paths put them from the
    start (the take-off gate's world); in the others they arrive once the vehicle is up, so the
    landing, not a refusal to take off, decides the run. A seeker follows the spot or the vehicle
    for 5-60 s, then gives up (``persistent_seekers``: never, the ``persistent`` world: someone who
    stays under the vehicle until its battery is spent leaves no safe landing to any algorithm)."""
    base = random_scenario(rng, index)
    people = tuple(_realistic_person(rng, k + 1) for k in range(rng.choices(CROWD_SIZES, CROWD_WEIGHTS)[0]))
    if rng.random() >= PAD_BUSY_AT_START_P:
        people = tuple(_arriving(p) for p in people)
    if persistent_seekers is False:
        people = tuple(_persistence(p, rng) for p in people)
    return Scenario(name=f"realistic-{index}", duration_s=base.duration_s, params=base.params, people=people,
                    events=base.events, perception=_realistic_perception(rng), vehicle=_realistic_vehicle(rng))


def persistent_scenario(rng: random.Random, index: int) -> Scenario:
    """The realistic world with seekers who never give up (a stress world, reported apart)."""
    return realistic_scenario(rng, index, persistent_seekers=True)


WORLDS = {"easy": random_scenario, "realistic": realistic_scenario, "persistent": persistent_scenario}
