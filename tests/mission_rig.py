"""A mission on a fake clock, for the mission tests (times chosen exact in binary): the vehicle it is
fed, the usual ways into each state, stand-in solvers, and configurations from the parameter table."""

from __future__ import annotations

import dataclasses
from typing import Any

from air.landing_optimizer import LandingProblem, LandingSolution
from air.mission import Mission
from air.mission_config import MissionConfig
from air.mission_types import CommandKind, Decision, FeedSnapshot, Person, State, VehicleSnapshot
from air.parameters import AIR_PARAMS

OFF, ARM, DISARM, LAND = CommandKind.SET_OFFBOARD, CommandKind.ARM, CommandKind.DISARM, CommandKind.LAND_HERE
CLEAR = FeedSnapshot(True, "")
UNKNOWN = FeedSnapshot(False, "stale (0.8 s old)")
PRELAND = (0.0, 0.0, -1.0)
RETREAT_PT = (0.0, 0.0, -2.5)


def people(*points: tuple[float, float], seq: int | None = None) -> FeedSnapshot:
    return FeedSnapshot(True, "", tuple(Person(n, e, track_id=i + 1) for i, (n, e) in enumerate(points)), frame_seq=seq)


class Rig:
    """A mission and the vehicle state it is fed; ``step`` sets fields, then steps at time ``t``."""

    def __init__(self, mission: Any) -> None:
        self.m = mission
        self.pos: tuple[float, float, float] | None = (0.0, 0.0, 0.0)
        self.armed, self.mode, self.sub, self.landed = False, 4, 3, 1
        self.connected, self.battery, self.low = True, 0.9, False
        self.charge = 0  # MAV_BATTERY_CHARGE_STATE (0: not reported)
        self.vel: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.hacc: float | None = None
        self.vacc: float | None = None

    def step(self, t: float, feed: FeedSnapshot = CLEAR, **fields: Any) -> Decision:
        for name, value in fields.items():
            assert hasattr(self, name), name
            setattr(self, name, value)
        snapshot = VehicleSnapshot(t, self.connected, self.armed, self.mode, self.sub, self.landed, self.pos,
                                   self.vel, self.battery, self.low, horizontal_accuracy=self.hacc,
                                   vertical_accuracy=self.vacc, battery_charge_state=self.charge)
        return self.m.step(snapshot, feed)


def kinds(decision: Decision) -> list[CommandKind]:
    return [c.kind for c in decision.commands]


def causes(decision: Decision) -> list[str]:
    return [e.cause for e in decision.events]


def launch(mission: Any, feed: FeedSnapshot = CLEAR) -> Rig:
    """INIT done the plain way: TAKEOFF at t=1.5."""
    rig = Rig(mission)
    rig.step(0.0, feed)
    assert kinds(rig.step(1.25, feed)) == [OFF]
    mission.command_result(OFF, True, 1.25)
    assert kinds(rig.step(1.375, feed, mode=6, sub=0)) == [ARM]
    mission.command_result(ARM, True, 1.375)
    rig.step(1.5, feed, armed=True)
    assert mission.state is State.TAKEOFF
    return rig


def to_prelanding(mission: Any, feed: FeedSnapshot = CLEAR) -> Rig:
    """PRELANDING entered at t=2 (no waypoints); the vehicle is then put at the pre-landing point."""
    rig = launch(mission, feed)
    rig.step(2.0, feed, pos=(0.0, 0.0, -2.5), landed=2)
    assert mission.state is State.PRELANDING
    rig.pos = PRELAND
    return rig


def ok(north: float, east: float) -> LandingSolution:
    return LandingSolution(True, (north, east), 2.0, 1.5, "optimum on the search rim", 3)


NO_SAFE_POINT = "infeasible: every point of the search disc lies within r_danger of a person"


def nope(reason: str = NO_SAFE_POINT) -> LandingSolution:
    return LandingSolution(False, None, None, None, reason, 0)


class FakeSolver:
    """Returns the given solutions in turn (the last one for ever) and records the problems."""

    def __init__(self, *solutions: LandingSolution) -> None:
        self.solutions = list(solutions)
        self.problems: list[LandingProblem] = []

    def __call__(self, problem: LandingProblem) -> LandingSolution:
        self.problems.append(problem)
        return self.solutions.pop(0) if len(self.solutions) > 1 else self.solutions[0]


def hovering(mission: Mission, person: tuple[float, float] = (1.0, 0.0)) -> Rig:
    """RETREAT at t=2.125, HOVER at t=2.25 (the hover timer starts at the retreat point), the
    person still there (a step at t=2.5 too)."""
    rig = to_prelanding(mission)
    rig.step(2.125, people(person))
    assert mission.state is State.RETREAT
    rig.step(2.25, people(person), pos=RETREAT_PT)
    assert mission.state is State.HOVER
    rig.step(2.5, people(person), pos=RETREAT_PT)
    return rig


def descending_to_the_spot(mission: Mission) -> Rig:
    """Hovering, then the emergency spot (-1, 0) chosen at t=17.5 and LANDING there from t=18.0
    (from the safe height above it)."""
    rig = hovering(mission)
    rig.step(17.5, people((1.0, 0.0)))
    rig.step(18.0, people((1.0, 0.0)), pos=(-1.0, 0.0, -2.5))
    return rig


def landing_on_pad(mission: Mission) -> Rig:
    """LANDING on the pad from t=3.25 at the pre-landing point."""
    rig = to_prelanding(mission)
    rig.step(2.25)
    rig.step(3.25)
    assert mission.state is State.LANDING
    return rig


RIG_FIELDS = {"takeoff_clear_s": 0.0, "default_accuracy": 0.0, "perception_accuracy": 0.0, "hidden_hold_s": 0.0,
              "emergency_search_max": 1.0, "fast_descent": 0.0}
"""The rig's vehicle reports no accuracy and is perfect, and so are the pad's person positions (the
accuracy margin, its perception part and the safe height's extra are tested on their own), a clear feed lets it arm at once (the pre-arm dwell too), a
person no longer in the feed is gone (the memory of hidden persons too), the emergency spot
is searched within r_search only (the wider search is tested on its own), and the descent goes at
one speed all the way (its fast upper part is tested on its own)."""


def config(**fields: Any) -> MissionConfig:
    """The configuration of the parameter defaults (pad: the take-off point) with the rig's fields
    (:data:`RIG_FIELDS`), with ``fields`` changed; points count as reached within 0.2 m each way
    (the steps below are laid out for that)."""
    return dataclasses.replace(MissionConfig.from_params(AIR_PARAMS.defaults(), pad_position=None),
                               **(RIG_FIELDS | {"waypoint_radius": 0.2, "waypoint_vradius": 0.2} | fields))
