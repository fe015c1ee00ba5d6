"""Input checks shared by the pure cores: numbers that must be finite, with a message saying what."""

from __future__ import annotations

import math
from typing import Any


def finite(value: Any, what: str) -> float:
    """``value`` as a finite float, or ValueError naming ``what`` and the bad value."""
    if isinstance(value, (bool, str, bytes)):
        raise ValueError(f"{what} must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{what} must be finite, got {number}")
    return number
