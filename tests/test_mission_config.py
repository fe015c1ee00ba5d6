"""One path from a parameter to the mission: ``MissionConfig.from_params`` against the parameter table,
and the rules between parameters, checked once (preflight and the configuration use the same rules)."""

from __future__ import annotations

import dataclasses

import pytest

from air.mission_config import MissionConfig
from air.parameters import AIR_PARAMS, cross_parameter_problems
from air.preflight import configuration_problems

# Written out here, not read from the code under test: the field each parameter sets.
TABLE = {
    "r_scan": "PDA_R_SCAN",
    "r_search": "PDA_R_SEARCH",
    "r_danger": "PDA_R_DANGER",
    "danger_margin": "PDA_R_MARGIN",
    "alpha": "PDA_ALPHA",
    "hover_timeout_s": "PDA_HOVER_TMO",
    "clear_dwell_s": "PDA_CLEAR_DWELL",
    "takeoff_alt": "PDA_TKO_ALT",
    "prelanding_alt": "PDA_PRELAND_ALT",
    "retreat_alt": "PDA_RETREAT_ALT",
    "waypoint_radius": "PDA_WP_RADIUS",
    "waypoint_vradius": "PDA_WP_VRAD",
    "battery_low_fraction": "PDA_BAT_LOW",
    "unknown_lowbat_action": "PDA_UNK_LOWBAT",
    "descent_speed": "PDA_DESC_SPEED",
    "offboard_retries": "PDA_OFFB_RETRY",
    "offboard_backoff_s": "PDA_OFFB_BACKOFF",
    "command_timeout_s": "PDA_CMD_TMO",
    "takeoff_clear_s": "PDA_TKO_CLEAR",
    "takeoff_wait_s": "PDA_TKO_WAIT",
    "takeoff_horizon_s": "PDA_TKO_HORIZON",
    "accuracy_k": "PDA_ACC_K",
    "default_accuracy": "PDA_ACC_DEF",
    "replan_max": "PDA_REPLAN_MAX",
    "emergency_search_max": "PDA_EMRG_RMAX",
    "perception_accuracy": "PDA_PERC_ACC",
    "fast_descent": "PDA_DESC_FAST",
    "battery_takeback": "PDA_BAT_TAKEBACK",
}
FROM_THE_CALLER = ("pad_position", "waypoints")
NO_PARAMETER = {"stream_warmup_s": 1.2, "land_detector_vz_max": 0.25, "replan_interval_s": 1.0, "hidden_hold_s": 5.0,
                "danger_threshold": 300}
PX4_DEFAULTS = {"COM_OF_LOSS_T": 1.0, "MPC_LAND_SPEED": 0.7, "COM_OBL_RC_ACT": 5}


def test_from_params_of_the_defaults_is_the_parameter_table_field_by_field() -> None:
    config = MissionConfig.from_params(AIR_PARAMS.defaults(), pad_position=(1.0, 2.0, 0.0),
                                       waypoints=((3.0, 0.0, -2.5),))
    for field, name in TABLE.items():
        assert getattr(config, field) == AIR_PARAMS[name].default, field
        assert type(getattr(config, field)) is (int if AIR_PARAMS[name].type == "int32" else float), field
    assert config.retreat_offset == (AIR_PARAMS["PDA_RETREAT_N"].default, AIR_PARAMS["PDA_RETREAT_E"].default)
    assert config.pad_position == (1.0, 2.0, 0.0) and config.waypoints == ((3.0, 0.0, -2.5),)
    for field, value in NO_PARAMETER.items():
        assert getattr(config, field) == value, field
    every = {f.name for f in dataclasses.fields(MissionConfig)}
    assert every == set(TABLE) | {"retreat_offset"} | set(FROM_THE_CALLER) | set(NO_PARAMETER)


def test_a_field_a_parameter_sets_has_no_default_of_its_own() -> None:
    for f in dataclasses.fields(MissionConfig):
        if f.name in TABLE or f.name in ("retreat_offset", "pad_position"):
            assert f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING, f.name
    with pytest.raises(TypeError):
        MissionConfig()  # type: ignore[call-arg]


