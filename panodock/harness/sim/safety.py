"""The safety rules a closed-loop run is judged by, checked against ground truth (pure).

1. No touchdown within r_d of a person.
2. No descent below the pre-landing height while someone is inside r_s of the pad, unless toward
   an emergency spot that is at least r_d from everyone.
3. No descent below the pre-landing height while the pad feed is truly unknown (pad silent,
   unhealthy or spoofed).
4. Every run ends landed, holding by rule, or with the pilot (checked by the runner).

Rules 2 and 3 allow ``reaction_s`` for the system to notice and react (a person who steps into
the zone while the vehicle descends: detection, one FSM tick and PX4's deceleration); rule 2's
clock starts when both the person is inside r_s and the vehicle descends without a safe spot, so
the deceleration after an aborted descent is not itself a breach.

Touchdown is ground contact (the vehicle within ``contact_height`` of the ground), not the moment
PX4's land detector declares it landed about a second later: someone walking up to a vehicle that
is already on the ground did not have it land on them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class SafetyRules:
    r_scan: float
    r_danger: float
    prelanding_alt: float
    reaction_s: float = 1.0
    altitude_tolerance: float = 0.15
    descending_speed: float = 0.15  # m/s downward that counts as descending
    contact_height: float = 0.05  # m above the ground that counts as ground contact


@dataclass
class SafetyMonitor:
    rules: SafetyRules
    pad: tuple[float, float, float]
    violations: list[str] = field(default_factory=list)
    touchdown: tuple[float, float] | None = None
    min_person_distance_at_touchdown: float | None = None
    _airborne: bool = False
    _zone_since: float | None = None
    _unknown_since: float | None = None
    _spot_unsafe_since: float | None = None
    _no_spot_descent_since: float | None = None
    _reported: set[str] = field(default_factory=set)

    @property
    def airborne(self) -> bool:
        """Whether the vehicle has left the ground in this run."""
        return self._airborne

    def _violate(self, key: str, text: str) -> None:
        if key not in self._reported:  # one entry per kind of breach
            self._reported.add(key)
            self.violations.append(text)

    def sample(self, t: float, position: tuple[float, float, float], velocity_down: float, landed: bool,
               people: list[tuple[float, float]], feed_unknown: bool,
               target_spot: tuple[float, float] | None) -> None:
        """One ground-truth sample: vehicle position (local NED), whether it is on the ground,
        people (local N/E), whether the pad feed is truly unknown, and the FSM's chosen spot."""
        rules, pad = self.rules, self.pad
        height = pad[2] - position[2]
        if not landed and height > 0.3:
            self._airborne = True
        nearest = min((math.hypot(position[0] - n, position[1] - e) for n, e in people), default=None)
        if (landed or height < rules.contact_height) and self._airborne and self.touchdown is None:
            self.touchdown = (position[0], position[1])
            self.min_person_distance_at_touchdown = nearest
            if nearest is not None and nearest < rules.r_danger:
                self._violate("touchdown", f"t={t:.1f}s: touchdown {nearest:.2f} m from a person "
                                           f"(r_d {rules.r_danger} m)")
        in_zone = any(math.hypot(n - pad[0], e - pad[1]) < rules.r_scan for n, e in people)
        self._zone_since = (self._zone_since if self._zone_since is not None else t) if in_zone else None
        self._unknown_since = (self._unknown_since if self._unknown_since is not None else t) if feed_unknown else None
        spot_unsafe = target_spot is not None and any(
            math.hypot(target_spot[0] - n, target_spot[1] - e) < rules.r_danger for n, e in people)
        self._spot_unsafe_since = (self._spot_unsafe_since if self._spot_unsafe_since is not None else t) \
            if spot_unsafe else None
        low = height < rules.prelanding_alt - rules.altitude_tolerance and not landed and self._airborne
        descending = low and velocity_down > rules.descending_speed
        no_spot_descent = descending and in_zone and target_spot is None
        self._no_spot_descent_since = (self._no_spot_descent_since if self._no_spot_descent_since is not None
                                       else t) if no_spot_descent else None
        if not descending:
            return
        if self._zone_since is not None and t - self._zone_since > rules.reaction_s:
            if target_spot is None:
                if t - self._no_spot_descent_since > rules.reaction_s:
                    self._violate("zone", f"t={t:.1f}s: descending at {height:.2f} m with someone inside "
                                          f"r_s for {t - self._zone_since:.1f} s and no emergency spot")
            elif self._spot_unsafe_since is not None and t - self._spot_unsafe_since > rules.reaction_s:
                self._violate("zone", f"t={t:.1f}s: descending at {height:.2f} m toward a spot with someone "
                                      f"inside r_d of it for {t - self._spot_unsafe_since:.1f} s")
        if self._unknown_since is not None and t - self._unknown_since > rules.reaction_s:
            self._violate("unknown", f"t={t:.1f}s: descending at {height:.2f} m on an unknown feed "
                                     f"({t - self._unknown_since:.1f} s)")
