"""Append-only JSON-lines logs that survive a power cut: each line is flushed and fsynced."""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any


class JsonLinesLog:
    def __init__(self, path: str | os.PathLike[str] | None, *, fsync: bool = True) -> None:
        self.path = Path(path) if path is not None else None
        self.records: list[dict[str, Any]] = []  # also kept in memory (tests, summaries)
        self._fsync = fsync
        self._lock = threading.Lock()
        self._file = None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "a", encoding="utf-8")

    def write(self, record: Mapping[str, Any]) -> None:
        line = json.dumps(record, sort_keys=True, default=_jsonable)
        with self._lock:
            self.records.append(json.loads(line))
            if self._file is not None:
                self._file.write(line + "\n")
                self._file.flush()
                if self._fsync:
                    os.fsync(self._file.fileno())

    def close(self) -> None:
        with self._lock:
            if self._file is not None:
                self._file.close()
                self._file = None


def _jsonable(value: Any) -> Any:
    if hasattr(value, "value"):  # enums
        return value.value
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    return str(value)


def read_json_lines(path: str | os.PathLike[str]) -> tuple[list[dict[str, Any]], list[str]]:
    """Records of a log, and a problem line for every line that is not valid JSON (a torn tail)."""
    records, problems = [], []
    with open(path, encoding="utf-8", errors="replace") as f:
        for number, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                problems.append(f"{path}:{number}: not a JSON line (torn write?), skipped")
    return records, problems