def test_every_parameter_reaches_its_field() -> None:
    changed = {"PDA_R_SCAN": 4.0, "PDA_R_SEARCH": 1.5, "PDA_R_DANGER": 0.75, "PDA_R_MARGIN": 0.125, "PDA_ALPHA": 2.0,
               "PDA_HOVER_TMO": 20.0, "PDA_CLEAR_DWELL": 2.0, "PDA_TKO_ALT": 3.0, "PDA_PRELAND_ALT": 1.5,
               "PDA_RETREAT_ALT": 3.5, "PDA_WP_RADIUS": 0.25, "PDA_WP_VRAD": 0.35, "PDA_BAT_LOW": 0.25, "PDA_UNK_LOWBAT": 1,
               "PDA_DESC_SPEED": 0.75, "PDA_OFFB_RETRY": 3, "PDA_OFFB_BACKOFF": 2.0, "PDA_CMD_TMO": 2.5,
               "PDA_TKO_CLEAR": 2.0, "PDA_TKO_WAIT": 30.0, "PDA_TKO_HORIZON": 3.0, "PDA_ACC_K": 1.5,
               "PDA_ACC_DEF": 0.5, "PDA_REPLAN_MAX": 2, "PDA_EMRG_RMAX": 2.5, "PDA_RETREAT_N": 1.0, "PDA_RETREAT_E": -2.0,
               "PDA_PERC_ACC": 0.25, "PDA_DESC_FAST": 1.25, "PDA_BAT_TAKEBACK": 0}
    assert all(AIR_PARAMS.defaults()[name] != value for name, value in changed.items())
    config = MissionConfig.from_params(AIR_PARAMS.defaults() | changed, pad_position=None)
    for field, name in TABLE.items():
        assert getattr(config, field) == changed[name], field
    assert config.retreat_offset == (1.0, -2.0) and config.pad_position is None and config.waypoints == ()


def test_cross_parameter_rules_are_checked_once_for_preflight_and_the_configuration() -> None:
    defaults = AIR_PARAMS.defaults()
    assert cross_parameter_problems(defaults) == []
    broken = {"PDA_R_SEARCH": 4.0, "PDA_R_DANGER": 3.0, "PDA_PRELAND_ALT": 3.0, "PDA_FEED_TMO": 5.0,
              "PDA_HOVER_TMO": 4.0}
    problems = cross_parameter_problems(defaults | broken)
    assert len(problems) == 4
    assert "(r_l <= r_s)" in problems[0] and "PDA_R_DANGER 3 m must be below PDA_R_SCAN 3 m" == problems[1]
    assert "retreating would descend" in problems[2] and "PDA_FEED_TMO" in problems[3]
    assert configuration_problems(defaults | broken, PX4_DEFAULTS) == problems
    with pytest.raises(ValueError, match="MissionConfig prelanding_alt/retreat_alt: PDA_PRELAND_ALT"):
        MissionConfig.from_params(defaults | {"PDA_PRELAND_ALT": 3.0}, pad_position=None)
    with pytest.raises(ValueError, match="MissionConfig r_danger/r_scan: PDA_R_DANGER"):
        MissionConfig.from_params(defaults | {"PDA_R_DANGER": 3.0}, pad_position=None)
    # the feed timeout is not the mission's: a configuration is checked for what it holds
    MissionConfig.from_params(defaults | {"PDA_FEED_TMO": 5.0, "PDA_HOVER_TMO": 4.0}, pad_position=None)


def test_a_partial_set_of_values_is_checked_for_what_it_holds() -> None:
    assert cross_parameter_problems({}) == []
    assert cross_parameter_problems({"PDA_R_SEARCH": 4.0}) == []
    assert len(cross_parameter_problems({"PDA_R_SEARCH": 4.0, "PDA_R_SCAN": 3.0})) == 1
