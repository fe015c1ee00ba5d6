"""The one air-unit tick (air/shell.py) and PX4's protocol facts (air/px4_protocol.py), with fake
ports: what the companion and the lockstep loop both fly through."""

from __future__ import annotations

import pytest

from air.mission_types import CommandKind, CommandRequest, Decision, FeedSnapshot, Setpoint, State
from air.px4_protocol import (MAV_COMMANDS, command_long_params, command_result, mission_state_code,
                              vehicle_snapshot)
from air.shell import MissionShell
from panodock.dialect import mavlink
from panodock.eventlog import JsonLinesLog
from panodock.px4 import LANDED_STATE_IN_AIR, LANDED_STATE_UNDEFINED


def _snapshot(t: float, **overrides):
    values = dict(connected=True, armed=False, main_mode=0, sub_mode=0, landed_state=1,
                  position=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), battery_remaining=0.9, battery_low=False)
    return vehicle_snapshot(t, **(values | overrides))


class _Pending:
    def __init__(self, result=None) -> None:
        self.result = result


class FakeVehicle:
    def __init__(self, *, answer_at_once: bool) -> None:
        self.answer_at_once = answer_at_once
        self.sent: list[tuple[int, tuple[float, ...], float]] = []
        self.pending: list[_Pending] = []

    def snapshot(self, now: float):
        return _snapshot(now)

    def submit_command(self, command, params, *, timeout_s):
        self.sent.append((command, params, timeout_s))
        pending = _Pending(command_result(command, mavlink.MAV_RESULT_ACCEPTED) if self.answer_at_once else None)
        self.pending.append(pending)
        return pending


class FakeFeed:
    def snapshot(self, now: float):
        return FeedSnapshot(False, "no pad data yet")


class FakeSetpoints:
    setpoint = None


class FakeMission:
    """Asks to arm at its first step; records every step and result."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def step(self, vehicle, feed) -> Decision:
        self.calls.append(("step", vehicle.t))
        commands = (CommandRequest(CommandKind.ARM, "go"),) if len(self.calls) == 1 else ()
        return Decision(Setpoint(position=(0.0, 0.0, -2.0)), commands)

    def command_result(self, kind, accepted, t, detail="") -> None:
        self.calls.append(("result", kind, accepted, t, detail))


def _shell(*, answer_at_once: bool, log=None):
    mission, vehicle, setpoints = FakeMission(), FakeVehicle(answer_at_once=answer_at_once), FakeSetpoints()
    shell = MissionShell(mission, vehicle=vehicle, feed=FakeFeed(), setpoints=setpoints, command_timeout_s=1.5,
                         log=log)
    return shell, mission, vehicle, setpoints


def test_a_command_answered_at_once_reaches_the_fsm_in_the_same_tick():
    shell, mission, vehicle, setpoints = _shell(answer_at_once=True)
    shell.tick(1.0)
    command, params = MAV_COMMANDS[CommandKind.ARM]
    assert vehicle.sent == [(command, params, 1.5)]
    assert mission.calls == [("step", 1.0), ("result", CommandKind.ARM, True, 1.0, "accepted")]
    assert setpoints.setpoint == Setpoint(position=(0.0, 0.0, -2.0))
    assert shell.last_vehicle.t == 1.0


def test_a_later_answer_reaches_the_fsm_at_the_next_tick_before_its_step():
    log = JsonLinesLog(None)
    shell, mission, vehicle, _ = _shell(answer_at_once=False, log=log)
    shell.tick(1.0)
    shell.tick(1.05)  # no answer yet
    vehicle.pending[0].result = command_result(vehicle.sent[0][0], mavlink.MAV_RESULT_DENIED)
    shell.tick(1.1)
    shell.tick(1.15)
    assert mission.calls == [("step", 1.0), ("step", 1.05), ("result", CommandKind.ARM, False, 1.1, "denied"),
                             ("step", 1.1), ("step", 1.15)]
    assert [r["event"] for r in log.records] == ["command", "command_result"]
    assert log.records[1] == {"t": 1.1, "event": "command_result", "kind": "arm", "accepted": False,
                              "detail": "denied"}


def test_snapshot_rules_and_command_params():
    snap = _snapshot(2.0, landed_state=7, battery_remaining=1.3)
    assert snap.landed_state == LANDED_STATE_UNDEFINED and snap.battery_remaining == 1.0
    assert _snapshot(2.0, landed_state=LANDED_STATE_IN_AIR, battery_remaining=-0.2).battery_remaining == 0.0
    assert _snapshot(2.0, battery_remaining=None).battery_remaining is None
    assert command_long_params((1.0,)) == (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        command_long_params((0.0,) * 8)
    assert command_result(400, mavlink.MAV_RESULT_TEMPORARILY_REJECTED).text == "temporarily rejected"
    assert command_result(400, 42).text == "result 42" and not command_result(400, 42).accepted


def test_every_mission_state_has_its_dialect_code():
    codes = {state: mission_state_code(state) for state in State}
    assert codes[State.INIT] == mavlink.PANODOCK_MISSION_STATE_INIT
    assert codes[State.ABORTED] == mavlink.PANODOCK_MISSION_STATE_ABORTED
    assert len(set(codes.values())) == len(State)
    with pytest.raises(KeyError):
        mission_state_code("HOVERING")
