"""Where the mission's points are, relative to the pad Xc (pure; local NED metres).

Xc (the pad, i.e. the camera) is known once INIT has seen the vehicle: the ``pad_position``
parameter, or the take-off point. Heights are above the pad: ``P.d - h``. Distances to persons are
horizontal (north/east), as in the paper.
"""

from __future__ import annotations

import math

from air.mission_config import MissionConfig
from air.mission_types import Person, Point3, VehicleSnapshot


def horizontal_distance(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    """North/east distance between two points (metres)."""
    return math.hypot(a[0] - b[0], a[1] - b[1])


def nearest_first(persons: tuple[Person, ...], point: tuple[float, ...]) -> list[tuple[float, Person]]:
    """(horizontal distance to ``point``, person), nearest first."""
    return sorted(((horizontal_distance((p.north, p.east), point), p) for p in persons), key=lambda x: x[0])


class PadGeometry:
    """The take-off, waypoint, pre-landing and retreat points around Xc."""

    def __init__(self, config: MissionConfig) -> None:
        self._config = config
        self._centre: Point3 | None = None

    @property
    def centre(self) -> Point3 | None:
        """Xc in local NED, or None until it is known."""
        return self._centre

    def locate(self, centre: Point3 | None) -> None:
        """Xc is ``centre`` (INIT; None when it cannot be known: an airborne start without ``pad_position``)."""
        self._centre = centre

    def require_centre(self) -> Point3:
        if self._centre is None:
            raise RuntimeError("the pad position is not known yet (INIT has not seen the vehicle)")
        return self._centre

    def takeoff_point(self) -> Point3:
        c = self.require_centre()
        return (c[0], c[1], c[2] - self._config.takeoff_alt)

    def waypoint_point(self, index: int) -> Point3:
        c, w = self.require_centre(), self._config.waypoints[index]
        return (c[0] + w[0], c[1] + w[1], c[2] + w[2])

    def prelanding_point(self) -> Point3:
        c = self.require_centre()
        return (c[0], c[1], c[2] - self._config.prelanding_alt)

    def retreat_point(self) -> Point3:
        c, off = self.require_centre(), self._config.retreat_offset
        return (c[0] + off[0], c[1] + off[1], c[2] - self._config.retreat_alt)

    def prelanding_d(self) -> float:
        """D of the pre-landing height."""
        return self.require_centre()[2] - self._config.prelanding_alt

    def kept_altitude(self, vehicle: VehicleSnapshot) -> Point3:
        """Where the vehicle is, but never lower than the pre-landing height."""
        assert vehicle.position is not None
        north, east, down = vehicle.position
        return (north, east, min(down, self.prelanding_d()))

    def safe_d(self, vehicle: VehicleSnapshot) -> float:
        """D of the safe height: ``retreat_alt`` above the pad plus ``accuracy_k`` (PDA_ACC_K, as the
        horizontal margin has it) times PX4's reported vertical accuracy (``default_accuracy`` while
        none is reported), so a drifting height estimate cannot carry the vehicle down to people's
        heads: the accuracy is one standard deviation of the estimate's error, which a slowly
        varying bias exceeds for tens of seconds at a time."""
        return self.require_centre()[2] - self._config.retreat_alt - self._config.accuracy_k * self.vertical_accuracy(vehicle)

    def vertical_accuracy(self, vehicle: VehicleSnapshot) -> float:
        """PX4's reported vertical position accuracy (m), or ``default_accuracy`` while none is reported."""
        return self._config.default_accuracy if vehicle.vertical_accuracy is None else vehicle.vertical_accuracy

    def safe_altitude(self, vehicle: VehicleSnapshot) -> Point3:
        """Where the vehicle is, but never lower than the safe height."""
        assert vehicle.position is not None
        north, east, down = vehicle.position
        return (north, east, min(down, self.safe_d(vehicle)))

    def reached(self, vehicle: VehicleSnapshot, point: tuple[float, ...]) -> bool:
        """Whether the vehicle is within ``waypoint_radius`` of ``point`` horizontally and within
        ``waypoint_vradius`` vertically (PX4's hover wanders differently in the two)."""
        assert vehicle.position is not None
        return (horizontal_distance(vehicle.position, point) <= self._config.waypoint_radius
                and abs(vehicle.position[2] - point[2]) <= self._config.waypoint_vradius)
