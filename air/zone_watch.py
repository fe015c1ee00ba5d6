"""Who is in the landing zone (pure): the zone's radius, the margin a landing keeps from people,
the persons in it or heading into it, and the hidden persons it keeps.

Xc: the pad; "in the zone": within ``r_scan`` of Xc, horizontally, or within
``r_danger + margin`` of it when that is larger: the margin is ``danger_margin + accuracy_k *
hypot(accuracy, perception_accuracy)`` (accuracy: the vehicle's horizontal position accuracy, as PX4
or the pad fix reports it, ``default_accuracy`` while none is reported: the vehicle is only known
to be that near the pad; ``perception_accuracy``: how far a person may be from where the pad puts
them; the two errors are independent, so their root sum of squares), and beside that (root sum of
squares again) the hold's swing (:mod:`air.hold_watch`): how far PX4 strays from a point it holds,
which the estimate's accuracy does not say; a tracked person whose straight path enters the zone
within ``ZONE_HORIZON_S`` (about a climb out of the props' reach), walking faster than
``ZONE_MIN_SPEED_MPS``, counts as in it.
A person no longer reported who was last seen in the zone did not walk out of the camera's view:
they are hidden (an occlusion burst outlasts the ground tracker's hold), so the landing zone keeps
them where they were last seen for ``hidden_hold_s`` more (for the zone, the spot and its watch).
"""

from __future__ import annotations

import math
from typing import Any

from air.approach import MotionEstimator, closest_approach
from air.hidden_persons import HiddenPersons
from air.hold_watch import HoldWatch
from air.mission_config import MissionConfig
from air.mission_log import r3
from air.mission_types import FeedSnapshot, Person, VehicleSnapshot
from air.pad_geometry import PadGeometry, nearest_first

Zone = list[tuple[float, Person]]
ZONE_HORIZON_S = 2.0
ZONE_MIN_SPEED_MPS = 0.25  # slower fitted speeds are a standing person's noise


class ZoneWatch:
    """The persons around the pad as the landing zone sees them (see the module docstring)."""

    def __init__(self, config: MissionConfig, geometry: PadGeometry, hold: HoldWatch) -> None:
        self._config = config
        self._geometry = geometry
        self._hold = hold
        self.motion = MotionEstimator()
        self._hidden = HiddenPersons(config.hidden_hold_s)

    def accuracy(self, vehicle: VehicleSnapshot) -> float:
        """PX4's horizontal position accuracy (m), or the assumed one while none is reported."""
        return self._config.default_accuracy if vehicle.horizontal_accuracy is None else vehicle.horizontal_accuracy

    def margin(self, vehicle: VehicleSnapshot) -> float:
        """What a landing keeps from people beyond r_danger: the perception margin plus k times the
        vehicle's and the people's horizontal uncertainty together, and the hold's swing beside that."""
        cfg = self._config
        uncertainty = cfg.accuracy_k * math.hypot(self.accuracy(vehicle), cfg.perception_accuracy)
        return cfg.danger_margin + math.hypot(uncertainty, self._hold.swing(vehicle.t))

    def radius(self, vehicle: VehicleSnapshot) -> float:
        return max(self._config.r_scan, self._config.r_danger + self.margin(vehicle))

    def zone(self, feed: FeedSnapshot, vehicle: VehicleSnapshot) -> Zone:
        """Persons in the zone, or heading into it within ZONE_HORIZON_S, nearest first (empty when unknown)."""
        if not feed.known:
            return []
        centre = self._geometry.require_centre()
        pad, radius = (centre[0], centre[1]), self.radius(vehicle)
        zone = []
        for d, p in nearest_first(feed.persons, centre):
            if d > radius:
                velocity = self.motion.velocity(p.track_id)
                if (velocity is None or math.hypot(*velocity) < ZONE_MIN_SPEED_MPS
                        or closest_approach((p.north, p.east), velocity, pad, ZONE_HORIZON_S) > radius):
                    continue
            zone.append((d, p))
        return zone

    def with_hidden(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> FeedSnapshot:
        if not feed.known or self._geometry.centre is None:
            return feed
        centre = self._geometry.centre
        self._hidden.see(vehicle.t, feed.persons)
        hidden = self._hidden.hidden(vehicle.t, feed.persons, (centre[0], centre[1]), self.radius(vehicle))
        if not hidden:
            return feed
        return FeedSnapshot(True, feed.reason, feed.persons + hidden, feed.age_s, feed.frame_seq)


def zone_data(feed: FeedSnapshot, zone: Zone) -> dict[str, Any]:
    data: dict[str, Any] = {"feed_known": feed.known, "persons": len(feed.persons) if feed.known else None,
                            "in_zone": len(zone)}
    if zone:
        data["nearest_m"] = r3(zone[0][0])
        data["nearest_track"] = zone[0][1].track_id
    if not feed.known:
        data["feed_reason"] = feed.reason
    return data
