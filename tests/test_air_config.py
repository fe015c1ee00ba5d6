"""The air unit refuses configurations that cannot fly, and reads waypoint files carefully."""

from __future__ import annotations

import json

import pytest

from air.mission_config import MissionConfig
from air.parameters import AIR_PARAMS
from air.preflight import configuration_problems
from air.waypoints import WaypointError, load_waypoints

PX4_DEFAULTS = {"COM_OF_LOSS_T": 1.0, "MPC_LAND_SPEED": 0.7, "COM_OBL_RC_ACT": 5}


def test_defaults_fly():
    assert configuration_problems(AIR_PARAMS.defaults(), PX4_DEFAULTS) == []


def test_setpoint_period_too_long_for_px4_offboard_loss():
    values = AIR_PARAMS.defaults() | {"PDA_SP_RATE": 10.0}
    problems = configuration_problems(values, {"COM_OF_LOSS_T": 0.2, "COM_OBL_RC_ACT": 5})
    assert len(problems) == 1 and "COM_OF_LOSS_T 0.2 s" in problems[0] and "100 ms" in problems[0]
    assert "did not report COM_OF_LOSS_T" in configuration_problems(AIR_PARAMS.defaults(), {})[0]


@pytest.mark.parametrize("action", [0, 1, 2, 3, 4])
def test_offboard_loss_must_make_px4_hold(action):
    (problem,) = configuration_problems(AIR_PARAMS.defaults(), PX4_DEFAULTS | {"COM_OBL_RC_ACT": action})
    assert f"COM_OBL_RC_ACT is {action}, not 5 (Hold)" in problem
    (missing,) = configuration_problems(AIR_PARAMS.defaults(), {"COM_OF_LOSS_T": 1.0})
    assert "did not report COM_OBL_RC_ACT" in missing


@pytest.mark.parametrize("action", [0, 1, 3])
def test_battery_failsafe_must_land_where_the_vehicle_waits(action):
    (problem,) = configuration_problems(AIR_PARAMS.defaults(), PX4_DEFAULTS | {"COM_LOW_BAT_ACT": action})
    assert problem == (f"COM_LOW_BAT_ACT is {action}, not 2 (Land): at the critical battery level PX4 would not land "
                       "where the vehicle waits (Return flies to the pad, where the people are, and lands there blind); "
                       "set COM_LOW_BAT_ACT to 2")
    assert configuration_problems(AIR_PARAMS.defaults(), PX4_DEFAULTS | {"COM_LOW_BAT_ACT": 2}) == []


def test_search_radius_beyond_scan_radius_is_refused():
    values = AIR_PARAMS.defaults() | {"PDA_R_SEARCH": 4.0}
    assert "r_l <= r_s" in configuration_problems(values, PX4_DEFAULTS)[0]


def test_mission_config_maps_every_parameter():
    config = MissionConfig.from_params(AIR_PARAMS.defaults() | {"PDA_ALPHA": 2.0}, pad_position=(1.0, 2.0, 0.0))
    assert (config.alpha, config.r_scan, config.hover_timeout_s, config.pad_position) == (2.0, 3.0, 15.0, (1.0, 2.0, 0.0))


def test_waypoints_from_csv_and_qgc_plan(tmp_path):
    csv_file = tmp_path / "wp.csv"
    csv_file.write_text("north,east,down\n# a comment\n3,0,-2.5\n0,0,-2.5\n")
    assert load_waypoints(csv_file) == ((3.0, 0.0, -2.5), (0.0, 0.0, -2.5))
    plan = tmp_path / "m.plan"
    plan.write_text(json.dumps({"mission": {"items": [
        {"command": 22, "frame": 1, "params": [0, 0, 0, 0, 0, 0, -2]},
        {"command": 16, "frame": 1, "params": [0, 0, 0, 0, 4, 1, -3]}]}}))
    assert load_waypoints(plan) == ((4.0, 1.0, -3.0),)
    plan.write_text(json.dumps({"mission": {"items": [{"command": 16, "frame": 3, "params": [0] * 7}]}}))
    with pytest.raises(WaypointError, match="frame 3"):
        load_waypoints(plan)
    csv_file.write_text("3,zero,-2\n")
    with pytest.raises(WaypointError, match=f"{csv_file}:1"):
        load_waypoints(csv_file)
