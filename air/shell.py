"""One tick of the air unit around the pure mission FSM, whatever carries its messages.

The deployed companion (:mod:`air.companion`: PX4 over MAVLink, the pad over signed MAVLink, a
setpoint thread) and the single-thread lockstep loop of the Monte Carlo harness (the simulated
PX4 called directly) both fly through :meth:`MissionShell.tick`; they differ only in the ports
they hand it:

* ``vehicle``: ``snapshot(now) -> VehicleSnapshot`` and ``submit_command(command, params, *,
  timeout_s)`` returning a pending command whose ``result`` (a
  :class:`~air.px4_protocol.CommandResult`) is None until PX4 has answered or the timeout passed;
* ``feed``: ``snapshot(now) -> FeedSnapshot`` (judged by :func:`air.pad_feed.judge_feed`);
* ``setpoints``: an object whose ``setpoint`` attribute is set to the FSM's setpoint each tick,
  before its commands go out (the carrier streams it at the setpoint rate; None = send nothing);
* ``pad_frame`` (optional, :class:`air.pad_frame.PadFrame`): the pad camera's fixes of the vehicle
  (the feed's ``take_drone_fixes()``) keep the FSM's frame on the pad: snapshots go in, setpoints
  come out through it.

A result is handed to the FSM as soon as the shell sees it: at the start of a tick (an answer that
came in since the last one), or right after the command was sent (a vehicle that answers at once).
"""

from __future__ import annotations

from typing import Protocol

from air.mission_types import CommandKind, Decision, FeedSnapshot, Setpoint, VehicleSnapshot
from air.pad_fix import ReceivedFix
from air.pad_frame import PadFrame
from air.px4_protocol import MAV_COMMANDS, CommandResult
from panodock.eventlog import JsonLinesLog


class PendingCommand(Protocol):
    result: CommandResult | None


class VehiclePort(Protocol):
    def snapshot(self, now: float) -> VehicleSnapshot: ...

    def submit_command(self, command: int, params: tuple[float, ...], *, timeout_s: float) -> PendingCommand: ...


class FeedPort(Protocol):
    def snapshot(self, now: float) -> FeedSnapshot: ...

    def take_drone_fixes(self) -> list[ReceivedFix]: ...


class SetpointPort(Protocol):
    setpoint: Setpoint | None


class MissionShell:
    """Feeds the FSM its snapshots, turns its requests into commands and their answers back into
    results, and hands its setpoint to the setpoint port; logs each step when given a log."""

    def __init__(self, mission, *, vehicle: VehiclePort, feed: FeedPort, setpoints: SetpointPort,
                 command_timeout_s: float, log: JsonLinesLog | None = None,
                 pad_frame: PadFrame | None = None) -> None:
        self.mission = mission
        self.vehicle, self.feed, self.setpoints = vehicle, feed, setpoints
        self.command_timeout_s = command_timeout_s
        self.log = log
        self.pad_frame = pad_frame
        self.last_vehicle: VehicleSnapshot | None = None  # as the FSM saw it (pad frame with a pad_frame)
        self._frame_valid: bool | None = None
        self._pending: dict[CommandKind, PendingCommand] = {}

    def tick(self, now: float) -> Decision:
        vehicle = self.vehicle.snapshot(now)
        if self.pad_frame is not None:
            self.pad_frame.observe(now, vehicle, self.feed.take_drone_fixes())
            vehicle = self.pad_frame.to_pad(vehicle)
            self._log_frame(now)
        self.last_vehicle = vehicle
        feed = self.feed.snapshot(now)
        for kind, pending in list(self._pending.items()):
            if pending.result is not None:
                self._report(kind, now)
        decision = self.mission.step(vehicle, feed)
        self.setpoints.setpoint = decision.setpoint if self.pad_frame is None else \
            self.pad_frame.to_local(decision.setpoint)
        for request in decision.commands:
            command, params = MAV_COMMANDS[request.kind]
            self._pending[request.kind] = self.vehicle.submit_command(command, params,
                                                                      timeout_s=self.command_timeout_s)
            if self.log is not None:
                self.log.write({"t": now, "event": "command", "kind": request.kind.value, "reason": request.reason})
            if self._pending[request.kind].result is not None:
                self._report(request.kind, now)
        if self.log is not None:
            for event in decision.events:
                self.log.write({"event": "transition", **event.to_json_dict()})
        return decision

    def _report(self, kind: CommandKind, now: float) -> None:
        result = self._pending.pop(kind).result
        self.mission.command_result(kind, result.accepted, now, result.text)
        if self.log is not None:
            self.log.write({"t": now, "event": "command_result", "kind": kind.value,
                            "accepted": result.accepted, "detail": result.text})

    def _log_frame(self, now: float) -> None:
        """The filter's decisions other than plain updates, and each change of the frame's validity."""
        frame = self.pad_frame
        assert frame is not None
        events = frame.filter.events
        if self.log is not None:
            while events:
                self.log.write(events.popleft())
        else:
            events.clear()
        if frame.valid != self._frame_valid and frame.accuracy is not None:
            self._frame_valid = frame.valid
            if self.log is not None:
                self.log.write({"t": now, "event": "pad_frame", **frame.state()})
