"""Checks for the values that go into the mission's frozen dataclasses (pure): each returns the checked
value or raises ValueError naming what was wrong."""

from __future__ import annotations

from typing import Any

from panodock.checks import finite


def vector(value: Any, size: int, what: str) -> tuple[float, ...]:
    """``value`` as ``size`` finite floats."""
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{what} must be {size} numbers, got {value!r}")
    try:
        items = tuple(value)
    except TypeError:
        raise ValueError(f"{what} must be {size} numbers, got {value!r}") from None
    if len(items) != size:
        raise ValueError(f"{what} must have {size} components, got {len(items)}")
    return tuple(finite(v, f"{what}[{i}]") for i, v in enumerate(items))


def optional_vector(value: Any, size: int, what: str) -> tuple[float, ...] | None:
    return None if value is None else vector(value, size, what)


def integer(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{what} must be an integer, got {value!r}")
    return value


def positive(value: Any, what: str) -> float:
    number = finite(value, what)
    if number <= 0.0:
        raise ValueError(f"{what} must be > 0, got {number}")
    return number


def non_negative(value: Any, what: str) -> float:
    number = finite(value, what)
    if number < 0.0:
        raise ValueError(f"{what} must be >= 0, got {number}")
    return number


def set_field(obj: object, name: str, value: Any) -> None:
    """Set a field of a frozen dataclass from its ``__post_init__``."""
    object.__setattr__(obj, name, value)
