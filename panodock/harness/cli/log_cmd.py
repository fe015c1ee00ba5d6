"""``panodock log summary FILE``: every decision of a flight, rebuilt from the air unit's event log.

The air unit writes one JSON line per event (flushed and fsynced, so a power cut loses at most the
line being written): ``links_started`` at every boot, PX4's parameters, the start with the pad
position, every transition and every decision within a state (with its reason and the numbers
behind it), every command and its result, refusals and the shutdown. This prints them as a
timeline per boot, then the outcome, the time spent in each state and the counts; ``--json``
gives the same as data. A torn last line is reported and skipped.

    panodock sim --scenario person_stays --lockstep --log out/flight.jsonl
    panodock log summary out/flight.jsonl
"""

from __future__ import annotations

import argparse
import json
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from panodock.errors import CliError

OUTCOMES = {"LANDED": "landed", "PILOT": "pilot", "ABORTED": "aborted", "HOLD": "holding"}


@dataclass
class Boot:
    """One start of the air unit: its timeline lines and when it started."""

    started_at: float | None
    lines: list[tuple[float | None, str]] = field(default_factory=list)
    last_state: str = "INIT"


@dataclass
class LogSummary:
    boots: list[Boot]
    final_state: str
    outcome: str
    ended_at: float | None
    time_in_state: dict[str, float]
    transitions: int
    decisions: int
    commands: Counter
    command_results: Counter
    holds: int
    refusals: list[str]
    problems: list[str]

    def as_dict(self) -> dict[str, Any]:
        boots = [{"started_at": b.started_at, "last_state": b.last_state,
                  "timeline": [{"t": t, "line": line} for t, line in b.lines]} for b in self.boots]
        return {"boots": boots,
                "final_state": self.final_state, "outcome": self.outcome, "ended_at": self.ended_at,
                "time_in_state": {k: round(v, 3) for k, v in self.time_in_state.items()},
                "transitions": self.transitions, "decisions": self.decisions,
                "commands": dict(self.commands), "command_results": dict(self.command_results),
                "holds": self.holds, "refusals": self.refusals, "problems": self.problems}


def _time(record: dict[str, Any]) -> float | None:
    t = record.get("t")
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
        return None
    return float(t)


