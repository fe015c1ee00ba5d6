"""Declarative parameter tables, PX4 style: one table per unit, typed, ranged, documented.

A :class:`ParamTable` is the single source from which the MAVLink parameter server, the parameter
file, the ``panodock params`` CLI and the generated parameter reference are all derived.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Literal

from panodock.params.wire import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32, PARAM_ID_LEN

ParamType = Literal["float", "int32"]
_NAME_RE = re.compile(r"^[A-Z][A-Z0-9_]*$")
_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1


class ParamError(ValueError):
    """A parameter name or value that the table refuses (the message says why and the range).

    ``short`` is the same reason in at most 50 characters (a STATUSTEXT) where the message is longer.
    """

    def __init__(self, message: str, short: str | None = None) -> None:
        super().__init__(message)
        self.short = short if short is not None else message


@dataclass(frozen=True)
class ParamSpec:
    name: str
    type: ParamType
    default: float
    min: float
    max: float
    unit: str
    description: str
    values: tuple[tuple[int, str], ...] = ()  # for enumerated int32 parameters
    reboot_required: bool = False  # a change takes effect at the unit's next start (PX4's @reboot_required)

    def __post_init__(self) -> None:
        if len(self.name) > PARAM_ID_LEN or not _NAME_RE.match(self.name):
            raise ParamError(f"parameter name {self.name!r}: at most {PARAM_ID_LEN} characters "
                             "A-Z, 0-9 and _, starting with a letter")
        if self.type not in ("float", "int32"):
            raise ParamError(f"{self.name}: type must be 'float' or 'int32', not {self.type!r}")
        if not self.min <= self.default <= self.max:
            raise ParamError(f"{self.name}: default {self.default} outside [{self.min}, {self.max}]")
        if self.type == "int32" and not all(float(v).is_integer() for v in (self.default, self.min, self.max)):
            raise ParamError(f"{self.name}: int32 default/min/max must be integers")

    @property
    def mav_type(self) -> int:
        return MAV_PARAM_TYPE_INT32 if self.type == "int32" else MAV_PARAM_TYPE_REAL32

    def range_text(self) -> str:
        fmt = (lambda v: str(int(v))) if self.type == "int32" else (lambda v: f"{v:g}")
        unit = f" {self.unit}" if self.unit else ""
        return f"[{fmt(self.min)}, {fmt(self.max)}]{unit}"

    def coerce(self, value: object) -> float | int:
        """``value`` as this parameter's type, or ParamError saying why not (with the range)."""
        if isinstance(value, str):
            text = value.strip()
            try:
                value = int(text, 0) if self.type == "int32" else float(text)
            except ValueError:
                raise ParamError(f"{self.name}: {value!r} is not a valid {self.type}; "
                                 f"allowed {self.range_text()}") from None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParamError(f"{self.name}: {value!r} is not a number; allowed {self.range_text()}")
        if not math.isfinite(value):
            raise ParamError(f"{self.name}: {value} is not a finite number; allowed {self.range_text()}",
                             f"{self.name}: not a finite number")
        if self.type == "int32":
            if not float(value).is_integer():
                raise ParamError(f"{self.name}: {value} is not an integer; allowed {self.range_text()}",
                                 f"{self.name}: {value:g} is not an integer")
            value = int(value)
            if not _INT32_MIN <= value <= _INT32_MAX:
                raise ParamError(f"{self.name}: {value} does not fit int32")
        else:
            value = float(value)
        if not self.min <= value <= self.max:
            raise ParamError(f"{self.name}: {value:g} outside the allowed range {self.range_text()}",
                             f"{self.name}: {value:g} not in {self.range_text()}")
        if self.values and value not in {v for v, _ in self.values}:
            allowed = ", ".join(f"{v} ({label})" for v, label in self.values)
            raise ParamError(f"{self.name}: {value} is not one of {allowed}", f"{self.name}: {value} not allowed")
        return value


class ParamTable:
    """An ordered, fixed set of :class:`ParamSpec` sharing one name prefix."""

    def __init__(self, unit: str, prefix: str, specs: Iterable[ParamSpec],
                 rules: Callable[[Mapping[str, float | int]], list[str]] | None = None) -> None:
        self.unit = unit
        self.prefix = prefix
        self.rules = rules  # the problems between parameters of a value set, one sentence each (or none)
        self._specs = tuple(specs)
        self._by_name = {s.name: s for s in self._specs}
        if len(self._by_name) != len(self._specs):
            raise ParamError(f"{unit}: duplicate parameter names")
        for spec in self._specs:
            if not spec.name.startswith(prefix):
                raise ParamError(f"{unit}: {spec.name} lacks the common prefix {prefix!r}")

    def __iter__(self) -> Iterator[ParamSpec]:
        return iter(self._specs)

    def __len__(self) -> int:
        return len(self._specs)

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def index(self, name: str) -> int:
        return self._specs.index(self[name])

    def at(self, index: int) -> ParamSpec:
        if not 0 <= index < len(self._specs):
            raise ParamError(f"{self.unit}: no parameter at index {index} (0..{len(self._specs) - 1})")
        return self._specs[index]

    def __getitem__(self, name: str) -> ParamSpec:
        try:
            return self._by_name[name]
        except KeyError:
            raise ParamError(f"{self.unit}: unknown parameter {name!r}") from None

    def rule_problems(self, values: Mapping[str, float | int]) -> list[str]:
        return list(self.rules(values)) if self.rules is not None else []

    def defaults(self) -> dict[str, float | int]:
        return {s.name: (int(s.default) if s.type == "int32" else float(s.default)) for s in self._specs}

    def markdown(self) -> str:
        """The parameter reference of this unit as a markdown table."""
        rows = ["| Name | Type | Default | Range | Applies | Description |", "| --- | --- | --- | --- | --- | --- |"]
        for s in self._specs:
            default = str(int(s.default)) if s.type == "int32" else f"{s.default:g}"
            desc = s.description
            if s.values:
                desc += " Values: " + ", ".join(f"{v} = {label}" for v, label in s.values) + "."
            applies = "after restart" if s.reboot_required else "at once"
            rows.append(f"| `{s.name}` | {s.type} | {default} | {s.range_text()} | {applies} | {desc} |")
        return "\n".join(rows) + "\n"
