"""The commands a mission asks of PX4: tries, the outstanding request, COMMAND_ACK results,
timeouts and back-off (pure; no I/O, no clock of its own).

* Results reported with :meth:`CommandBook.report` take effect at the next :meth:`CommandBook.settle`.
  A command with no result after ``timeout_s`` counts as failed (the shell may also report the
  timeout; whichever comes first counts, the other is ignored). Results for a command that is not
  outstanding are ignored.
* A failed command may be asked again after ``backoff_s * 2**(n-1)`` (n: failed attempts so far),
  at most ``max_attempts`` times in all.
* The requests asked since :meth:`CommandBook.begin_step` are the step's commands
  (:attr:`CommandBook.asked`), in the order asked.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from air.mission_types import CommandKind, CommandRequest

Note = Callable[[str, str, Mapping[str, Any]], None]


@dataclass
class CommandSlot:
    """One kind of command: attempts, the outstanding request and its result."""

    kind: CommandKind
    max_attempts: int
    attempts: int = 0
    sent_at: float | None = None
    accepted_at: float | None = None
    next_try: float = -math.inf
    last_detail: str = ""

    @property
    def pending(self) -> bool:
        return self.sent_at is not None

    @property
    def exhausted(self) -> bool:
        return not self.pending and self.accepted_at is None and self.attempts >= self.max_attempts

    def due(self, t: float) -> bool:
        idle = not self.pending and self.accepted_at is None
        return idle and self.attempts < self.max_attempts and t >= self.next_try


class CommandBook:
    """Every kind of command's slot; failures are told to ``note(reason, cause, data)``."""

    def __init__(self, *, max_attempts: int, timeout_s: float, backoff_s: float, note: Note) -> None:
        self.max_attempts = max_attempts
        self.timeout_s = timeout_s
        self.backoff_s = backoff_s
        self._note = note
        self._slots: dict[CommandKind, CommandSlot] = {}
        self._reports: list[tuple[CommandKind, bool, float, str]] = []
        self._asked: list[CommandRequest] = []

    @property
    def asked(self) -> tuple[CommandRequest, ...]:
        """The requests asked since :meth:`begin_step`."""
        return tuple(self._asked)

    def begin_step(self) -> None:
        self._asked = []

    def slot(self, kind: CommandKind) -> CommandSlot:
        if kind not in self._slots:
            self._slots[kind] = CommandSlot(kind, self.max_attempts)
        return self._slots[kind]

    def renew(self, kind: CommandKind) -> CommandSlot:
        """A fresh slot for ``kind`` (all its tries again): a new request of a kind asked before."""
        self._slots[kind] = CommandSlot(kind, self.max_attempts)
        return self._slots[kind]

    def can_ask(self, kind: CommandKind) -> bool:
        """Whether a command of ``kind`` has tries left."""
        return not self.slot(kind).exhausted

    def ask(self, kind: CommandKind, reason: str, t: float) -> CommandRequest:
        slot = self.slot(kind)
        slot.attempts += 1
        slot.sent_at = t
        request = CommandRequest(kind, f"{reason} (attempt {slot.attempts} of {slot.max_attempts})")
        self._asked.append(request)
        return request

    def report(self, kind: CommandKind, accepted: bool, t: float, detail: str) -> None:
        self._reports.append((kind, accepted, t, detail))

    def drop_reports(self) -> None:
        self._reports.clear()

    def settle(self, t: float) -> None:
        """Apply the reported results, then time out what is still unanswered at ``t``."""
        reports, self._reports = self._reports, []
        for kind, accepted, at, detail in reports:
            slot = self._slots.get(kind)
            if slot is None or not slot.pending:
                continue
            if accepted:
                slot.sent_at = None
                slot.accepted_at = at
            else:
                self.failed(slot, at, detail or "denied")
        for slot in self._slots.values():
            if slot.sent_at is not None and t - slot.sent_at >= self.timeout_s:
                self.failed(slot, t, f"no COMMAND_ACK within {self.timeout_s:g} s")

    def failed(self, slot: CommandSlot, t: float, detail: str) -> None:
        """Count ``slot``'s outstanding or accepted command as failed at ``t``."""
        slot.sent_at = None
        slot.accepted_at = None
        slot.last_detail = detail
        name = slot.kind.name
        data = {"command": slot.kind.value, "attempt": slot.attempts, "of": slot.max_attempts, "detail": detail}
        if slot.attempts >= slot.max_attempts:
            self._note(f"{name} not accepted (attempt {slot.attempts} of {slot.max_attempts}): {detail}; "
                       "no tries left", "command_failed", data)
            return
        wait = self.backoff_s * 2 ** (slot.attempts - 1)
        slot.next_try = t + wait
        self._note(f"{name} not accepted (attempt {slot.attempts} of {slot.max_attempts}): {detail}; "
                   f"next try in {wait:g} s", "command_failed", {**data, "retry_in_s": wait})
