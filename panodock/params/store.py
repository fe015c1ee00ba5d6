"""Parameter values of one unit, validated against its table, persisted atomically to a file.

The file is JSON ``{"format": "panodock-params/1", "unit": ..., "params": {NAME: value}}``, written
to a temporary file, flushed, fsynced and renamed over the old one, so that a crash leaves the old
file or the new one, never half of one. A file that cannot be read or parsed is reported by its
path, moved aside (``<file>.corrupt``, never overwritten) and the defaults are used.
"""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from panodock.params.spec import ParamError, ParamTable

FILE_FORMAT = "panodock-params/1"


@dataclass(frozen=True)
class LoadReport:
    """What loading a parameter file found: problems are reported, never raised."""

    path: Path | None
    loaded: int = 0
    problems: tuple[str, ...] = ()
    moved_aside: Path | None = None


@dataclass
class ParamStore:
    table: ParamTable
    path: Path | None = None
    values: dict[str, float | int] = field(default_factory=dict)
    on_change: list[Callable[[str, float | int], None]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._lock = threading.RLock()
        if not self.values:
            self.values = self.table.defaults()

    @classmethod
    def open(cls, table: ParamTable, path: str | os.PathLike[str] | None) -> tuple[ParamStore, LoadReport]:
        """A store with the defaults, overlaid with the file at ``path`` when it can be read."""
        store = cls(table, Path(path) if path is not None else None)
        report = store.load()
        return store, report

    def get(self, name: str) -> float | int:
        with self._lock:
            return self.values[self.table[name].name]

    def set(self, name: str, value: object, *, persist: bool = True) -> float | int:
        """Validate and set; raises ParamError (with the allowed range) and keeps the old value."""
        spec = self.table[name]
        coerced = spec.coerce(value)
        with self._lock:
            self.values[spec.name] = coerced
            if persist and self.path is not None:
                self.save()
        for callback in list(self.on_change):
            callback(spec.name, coerced)
        return coerced

    def snapshot(self) -> dict[str, float | int]:
        with self._lock:
            return dict(self.values)

    def save(self) -> None:
        if self.path is None:
            return
        with self._lock:
            body = {"format": FILE_FORMAT, "unit": self.table.unit, "params": dict(self.values)}
            atomic_write_text(self.path, json.dumps(body, indent=2, sort_keys=True) + "\n")

    def load(self) -> LoadReport:
        if self.path is not None:
            for stale in self.path.parent.glob(f".{self.path.name}.tmp*"):  # left by a crash mid-save
                stale.unlink(missing_ok=True)
        if self.path is None or not self.path.exists():
            return LoadReport(self.path)
        problems: list[str] = []
        try:
            body = json.loads(self.path.read_text(encoding="utf-8"))
            if not isinstance(body, dict) or body.get("format") != FILE_FORMAT:
                raise ValueError(f"not a {FILE_FORMAT} file")
            if body.get("unit") != self.table.unit:
                raise ValueError(f"file is for unit {body.get('unit')!r}, not {self.table.unit!r}")
            params = body.get("params")
            if not isinstance(params, dict):
                raise ValueError("no 'params' object")
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            aside = self._move_aside()
            msg = f"{self.path}: unreadable parameter file ({exc}); using defaults"
            if aside is not None:
                msg += f", kept the file as {aside}"
            return LoadReport(self.path, 0, (msg,), aside)
        loaded = 0
        with self._lock:
            for name, value in params.items():
                try:
                    self.values[self.table[name].name] = self.table[name].coerce(value)
                    loaded += 1
                except ParamError as exc:
                    problems.append(f"{self.path}: {exc}; kept the default")
        return LoadReport(self.path, loaded, tuple(problems))

    def _move_aside(self) -> Path | None:
        assert self.path is not None
        aside = self.path.with_name(self.path.name + ".corrupt")
        n = 1
        while aside.exists():
            aside = self.path.with_name(f"{self.path.name}.corrupt{n}")
            n += 1
        try:
            os.replace(self.path, aside)
            return aside
        except OSError:
            return None


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a crash leaves the old or the new content, never half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    try:
        dir_fd = os.open(path.parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
