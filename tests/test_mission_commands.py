"""The command book alone: back-off doubling, timeouts, late or foreign results, running out of tries."""

from __future__ import annotations

from air.mission_commands import CommandBook
from air.mission_types import CommandKind, CommandRequest

ARM, OFF = CommandKind.ARM, CommandKind.SET_OFFBOARD


def _book(notes):
    return CommandBook(max_attempts=3, timeout_s=1.0, backoff_s=0.5,
                       note=lambda reason, cause, data: notes.append((reason, cause, dict(data))))


def test_denials_back_off_doubling_until_no_tries_are_left():
    notes = []
    book = _book(notes)
    assert book.ask(ARM, "in OFFBOARD", 10.0) == CommandRequest(ARM, "in OFFBOARD (attempt 1 of 3)")
    book.report(ARM, False, 10.1, "")
    book.settle(10.2)
    slot = book.slot(ARM)
    assert not slot.pending and slot.next_try == 10.6 and not slot.due(10.5) and slot.due(10.6)
    assert notes[-1][2] == {"command": ARM.value, "attempt": 1, "of": 3, "detail": "denied", "retry_in_s": 0.5}
    book.ask(ARM, "in OFFBOARD", 10.6)
    book.settle(11.6)  # no answer within 1 s: a failure too
    assert slot.next_try == 12.6 and notes[-1][2]["detail"] == "no COMMAND_ACK within 1 s"
    book.ask(ARM, "in OFFBOARD", 12.6)
    book.report(ARM, False, 12.7, "temporarily rejected")
    book.settle(12.7)
    assert slot.exhausted and not book.can_ask(ARM) and not slot.due(100.0)
    assert notes[-1][0].endswith("temporarily rejected; no tries left") and len(notes) == 3


def test_acceptance_counts_once_and_stray_results_are_ignored():
    notes = []
    book = _book(notes)
    book.report(OFF, True, 1.0, "")  # nothing outstanding: ignored
    book.settle(1.0)
    assert book.slot(OFF).accepted_at is None
    book.ask(OFF, "streamed", 2.0)
    book.report(OFF, True, 2.1, "")
    book.report(OFF, False, 2.2, "late duplicate")  # the first result counts
    book.settle(2.3)
    slot = book.slot(OFF)
    assert slot.accepted_at == 2.1 and not slot.pending and notes == []
    book.settle(10.0)  # accepted: never times out
    assert notes == [] and book.can_ask(OFF)