def _short(value: Any) -> Any:
    """Floats to 6 significant digits (in lists and dicts too), for reading."""
    if isinstance(value, float):
        return float(f"{value:.6g}") if math.isfinite(value) else str(value)
    if isinstance(value, list):
        return [_short(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _short(v) for k, v in value.items()}
    return value


def _text(value: Any, limit: int = 300) -> str:
    text = value if isinstance(value, str) else json.dumps(_short(value), sort_keys=True, default=str)
    return text if len(text) <= limit else text[:limit - 1] + "…"


def _line(record: dict[str, Any]) -> str | None:
    """The timeline line of one record (None for records that are not decisions or inputs)."""
    kind = record.get("event")
    if kind == "transition":
        src, dst = _text(record.get("from", "?"), 40), _text(record.get("to", "?"), 40)
        cause = record.get("cause")
        tail = f"  [{_text(cause, 60)}]" if cause else ""
        head = f"{src} -> {dst}" if src != dst else f"{src} (decision)"
        return f"{head}: {_text(record.get('reason', ''))}{tail}"
    if kind == "command":
        return f"command {_text(record.get('kind', '?'), 40)}: {_text(record.get('reason', ''))}"
    if kind == "command_result":
        verdict = "accepted" if record.get("accepted") is True else "NOT accepted"
        return f"result  {_text(record.get('kind', '?'), 40)}: {verdict} ({_text(record.get('detail', ''))})"
    if kind == "start":
        return f"mission start, pad at {_text(record.get('pad_position'))}"
    if kind == "px4_params":
        values = record.get("values")
        if isinstance(values, dict):
            return "PX4 parameters: " + ", ".join(f"{k}={_text(v, 20)}" for k, v in sorted(values.items(), key=str))
        return "PX4 parameters: " + _text(values)
    if kind == "refused":
        return f"REFUSED to start: {_text(record.get('reason', ''))}"
    if kind == "shutdown":
        return f"shutdown: {_text(record.get('action', ''))}"
    if kind == "links_started":
        return None
    return f"{_text(kind, 40)}: {_text({k: v for k, v in record.items() if k not in ('event', 't')})}"


def summarize(records: list[Any], problems: list[str] | None = None) -> LogSummary:
    """Rebuild a flight from its event-log records (pure; never raises on odd records)."""
    problems = list(problems or [])
    boots: list[Boot] = []
    state, since, boot_last = "INIT", None, None
    time_in: dict[str, float] = {}
    transitions = decisions = holds = 0
    commands: Counter = Counter()
    results: Counter = Counter()
    refusals: list[str] = []
    last_t: float | None = None

    def close(until: float | None) -> None:
        if since is not None and until is not None:
            time_in[state] = time_in.get(state, 0.0) + max(0.0, until - since)

    for number, record in enumerate(records, 1):
        if not isinstance(record, dict):
            problems.append(f"record {number}: not a JSON object, skipped")
            continue
        t = _time(record)
        kind = record.get("event")
        if kind == "links_started":  # a boot: the state before it lasted until that boot's last record
            close(boot_last)
            boots.append(Boot(t))
            state, since, boot_last = "INIT", t, t
            continue
        if not boots:
            boots.append(Boot(None))
            since = t
        if t is not None:
            boot_last = t if boot_last is None else max(boot_last, t)
            last_t = t if last_t is None else max(last_t, t)
        line = _line(record)
        if line is not None:
            boots[-1].lines.append((t, line))
        if kind == "transition":
            dst = record.get("to")
            if not isinstance(dst, str):
                continue
            if dst == record.get("from"):
                decisions += 1
                continue
            transitions += 1
            holds += dst == "HOLD"
            close(t)
            state, since = dst, t
            boots[-1].last_state = dst
        elif kind == "command":
            commands[_text(record.get("kind", "?"), 40)] += 1
        elif kind == "command_result":
            key = "accepted" if record.get("accepted") is True else "not accepted"
            results[f"{_text(record.get('kind', '?'), 40)} {key}"] += 1
        elif kind == "refused":
            refusals.append(_text(record.get("reason", "")))
    close(boot_last)
    if refusals and transitions == 0:
        outcome = "refused to start"
    else:
        outcome = OUTCOMES.get(state, f"no decision (the log ends in {state})")
    return LogSummary(boots, state, outcome, last_t, time_in, transitions, decisions, commands, results,
                      holds, refusals, problems)


def format_summary(summary: LogSummary, path: str) -> str:
    out = [f"{path}: {len(summary.boots)} boot(s) of the air unit, {summary.transitions} transitions, "
           f"{summary.decisions} decisions within a state"]
    for index, boot in enumerate(summary.boots, 1):
        start = "?" if boot.started_at is None else f"{boot.started_at:.2f} s"
        out.append(f"boot {index} (links started at t={start})")
        for t, line in boot.lines:
            stamp = "       ?" if t is None else f"{t:8.2f}"
            out.append(f"  t={stamp}s  {line}")
        if index < len(summary.boots):
            out.append(f"  boot {index} ended in {boot.last_state}; the air unit started again")
    ended = "?" if summary.ended_at is None else f"{summary.ended_at:.2f} s"
    out.append(f"outcome: {summary.outcome} (final state {summary.final_state}, log ends at t={ended})")
    if summary.time_in_state:
        out.append("time in state: " + ", ".join(f"{k} {v:.1f} s" for k, v in summary.time_in_state.items()))
    if summary.commands:
        out.append("commands: " + ", ".join(f"{k} x{v}" for k, v in sorted(summary.commands.items())))
    if summary.command_results:
        out.append("results: " + ", ".join(f"{k} x{v}" for k, v in sorted(summary.command_results.items())))
    out.append(f"HOLD entered {summary.holds} time(s)")
    for problem in summary.problems:
        out.append(f"warning: {problem}")
    return "\n".join(out)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("log", help="read the air unit's event logs", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    log_sub = p.add_subparsers(dest="log_command", metavar="summary")
    log_sub.required = True
    s = log_sub.add_parser("summary", help="every decision of a flight from its event log")
    s.add_argument("file", type=Path, help="the air unit's event log (JSON lines)")
    s.add_argument("--json", action="store_true", help="print the summary as JSON")
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from panodock.eventlog import read_json_lines

    try:
        records, problems = read_json_lines(args.file)
    except OSError as exc:
        raise CliError(f"{args.file}: cannot read the event log: {exc.strerror or exc}") from None
    if not records:
        raise CliError(f"{args.file}: no event records" + (f" ({problems[0]})" if problems else ""))
    summary = summarize(records, problems)
    if args.json:
        print(json.dumps(summary.as_dict(), indent=2))
    else:
        print(format_summary(summary, str(args.file)))
    return 0
