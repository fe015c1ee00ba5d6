"""What the air unit says to PX4 and how it reads PX4's answers: defined here once.

Every carrier of the air unit uses this module: the deployed companion (MAVLink over a socket,
:mod:`air.vehicle`) and the single-thread lockstep loop that calls the simulated PX4 directly. The
FSM's command requests become these COMMAND_LONGs, PX4's MAV_RESULTs become these results, and
PX4's telemetry values become a :class:`VehicleSnapshot` by these rules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from air.mission_types import CommandKind, State, VehicleSnapshot
from air.parameters import AIR_COMPONENT_ID
from panodock.dialect import mavlink
from panodock.px4 import (FORCE_DISARM_MAGIC, LANDED_STATE_IN_AIR, LANDED_STATE_LANDING, LANDED_STATE_ON_GROUND, LANDED_STATE_TAKEOFF,
                          LANDED_STATE_UNDEFINED, MAIN_AUTO, MAIN_OFFBOARD, SUB_AUTO_LOITER)

__all__ = ["AIR_COMPONENT_ID", "FINAL_OUTCOMES", "HOLD_COMMAND", "MAV_COMMANDS", "CommandResult", "command_long_params",
           "command_result", "mission_state_code", "vehicle_snapshot"]

COMMAND_PARAMS = 7  # COMMAND_LONG param1..param7

MAV_COMMANDS: dict[CommandKind, tuple[int, tuple[float, ...]]] = {
    CommandKind.SET_OFFBOARD: (mavlink.MAV_CMD_DO_SET_MODE, (1.0, float(MAIN_OFFBOARD), 0.0)),
    CommandKind.ARM: (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,)),
    CommandKind.DISARM: (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (0.0,)),
    CommandKind.MOTOR_STOP: (mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (0.0, float(FORCE_DISARM_MAGIC))),
    CommandKind.LAND_HERE: (mavlink.MAV_CMD_NAV_LAND, ()),
}
"""The COMMAND_LONG (command, leading params) for each command the FSM can ask for."""

HOLD_COMMAND = (mavlink.MAV_CMD_DO_SET_MODE, (1.0, float(MAIN_AUTO), float(SUB_AUTO_LOITER)))
"""AUTO.LOITER (Hold): what the companion asks for when it stops while flying the vehicle."""

FINAL_OUTCOMES = ("landed", "pilot", "aborted")
"""Mission outcomes after which the air unit stops flying (``holding`` is not one)."""

_RESULT_NAMES = {mavlink.MAV_RESULT_ACCEPTED: "accepted", mavlink.MAV_RESULT_TEMPORARILY_REJECTED: "temporarily rejected",
                 mavlink.MAV_RESULT_DENIED: "denied", mavlink.MAV_RESULT_UNSUPPORTED: "unsupported",
                 mavlink.MAV_RESULT_FAILED: "failed"}
_LANDED_STATES = frozenset({LANDED_STATE_UNDEFINED, LANDED_STATE_ON_GROUND, LANDED_STATE_IN_AIR,
                            LANDED_STATE_TAKEOFF, LANDED_STATE_LANDING})
_MISSION_STATE_CODES = {state: getattr(mavlink, f"PANODOCK_MISSION_STATE_{state.value}") for state in State}


@dataclass(frozen=True)
class CommandResult:
    command: int
    result: int | None  # MAV_RESULT, None = no answer before the timeout
    text: str

    @property
    def accepted(self) -> bool:
        return self.result == mavlink.MAV_RESULT_ACCEPTED


def command_long_params(params: tuple[float, ...]) -> tuple[float, ...]:
    """param1..param7 of a COMMAND_LONG: the given leading ones, the rest 0."""
    if len(params) > COMMAND_PARAMS:
        raise ValueError(f"a command has at most {COMMAND_PARAMS} params, got {len(params)}")
    return tuple(params) + (0.0,) * (COMMAND_PARAMS - len(params))


def command_result(command: int, result: int) -> CommandResult:
    """A COMMAND_ACK's MAV_RESULT (not IN_PROGRESS, which is no result yet) as the FSM is told it."""
    return CommandResult(command, result, _RESULT_NAMES.get(result, f"result {result}"))


def vehicle_snapshot(t: float, *, connected: bool, armed: bool, main_mode: int, sub_mode: int, landed_state: int,
                     position: tuple[float, float, float] | None, velocity: tuple[float, float, float] | None,
                     battery_remaining: float | None, battery_low: bool,
                     horizontal_accuracy: float | None = None,
                     vertical_accuracy: float | None = None, position_t: float | None = None,
                     battery_charge_state: int = 0) -> VehicleSnapshot:
    """PX4's telemetry values as the FSM sees them: a landed state that is not a MAV_LANDED_STATE
    counts as undefined, the remaining battery is a fraction in [0, 1] (None: not reported), an
    accuracy that is not a finite non-negative number is not reported."""
    if landed_state not in _LANDED_STATES:
        landed_state = LANDED_STATE_UNDEFINED
    if battery_remaining is not None:
        battery_remaining = min(max(battery_remaining, 0.0), 1.0)
    return VehicleSnapshot(t=t, connected=connected, armed=armed, main_mode=main_mode, sub_mode=sub_mode,
                           landed_state=landed_state, position=position, velocity=velocity,
                           battery_remaining=battery_remaining, battery_low=battery_low,
                           horizontal_accuracy=_accuracy(horizontal_accuracy),
                           vertical_accuracy=_accuracy(vertical_accuracy), position_t=position_t,
                           battery_charge_state=battery_charge_state if battery_charge_state in range(8) else 0)


def _accuracy(value: float | None) -> float | None:
    if value is None or not math.isfinite(value) or value < 0:
        return None
    return float(value)


def mission_state_code(state: State) -> int:
    """PANODOCK_LANDING_STATE.state (PANODOCK_MISSION_STATE) of a mission state."""
    return _MISSION_STATE_CODES[state]
