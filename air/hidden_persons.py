"""Persons the feed no longer reports, kept where they were last seen (pure).

A person standing beside the pad does not walk out of the camera's view unseen: when they stop
being reported, an occlusion burst and the misses around it outlasted the ground tracker's hold.
Both the take-off zone (:mod:`air.takeoff_gate`) and the landing zone (:mod:`air.zone_watch`) keep
such a person where they were last seen for ``hold_s`` more.
"""

from __future__ import annotations

from collections.abc import Iterable

from air.mission_types import Person
from air.pad_geometry import horizontal_distance


class HiddenPersons:
    """The last report of each person seen, and who of them is hidden now."""

    def __init__(self, hold_s: float) -> None:
        self._hold_s = hold_s
        self._seen: dict[int, tuple[float, Person]] = {}  # track id -> when and where last reported

    def see(self, t: float, persons: Iterable[Person]) -> None:
        """``persons`` reported at ``t``."""
        for p in persons:
            self._seen[p.track_id] = (t, p)

    def hidden(self, t: float, reported: Iterable[Person], centre: tuple[float, float],
               radius: float) -> tuple[Person, ...]:
        """The persons seen within ``hold_s`` before ``t``, not in ``reported``, last seen within
        ``radius`` of ``centre`` (horizontally); older memories are forgotten."""
        for track_id in [k for k, (seen, _) in self._seen.items() if t - seen > self._hold_s]:
            del self._seen[track_id]
        now = {p.track_id for p in reported}
        return tuple(p for track_id, (_, p) in self._seen.items()
                     if track_id not in now and horizontal_distance((p.north, p.east), centre) <= radius)
