"""What a mission's landing-zone part gives the flight (:class:`air.flight.Flight`): for each state
it owns, what to decide and what to stream, and what it does first with every feed."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from air.mission_types import FeedSnapshot, Setpoint, State, VehicleSnapshot  # noqa: F401 (Setpoint: in Aim)

Logic = Callable[[VehicleSnapshot, FeedSnapshot], None]
Aim = Callable[[VehicleSnapshot], "Setpoint | None"]


def _ignore(vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
    """Nothing to do."""


@dataclass(frozen=True)
class StatePlan:
    """What a mission adds to the flight: the decisions (``logic``) and setpoints (``aim``) of the
    states it owns, and what it does first with every feed (``observe``, in every non-terminal step,
    also while PX4's link is lost)."""

    logic: Mapping[State, Logic] = field(default_factory=dict)
    aim: Mapping[State, Aim] = field(default_factory=dict)
    observe: Logic = _ignore
