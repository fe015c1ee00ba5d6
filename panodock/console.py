"""What a running unit tells its operator: one readable line per state or health change and a
periodic status line on a terminal, or the same as JSON lines (``--json``); ``--quiet`` keeps only
errors. Lines go to stdout; errors stay on stderr.
"""

from __future__ import annotations

import json
import sys
import threading
import time
from collections.abc import Callable
from typing import Any, TextIO


class Console:
    def __init__(self, unit: str, *, as_json: bool = False, quiet: bool = False, stream: TextIO | None = None) -> None:
        self.unit = unit
        self.as_json = as_json
        self.quiet = quiet
        self.stream = stream or sys.stdout
        self._lock = threading.Lock()

    def line(self, kind: str, text: str, **fields: Any) -> None:
        """One line: ``kind`` is change, status, wait, warning or summary."""
        if self.quiet and kind != "summary":
            return
        if self.as_json:
            out = json.dumps({"t": round(time.time(), 3), "unit": self.unit, "kind": kind, "text": text, **fields},
                             default=str, sort_keys=True)
        elif kind == "summary":
            out = text  # the last line stays machine-readable as it was (the summary is JSON)
        else:
            out = f"{time.strftime('%H:%M:%S')} {self.unit} {kind:<7} {text}"
        with self._lock:
            print(out, file=self.stream, flush=True)


class Ticker:
    """Calls ``report()`` every ``period_s`` in its own thread until stopped (a status line)."""

    def __init__(self, report: Callable[[], None], period_s: float) -> None:
        self._report, self._period = report, period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="status-line", daemon=True)

    def start(self) -> Ticker:
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(self._period):
            try:
                self._report()
            except Exception:  # noqa: BLE001 - a status line must never stop a unit
                pass

    def stop(self) -> None:
        self._stop.set()
