"""The mission's state and its event log (pure): every transition, and every decision taken inside a
state, as an :class:`~air.mission_types.Event` at the step's time.

The parts of a mission share one log: each writes what it decides, and a part that keeps
per-state bookkeeping is told of every transition (:meth:`MissionLog.on_enter`), whichever part
made it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from air.mission_types import Event, State

Listener = Callable[[State, State], None]


def r3(value: float) -> float:
    """A number rounded for event data (millimetres / milliseconds)."""
    return round(float(value), 3)


def r3p(point: tuple[float, ...] | None) -> list[float] | None:
    """A point rounded for event data."""
    return None if point is None else [r3(v) for v in point]


class MissionLog:
    """The current state, the step's time, all events so far and the current step's share of them."""

    def __init__(self) -> None:
        self._state = State.INIT
        self._t: float | None = None
        self._events: list[Event] = []
        self._step_events: list[Event] = []
        self._listeners: list[Listener] = []

    @property
    def state(self) -> State:
        return self._state

    @property
    def t(self) -> float:
        """The current step's time (a step has begun)."""
        assert self._t is not None
        return self._t

    @property
    def started(self) -> bool:
        """Whether a step has begun."""
        return self._t is not None

    @property
    def events(self) -> tuple[Event, ...]:
        return tuple(self._events)

    @property
    def step_events(self) -> tuple[Event, ...]:
        """The events of the current step."""
        return tuple(self._step_events)

    def begin_step(self, t: float) -> None:
        if self._t is not None and t < self._t:
            raise ValueError(f"time went backwards: step at t={t} after t={self._t}")
        self._t = t
        self._step_events = []

    def on_enter(self, listener: Listener) -> None:
        """Call ``listener(new, old)`` after every transition."""
        self._listeners.append(listener)

    def note(self, reason: str, cause: str, data: Mapping[str, Any]) -> None:
        """Log a decision that does not change the state."""
        self._record(self._state, reason, cause, data)

    def go(self, new: State, reason: str, cause: str, data: Mapping[str, Any]) -> None:
        """Change the state to ``new``, logging why."""
        old = self._state
        self._record(new, reason, cause, data)
        self._state = new
        for listener in self._listeners:
            listener(new, old)

    def outcome(self, *, holding: bool) -> str | None:
        """"landed", "holding", "pilot", "aborted", or None while the mission goes on.

        ``holding``: whether the mission's own state is one that waits with no decision to take.
        """
        if self._state is State.LANDED:
            return "landed"
        if self._state is State.PILOT:
            return "pilot"
        if self._state is State.ABORTED:
            return "aborted"
        if self._state is State.HOLD or holding:
            return "holding"
        return None

    def _record(self, state_to: State, reason: str, cause: str, data: Mapping[str, Any]) -> None:
        event = Event(self.t, self._state.value, state_to.value, reason, dict(data), cause)
        self._events.append(event)
        self._step_events.append(event)
