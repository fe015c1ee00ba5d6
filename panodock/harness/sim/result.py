"""What one closed-loop run produced: outcome, touchdown, states, violations, and the tracks."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class Track:
    t: list[float] = field(default_factory=list)
    vehicle: list[tuple[float, float, float]] = field(default_factory=list)  # local NED, truth
    people: list[list[tuple[int, float, float]]] = field(default_factory=list)  # local N/E, truth
    state: list[str] = field(default_factory=list)
    believed: list[tuple[float, float, float] | None] = field(default_factory=list)  # the mission's, local NED


@dataclass
class SimResult:
    scenario: str
    outcome: str
    touchdown: tuple[float, float] | None
    min_person_distance_at_touchdown: float | None
    states: list[str]
    violations: list[str]
    sim_s: float
    wall_s: float
    pad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    target_spot: tuple[float, float] | None = None
    alpha: float = 1.0
    r_scan: float = 3.0
    r_search: float = 1.0
    r_danger: float = 0.5
    events: list[dict[str, Any]] = field(default_factory=list)
    track: Track = field(default_factory=Track)
    link_stats: dict[str, Any] = field(default_factory=dict)
    truth_touchdown: tuple[float, float] | None = None  # the first true ground contact, pad frame
    truth_touchdown_error_m: float | None = None  # its true distance from the spot the descent aimed at
    touchdown_estimate_error_m: float | None = None  # where the air unit believed it was then, off the truth
    touchdown_t: float | None = None  # seconds from the run's start to the first true ground contact
    fcu: str = "simulated"  # "simulated", "px4-sitl" (a fresh real PX4) or "external"
    advisories: list[str] = field(default_factory=list)  # the judge's findings that are not breaches

    def to_json(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "outcome": self.outcome,
            "touchdown": None if self.touchdown is None else {"x": round(self.touchdown[0], 3),
                                                              "y": round(self.touchdown[1], 3)},
            "min_person_distance_at_touchdown": None if self.min_person_distance_at_touchdown is None
            else round(self.min_person_distance_at_touchdown, 3),
            "states": self.states,
            "violations": self.violations,
            "advisories": self.advisories,
            "sim_s": round(self.sim_s, 2),
            "wall_s": round(self.wall_s, 2),
            "target_spot": None if self.target_spot is None else {"x": round(self.target_spot[0], 3),
                                                                  "y": round(self.target_spot[1], 3)},
            "alpha": self.alpha,
            "fcu": self.fcu,
            "truth_touchdown": None if self.truth_touchdown is None else {"x": round(self.truth_touchdown[0], 3),
                                                                          "y": round(self.truth_touchdown[1], 3)},
            "truth_touchdown_error_m": None if self.truth_touchdown_error_m is None
            else round(self.truth_touchdown_error_m, 3),
            "touchdown_estimate_error_m": None if self.touchdown_estimate_error_m is None
            else round(self.touchdown_estimate_error_m, 3),
            "touchdown_t": None if self.touchdown_t is None else round(self.touchdown_t, 2),
            "link": self.link_stats,
        }


# "On the pad / on the spot" for the simulated PX4: its hold swings about the setpoint as PX4 SITL's
# does (estimator.HoldSwing, 0.25 m per axis, 8 s), and the built-in scenarios on seeds 0-2 touched
# down 0.29-0.79 m from the aim (0.05-0.5 m before the swing was modelled). Real PX4: TOUCHDOWN_TOLERANCE_M
# in real_px4. Pad or spot is told apart by the states and the chosen spot, not by this distance.
SIM_TOUCHDOWN_TOLERANCE_M = 0.9


def expectation_problems(result: SimResult, expect: dict[str, Any], *,
                         pad_tolerance: float = SIM_TOUCHDOWN_TOLERANCE_M) -> list[str]:
    """Where a run differs from its scenario's ``expect`` block (empty when it matches)."""
    problems = []
    if "outcome" in expect and result.outcome != expect["outcome"]:
        problems.append(f"outcome {result.outcome!r}, expected {expect['outcome']!r}")
    where = expect.get("touchdown", "any")
    if where is None and result.touchdown is not None:
        problems.append(f"touched down at {result.touchdown}, expected no touchdown")
    if where in ("pad", "spot") and result.touchdown is None:
        problems.append(f"no touchdown, expected one at the {where}")
    if where == "pad" and result.touchdown is not None:
        off = ((result.touchdown[0] - result.pad[0]) ** 2 + (result.touchdown[1] - result.pad[1]) ** 2) ** 0.5
        if off > pad_tolerance:
            problems.append(f"touched down {off:.2f} m from the pad, expected on it")
    if where == "spot":
        if result.target_spot is None:
            problems.append("no emergency spot was chosen")
        elif result.touchdown is not None:
            off = ((result.touchdown[0] - result.target_spot[0]) ** 2 + (result.touchdown[1] - result.target_spot[1]) ** 2) ** 0.5
            if off > pad_tolerance:
                problems.append(f"touched down {off:.2f} m from the chosen spot")
    for state in expect.get("states_include", []):
        if state not in result.states:
            problems.append(f"state {state} never entered (states: {result.states})")
    for state in expect.get("states_exclude", []):
        if state in result.states:
            problems.append(f"state {state} entered, expected not")
    return problems
