"""Taking the landing back from PX4's critical-battery failsafe (pure).

At the critical level PX4's battery failsafe (COM_LOW_BAT_ACT 2, as the preflight asks) holds for
COM_FAIL_ACT_T (5 s), then lands where the vehicle is: blind, onto whoever walked under it. PX4's
failsafe framework lets a user's mode change take over from it. Measured on PX4 SITL: critical in
OFFBOARD, Hold 5.1 s, then Land; with OFFBOARD asked 1 s into the Hold, it was accepted and kept,
and the emergency level then started a new failsafe of its own.

The air unit takes the flight back once per flight, at the critical level only, and only where it
can see: armed and in the air, PX4 in its failsafe's Hold (with COM_FAIL_ACT_T > 0 PX4's battery
failsafe always begins so), the battery reported critical (not emergency), the pad's feed known.
Land or Return is never taken back: that is what a pilot who sees the battery critical would
choose, and a pilot is never fought. PX4's BATTERY_STATUS (2 Hz) may come after the HEARTBEAT
that shows the failsafe's Hold: out of OFFBOARD into Hold, the air unit waits up to
``REPORT_WAIT_S`` for the critical level to be reported, commanding nothing (its setpoints keep
streaming, as OFFBOARD needs), before it counts the mode change as a pilot's. The mission's own
logic then flies the landing a
low battery asks for (its emergency landing, away from people). At the emergency level, with the
feed unknown, or once OFFBOARD is refused, PX4 keeps the flight (the pilot state): a failsafe is
never fought twice. ``PDA_BAT_TAKEBACK`` 0 leaves every battery failsafe to PX4.
"""

from __future__ import annotations

from typing import Any

from air.battery import battery_text
from air.mission_commands import CommandBook, Note
from air.mission_config import MissionConfig
from air.mission_types import CommandKind, FeedSnapshot, State, VehicleSnapshot
from panodock.px4 import AIRBORNE_LANDED_STATES, CHARGE_STATE_CRITICAL, MAIN_AUTO, SUB_AUTO_LOITER

REPORT_WAIT_S = 1.0  # two BATTERY_STATUS periods
TAKE_BACK, WAIT, HAND_OVER = "take_back", "wait", "hand_over"


def in_hold(vehicle: VehicleSnapshot) -> bool:
    return vehicle.main_mode == MAIN_AUTO and vehicle.sub_mode == SUB_AUTO_LOITER


class BatteryTakeback:
    """Asks OFFBOARD back while PX4's critical-battery failsafe has the flight; see the module docstring."""

    def __init__(self, config: MissionConfig, commands: CommandBook, note: Note) -> None:
        self.enabled = bool(config.battery_takeback)
        self._timeout_s = config.command_timeout_s
        self._commands = commands
        self._note = note
        self.started_at: float | None = None  # when the take-back began (None: none so far)
        self.finished = False  # back in OFFBOARD, or given up: never again this flight
        self._left_at: float | None = None  # when the mode was first seen out of OFFBOARD

    @property
    def active(self) -> bool:
        return self.started_at is not None and not self.finished

    def _could(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> bool:
        return (self.enabled and not self.finished and vehicle.armed
                and vehicle.landed_state in AIRBORNE_LANDED_STATES and feed.known)

    def step(self, vehicle: VehicleSnapshot, feed: FeedSnapshot, data: dict[str, Any]) -> str:
        """Out of OFFBOARD at ``vehicle.t``: TAKE_BACK while the flight is being taken back (OFFBOARD
        asked, the mission's logic going on), WAIT while the Hold may be the failsafe's with its level
        not reported yet (no logic, no command), HAND_OVER (the pilot state)."""
        t, kind = vehicle.t, CommandKind.SET_OFFBOARD
        self._left_at = t if self._left_at is None else self._left_at
        held = self._could(vehicle, feed) and in_hold(vehicle)
        level = vehicle.battery_charge_state
        if not (held and level == CHARGE_STATE_CRITICAL):
            waiting = held and not self.active and level < CHARGE_STATE_CRITICAL and t - self._left_at < REPORT_WAIT_S
            if self.active:  # the failsafe moved on (Land, emergency, a pilot, the ground) or the pad went blind
                self.finished = True
            return WAIT if waiting else HAND_OVER
        starting = self.started_at is None
        offboard = self._commands.renew(kind) if starting else self._commands.slot(kind)
        if offboard.accepted_at is not None and t - offboard.accepted_at >= self._timeout_s:
            self._commands.failed(offboard, t, f"accepted but the main mode still shows {vehicle.main_mode}")
        if offboard.exhausted:
            self.finished = True
            return HAND_OVER
        if starting:
            self.started_at = t
            self._note(f"PX4's critical-battery failsafe took the flight ({battery_text(vehicle)}), blind to people: "
                       "taking it back in OFFBOARD to land away from them", "battery_takeback", data)
        if offboard.due(t):
            self._commands.ask(kind, "taking the flight back from PX4's battery failsafe", t)
        return TAKE_BACK

    def back(self, state: State) -> None:
        """OFFBOARD shows: a take-back in progress is done (once)."""
        self._left_at = None
        if self.active:
            self.finished = True
            self._note("OFFBOARD back from PX4's battery failsafe: the mission flies the landing", "battery_takeback_done",
                       {"state": state.value})
