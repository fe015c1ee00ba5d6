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


@pytest.mark.parametrize(("name", "seed"), [("clear", 0), ("person_stays", 2)])
def test_with_the_fix_the_true_touchdown_is_on_the_spot_and_without_it_the_drift_is(name, seed):
    with_fix, without = _fly(name, seed, 1), _fly(name, seed, 0)
    assert with_fix.outcome == without.outcome == "landed"
    assert with_fix.violations == [] and without.violations == []
    assert with_fix.truth_touchdown_error_m < 0.1
    assert without.truth_touchdown_error_m > 0.8
