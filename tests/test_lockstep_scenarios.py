"""Every built-in scenario through the single-thread lockstep loop (same FSM, optimizer, PX4 model
and pad world as the socket closed loop), and a small Monte Carlo batch, judged by the independent
judge: outcomes, and no breach but the documented findings."""

from __future__ import annotations

import math

import pytest

from air.mission import Mission
from panodock.harness.sim.lockstep_loop import run_lockstep
from panodock.harness.sim.monte_carlo import run_monte_carlo
from panodock.harness.sim.pad_world import PadWorld
from panodock.harness.sim.result import expectation_problems
from panodock.harness.sim.scenario import builtin_names, load_scenario


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_scenario_meets_its_expectation(name):
    scenario = load_scenario(name)
    result = run_lockstep(scenario, seed=0, mission_factory=Mission)
    assert result.violations == [], result.violations
    assert expectation_problems(result, scenario.expect) == []


def test_alpha_moves_the_spot_away_from_the_person_nearest_the_pad():
    scenario = load_scenario("two_people_alpha")
    distances = []
    for alpha in (0.0, 1.0, 2.0):
        scenario_a = scenario.__class__(**{**scenario.__dict__, "params": {"PDA_ALPHA": alpha}})
        result = run_lockstep(scenario_a, seed=0, mission_factory=Mission)
        spot = result.target_spot
        distances.append(((spot[0] - 0.9) ** 2 + spot[1] ** 2) ** 0.5)
    assert distances[0] < distances[1] < distances[2]


def test_left_to_px4_the_critical_battery_failsafe_lands_on_the_person_the_take_back_lands_away_from():
    scenario = load_scenario("critical_battery")
    left = scenario.__class__(**{**scenario.__dict__, "params": {"PDA_BAT_TAKEBACK": 0}})
    result = run_lockstep(left, seed=0, mission_factory=Mission)
    assert result.outcome == "pilot" and result.states[-1] == "PILOT"
    assert [v.split(":")[0] for v in result.violations] == ["prop_exposure", "descent_in_zone", "touchdown_near_person"]
    taken = run_lockstep(scenario, seed=0, mission_factory=Mission)
    assert taken.outcome == "landed" and "PILOT" not in taken.states and taken.violations == []
    assert taken.min_person_distance_at_touchdown > 2.0


def test_small_monte_carlo_batch_breaks_no_rule():
    report = run_monte_carlo(24, seed=7, algorithm="ours", workers=1)
    assert report["runs"] == 24 and report["crashed"] == 0
    # the easy world: runs with someone within r_s at the start wait on the ground and refuse
    assert report["by_rule"] == {} and report["liveness_failures"] == 0 and report["safety_violations"] == 0
    assert report["landed"] + report["holding"] + report["pilot"] + report["aborted"] == 24


def test_the_world_is_a_parameter():
    made = []

    def world_factory(scenario, *, seed):
        made.append((scenario.name, seed))
        return PadWorld(scenario, seed=seed)

    scenario = load_scenario("person_leaves")
    injected = run_lockstep(scenario, seed=3, mission_factory=Mission, world_factory=world_factory)
    default = run_lockstep(scenario, seed=3, mission_factory=Mission)
    assert made == [("person_leaves", 3)]
    assert (injected.states, injected.touchdown, injected.events) == (default.states, default.touchdown, default.events)


def test_a_blind_pad_lands_at_the_pad_and_the_monitor_measures_the_true_person():
    """Perception is a parameter: a pad that reports nobody lets the FSM land on the pad at once,
    and the safety monitor, which sees the world's true people, measures the person (who walked in
    to stand at (1.5, 0)) from the TRUE touchdown, wherever PX4's estimate error put it."""
    result = run_lockstep(load_scenario("person_stays"), seed=0, mission_factory=Mission,
                          perception=lambda world: (lambda t: ()))
    assert "HOVER" not in result.states and result.outcome == "landed" and result.target_spot is None
    true_distance = math.dist(result.touchdown, (1.5, 0.0))
    assert result.min_person_distance_at_touchdown == pytest.approx(true_distance, abs=1e-6)
    assert math.hypot(*result.touchdown) < 0.6  # on the pad, within PX4's estimate error
