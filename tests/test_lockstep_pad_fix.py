"""The pad fix closes the loop in the lockstep simulation: PX4's frame drifts by GPS-grade error, the
pad camera's modelled fixes put the touchdown back on the spot the mission meant (seeded runs)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from air.mission import Mission
from panodock.harness.sim.lockstep_loop import run_lockstep
from panodock.harness.sim.scenario import VehicleWorld, load_scenario

GPS_DRIFT = VehicleWorld(xy_bias_std=0.8, xy_bias_tau_s=60.0)  # no wind: the estimate's error alone


def _fly(name: str, seed: int, fix: int):
    scenario = load_scenario(name)
    scenario = replace(scenario, params={**scenario.params, "PDA_FIX_EN": fix}, vehicle=GPS_DRIFT)
    return run_lockstep(scenario, seed=seed, mission_factory=Mission)


@pytest.mark.parametrize("name", ["clear", "person_stays"])
def test_with_the_fix_the_true_touchdown_is_on_the_spot_and_without_it_the_drift_is(name):
    # what is left with the fix is PX4's hold swing (0.25 m per axis, as on PX4 SITL), not the drift
    with_fix = [_fly(name, seed, 1) for seed in range(3)]
    assert all(r.outcome == "landed" and r.violations == [] for r in with_fix)
    assert max(r.truth_touchdown_error_m for r in with_fix) < 0.2
    seed = {"clear": 0, "person_stays": 2}[name]  # seeds whose drift is over 0.8 m
    without = _fly(name, seed, 0)
    assert without.outcome == "landed" and without.violations == []
    assert without.truth_touchdown_error_m > 0.8 > 4 * with_fix[seed].truth_touchdown_error_m
