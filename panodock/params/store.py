"""Parameter values of one unit, validated against its table, persisted atomically to a file.

The file is JSON ``{"format": "panodock-params/1", "unit": ..., "params": {NAME: value}}``, written
to a temporary file, flushed, fsynced and renamed over the old one, so that a crash leaves the old
file or the new one, never half of one. Only the values a user set (in the file already, or with a
persisted :meth:`ParamStore.set`) are written, as PX4 saves only what was changed: a value a unit
derives at run time (``persist=False``) never reaches the file.

Reading never writes: a file that cannot be read or parsed is reported by its path
(:attr:`LoadReport.unreadable`), left exactly as it is, and the defaults are used; a store whose file
was unreadable refuses to save over it. A path that cannot hold the file (a directory, ``/proc``)
gives a one-line :class:`ParamError` at the set, and nothing is moved or half-written.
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
    unreadable: bool = False  # the file exists but is not a parameter file: left untouched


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
        self._persisted: dict[str, float | int] = {}  # what the file holds: only values a user set
        self._unreadable: str | None = None

    @classmethod
    def open(cls, table: ParamTable, path: str | os.PathLike[str] | None) -> tuple[ParamStore, LoadReport]:
        """A store with the defaults, overlaid with the file at ``path`` when it can be read."""
        store = cls(table, Path(path) if path is not None else None)
        report = store.load()
        return store, report

    def get(self, name: str) -> float | int:
        with self._lock:
            return self.values[self.table[name].name]

    def problems_if(self, name: str, value: float | int) -> list[str]:
        """The rules between parameters (the table's) that setting ``name`` to ``value`` would newly
        break: a combination already broken before is not blamed on this change."""
        with self._lock:
            before = self.table.rule_problems(self.values)
            after = self.table.rule_problems({**self.values, name: value})
        return [p for p in after if p not in before]

    def set(self, name: str, value: object, *, persist: bool = True, check_rules: bool = True) -> float | int:
        """Validate and set; raises ParamError (with the allowed range, or the rule between parameters
        it would break, or why the file cannot be written) and keeps the old value."""
        spec = self.table[name]
        coerced = spec.coerce(value)
        with self._lock:
            if check_rules:
                problems = self.problems_if(spec.name, coerced)
                if problems:
                    others = [n.name for n in self.table if n.name != spec.name and n.name in problems[0]]
                    short = f"{spec.name}: conflicts with {others[0]}" if others else f"{spec.name}: rule broken"
                    raise ParamError(f"{spec.name} = {coerced:g} refused: " + "; ".join(problems), short)
            old = self.values[spec.name]
            old_persisted = self._persisted.get(spec.name)
            self.values[spec.name] = coerced
            if persist and self.path is not None:
                self._persisted[spec.name] = coerced
                try:
                    self.save()
                except ParamError:
                    self.values[spec.name] = old
                    if old_persisted is None:
                        self._persisted.pop(spec.name, None)
                    else:
                        self._persisted[spec.name] = old_persisted
                    raise
        for callback in list(self.on_change):
            callback(spec.name, coerced)
        return coerced

    def snapshot(self) -> dict[str, float | int]:
        with self._lock:
            return dict(self.values)

    def persisted(self) -> dict[str, float | int]:
        """The values the file holds (or will hold at the next save): only those a user set."""
        with self._lock:
            return dict(self._persisted)

    def save(self) -> None:
        """Write the user-set values; ParamError (one line, naming the path) when it cannot be."""
        if self.path is None:
            return
        with self._lock:
            if self._unreadable is not None:
                raise ParamError(f"{self.path}: {self._unreadable}; not overwritten (fix or remove it first)",
                                 "parameter file unreadable")
            if self.path.exists() and not self.path.is_file():
                raise ParamError(f"{self.path}: not a regular file; nothing written", "parameter file unusable")
            body = {"format": FILE_FORMAT, "unit": self.table.unit, "params": dict(self._persisted)}
            try:
                atomic_write_text(self.path, json.dumps(body, indent=2, sort_keys=True) + "\n")
            except OSError as exc:
                raise ParamError(f"{self.path}: cannot write the parameter file ({exc.strerror or exc}); "
                                 "nothing changed", "parameter file not writable") from None

    def load(self) -> LoadReport:
        """Read the file (never writing anything): what was loaded and what was wrong."""
        if self.path is None or not self.path.exists():
            return LoadReport(self.path)
        problems: list[str] = []
        try:
            if not self.path.is_file():
                raise ValueError("not a regular file")
            body = json.loads(self.path.read_text(encoding="utf-8"))
            if not isinstance(body, dict) or body.get("format") != FILE_FORMAT:
                raise ValueError(f"not a {FILE_FORMAT} file")
            if body.get("unit") != self.table.unit:
                raise ValueError(f"file is for unit {body.get('unit')!r}, not {self.table.unit!r}")
            params = body.get("params")
            if not isinstance(params, dict):
                raise ValueError("no 'params' object")
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            self._unreadable = f"unreadable parameter file ({reason})"
            return LoadReport(self.path, 0, (f"{self.path}: {self._unreadable}; left untouched",), True)
        loaded = 0
        with self._lock:
            for name, value in params.items():
                try:
                    coerced = self.table[name].coerce(value)
                except ParamError as exc:
                    problems.append(f"{self.path}: {exc}; kept the default")
                    continue
                self.values[self.table[name].name] = coerced
                self._persisted[self.table[name].name] = coerced
                loaded += 1
        return LoadReport(self.path, loaded, tuple(problems))


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a crash leaves the old or the new content, never half.

    On an error (OSError) the temporary file is removed and ``path`` is as it was."""
    path.parent.mkdir(parents=True, exist_ok=True)
    for stale in path.parent.glob(f".{path.name}.tmp*"):  # left by a crash mid-save
        stale.unlink(missing_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        raise
    try:
        dir_fd = os.open(path.parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dir_fd)
    finally:
        os.close(dir_fd)
