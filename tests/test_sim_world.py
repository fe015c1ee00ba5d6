"""Scenario files, the simulated pad world and the safety monitor (pure, exact)."""

from __future__ import annotations

import json

import pytest

from panodock.harness.sim.pad_world import PadWorld
from panodock.harness.sim.scenario import ScenarioError, builtin_names, load_scenario, scenario_from_dict


def test_builtin_scenarios_load():
    assert {"clear", "person_leaves", "person_stays", "two_people_alpha", "low_battery", "feed_lost",
            "enters_during_descent", "pilot_takeover", "spoofed_clear"} <= set(builtin_names())
    for name in builtin_names():
        assert load_scenario(name).name == name


@pytest.mark.parametrize("body, message", [
    ({"name": "x", "people": [{"path": []}]}, "non-empty 'path'"),
    ({"name": "x", "people": [{"path": [[0, 1]]}]}, r"path\[0\]: expected \[t, north, east\]"),
    ({"name": "x", "people": [{"path": [[1, 0, 0], [0, 1, 1]]}]}, "must not decrease"),
    ({"name": "x", "events": [{"action": "explode"}]}, "'action' must be one of"),
    ({"name": "x", "perception": {"miss_rat": 0.1}}, "unknown perception keys"),
    ({"name": "x", "duration_s": "long"}, "expected a finite number"),
    ({"name": "x", "colour": "red"}, "unknown keys"),
    ({"name": "x", "expect": {"outcome": "crashed"}}, "expect.outcome"),
])
def test_bad_scenarios_are_refused_with_the_place(body, message):
    with pytest.raises(ScenarioError, match=message):
        scenario_from_dict(body, source="s.json")


def test_unreadable_scenario_file_is_reported_by_path(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ScenarioError, match=str(bad)):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="built-in: clear"):
        load_scenario(tmp_path / "missing.json")


def test_paths_start_on_a_mission_state_and_events_fire_once():
    scenario = scenario_from_dict({"name": "x", "people": [
        {"id": 4, "start_on": "HOVER", "path": [[0, 2.0, 0.0], [2, 4.0, 0.0]]}],
        "events": [{"action": "battery", "start_on": "PRELANDING", "t": 1, "value": 0.1},
                   {"action": "pad_silent", "t": 5, "duration_s": 2}]})
    world = PadWorld(scenario)
    assert world.truth(10.0) == [(4, 2.0, 0.0)]  # not hovering yet: at the first point
    world.note_state("HOVER", 10.0)
    world.note_state("HOVER", 20.0)  # only the first entry counts
    assert world.truth(11.0) == [(4, 3.0, 0.0)] and world.truth(30.0) == [(4, 4.0, 0.0)]
    assert world.due_events(3.0) == []
    world.note_state("PRELANDING", 2.0)
    assert [e.value for e in world.due_events(3.0)] == [0.1] and world.due_events(4.0) == []
    assert world.pad_sends(4.9) and not world.pad_sends(5.0) and world.pad_sends(7.0)


def test_an_event_is_handed_out_its_lead_early_but_never_before_its_trigger():
    scenario = scenario_from_dict({"name": "x", "events": [
        {"action": "battery", "start_on": "TAKEOFF", "t": 5, "value": 0.15},
        {"action": "pilot_mode", "start_on": "TAKEOFF", "t": 5, "value": 2}]})
    world = PadWorld(scenario)
    lead = {"battery": 4.0}
    assert world.due_events(20.0, lead) == []  # TAKEOFF not yet entered
    world.note_state("TAKEOFF", 10.0)
    assert world.due_events(10.9, lead) == []
    assert [e.action for e in world.due_events(11.0, lead)] == ["battery"]  # 4 s before 15 s
    assert world.due_events(14.9, lead) == [] and [e.action for e in world.due_events(15.0, lead)] == ["pilot_mode"]
    late = PadWorld(scenario_from_dict({"name": "y", "events": [
        {"action": "battery", "start_on": "TAKEOFF", "t": 1, "value": 0.15}]}))
    late.note_state("TAKEOFF", 10.0)
    assert late.due_events(9.5, lead) == [] and len(late.due_events(10.0, lead)) == 1  # not before the trigger


def test_perception_holds_missed_tracks_and_adds_noise_deterministically():
    body = {"name": "x", "people": [{"id": 1, "path": [[0, 3.0, 0.0]]}],
            "perception": {"miss_rate": 1.0, "latency_s": 0.0, "track_hold_s": 0.5}}
    never = PadWorld(scenario_from_dict(body))
    assert never.perceive(0.0) == ()
    body["perception"] = {"miss_rate": 0.0, "distance_noise": 0.1, "latency_s": 0.0}
    a, b = PadWorld(scenario_from_dict(body), seed=3), PadWorld(scenario_from_dict(body), seed=3)
    assert a.perceive(0.0) == b.perceive(0.0) and a.perceive(0.0)[0].north != 3.0
    body["perception"] = {"miss_rate": 0.0, "latency_s": 0.0, "track_hold_s": 0.5, "range_m": 8.0}
    held = PadWorld(scenario_from_dict(body))
    assert held.perceive(0.0)[0].north == 3.0
    held.perception = held.perception.__class__(miss_rate=1.0, latency_s=0.0, track_hold_s=0.5)
    assert len(held.perceive(0.4)) == 1 and held.perceive(0.6) == ()
