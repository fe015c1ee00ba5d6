"""The mission's values: events as JSON lines, and bad input refused with a reason."""

from __future__ import annotations

import json
import math

import pytest

from air.mission import Mission
from air.mission_types import Event, Setpoint, VehicleSnapshot
from tests.mission_rig import (
    FakeSolver,
    Rig,
    config,
    hovering,
    ok,
    people,
)


def test_every_event_is_a_json_line() -> None:
    m = Mission(config(), solver=FakeSolver(ok(-1.0, 0.0)))
    rig = hovering(m)
    rig.step(17.5, people((1.0, 0.0)))
    lines = [json.dumps(e.to_json_dict()) for e in m.events]
    assert json.loads(lines[-1])["data"]["spot"] == [-1.0, 0.0]
    assert [json.loads(line)["to"] for line in lines] == [
        "INIT", "TAKEOFF", "PRELANDING", "RETREAT", "HOVER", "EMERGENCY_LANDING", "EMERGENCY_LANDING"]


def test_bad_input_is_refused_with_a_reason() -> None:
    with pytest.raises(ValueError, match="r_search"):
        config(r_search=4.0)
    with pytest.raises(ValueError, match="unknown_lowbat_action"):
        config(unknown_lowbat_action=2)
    with pytest.raises(ValueError, match="waypoints\\[0\\]"):
        config(waypoints=((1.0, 2.0),))
    with pytest.raises(ValueError, match="battery_remaining"):
        VehicleSnapshot(0.0, True, False, 4, 0, 1, None, None, 1.5)
    with pytest.raises(ValueError, match="landed_state"):
        VehicleSnapshot(0.0, True, False, 4, 0, 7, None, None, None)
    with pytest.raises(ValueError, match="position"):
        VehicleSnapshot(0.0, True, False, 4, 0, 1, (0.0, math.nan, 0.0), None, None)
    with pytest.raises(ValueError, match="needs a position"):
        Setpoint(None)
    with pytest.raises(ValueError, match="not JSON data"):
        Event(0.0, "INIT", "INIT", "x", {"bad": object()})
    with pytest.raises(ValueError, match="config"):
        Mission("not a config")  # type: ignore[arg-type]
    m = Mission(config())
    rig = Rig(m)
    rig.step(5.0)
    with pytest.raises(ValueError, match="time went backwards"):
        rig.step(4.0)
    with pytest.raises(ValueError, match="kind"):
        m.command_result("arm", True, 5.0)  # type: ignore[arg-type]
