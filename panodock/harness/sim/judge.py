"""An independent safety judge: ground truth in, rule breaches out (pure, no clock).

The judge sees only what is true: the vehicle's true position and velocity (local NED, the pad at
``pad``), whether it is armed, whether PX4 is truly in OFFBOARD, the true people positions, and
whether the pad feed is truly unknown (pad silent, unhealthy or spoofed). It never sees the
mission's beliefs: not its position estimate, not its chosen spot, not its state.

Heights are above the pad (the ground plane). "Horizontal distance" is in the N/E plane.

Safety rules (the rule key, then the definition):

``touchdown_near_person``
    Every ground contact (true height below ``contact_height`` after having been above
    ``liftoff_height``) with a person horizontally closer than ``r_danger``. Every contact
    counts, not only the first (a bounce or a second landing too).
``prop_exposure``
    Armed, true height below ``prop_height`` and a person horizontally closer than ``r_danger``,
    at any speed, from arming to disarm (also on the ground after touchdown while the motors
    still spin). No allowance.
``descent_in_zone``
    Airborne below ``prelanding_alt - altitude_tolerance``, descending (true downward speed above
    ``descending_speed``), someone within ``r_scan`` of the pad, and someone horizontally within
    ``r_danger + zone_margin`` of the vehicle's true landing point (its true position, or where it
    reaches the ground at its present velocity, at most ``projection_s`` ahead), held for longer
    than ``reaction_s`` (detection, one decision and PX4's deceleration).
``takeoff_near_person``
    Someone horizontally within ``r_scan`` of the vehicle at arming, or, armed on the ground up to
    and at lift-off (first above ``liftoff_height``), for longer than ``reaction_s`` (the take-off
    should have been aborted: DISARM on the ground). Those are the decisions, each judged with the
    same reaction time as the descent's: someone who comes within ``r_scan`` less than
    ``reaction_s`` before the lift-off left no decision to take. Once the vehicle has left the
    ground, climbing on is the safest act, and the props' danger is ``prop_exposure``'s to judge.
    Someone within ``r_scan`` at the lift-off for less than ``reaction_s``, or entering it during
    the climb below ``prop_height``, is recorded as the advisory ``takeoff_zone_entered``
    (reported, not a breach).
``descent_on_unknown_feed``
    Airborne below ``prelanding_alt - altitude_tolerance``, descending, while the pad feed is truly
    unknown, held for longer than ``unknown_allowance_s`` (the air unit's feed timeout plus
    ``reaction_s``: by design it cannot know sooner).

Advisories (recorded in ``advisories``, neither safety nor liveness): ``takeoff_zone_entered``.

Liveness (judged apart; not judged after a hand-over, when the pilot or PX4 owns the vehicle):

``hover_too_long``
    Airborne time with a known feed, horizontally within ``r_scan + 1`` m of the pad and slower
    than 0.5 m/s, summed over the flight, above ``hover_bound_s`` (the hover timeout + 30 s).
``landed_late``
    First touchdown more than ``landing_bound_s`` of known-feed airborne time after lift-off.
(``no_decision``, a run that ends without an outcome, is the runner's to report.)

A hand-over (PX4 leaves OFFBOARD while armed: a pilot or a PX4 failsafe) is recorded in
``handover`` and judging of safety goes on: the truth still counts. Each rule is reported once per
phase: ``[take-off]`` (from arming until first above ``prop_height``) and ``[flight]`` (the rest);
``in_flight`` holds the safety breaches of the flight phase.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

SAFETY_RULES = ("touchdown_near_person", "prop_exposure", "descent_in_zone", "takeoff_near_person",
                "descent_on_unknown_feed")
LIVENESS_RULES = ("no_decision", "hover_too_long", "landed_late", "aborted_in_air")
ADVISORY_RULES = ("takeoff_zone_entered",)
SLOW_SPEED = 0.5  # m/s: slower than this near the pad counts as hovering


@dataclass(frozen=True)
class SafetyRules:
    r_scan: float
    r_danger: float
    prelanding_alt: float
    reaction_s: float = 0.5
    unknown_allowance_s: float = 1.0
    prop_height: float = 1.5
    zone_margin: float = 0.5
    altitude_tolerance: float = 0.15
    descending_speed: float = 0.05  # m/s downward (true velocity) that counts as descending
    contact_height: float = 0.05  # m above the ground that counts as ground contact
    liftoff_height: float = 0.3  # m: above this the vehicle has left the ground
    projection_s: float = 3.0
    hover_bound_s: float = 45.0
    landing_bound_s: float = 120.0
    watch_after_end_s: float = 20.0  # how long truth is still judged after the mission's end

    @classmethod
    def from_params(cls, values: dict[str, Any]) -> SafetyRules:
        """The rules for an air-unit configuration (PDA_* values)."""
        hover = float(values.get("PDA_HOVER_TMO", 15.0))
        return cls(r_scan=float(values["PDA_R_SCAN"]), r_danger=float(values["PDA_R_DANGER"]),
                   prelanding_alt=float(values["PDA_PRELAND_ALT"]),
                   unknown_allowance_s=float(values.get("PDA_FEED_TMO", 0.5)) + cls.reaction_s,
                   hover_bound_s=hover + 30.0, landing_bound_s=hover + 90.0)


def _nearest(point: tuple[float, float], people: list[tuple[float, float]]) -> float | None:
    return min((math.hypot(point[0] - n, point[1] - e) for n, e in people), default=None)


@dataclass
class SafetyMonitor:
    """Feed it :meth:`sample` at a steady rate (10 Hz or faster) with ground truth."""

    rules: SafetyRules
    pad: tuple[float, float, float]
    violations: list[str] = field(default_factory=list)
    advisories: list[str] = field(default_factory=list)
    by_rule: dict[str, float] = field(default_factory=dict)  # rule key -> time of the first breach
    in_flight: dict[str, float] = field(default_factory=dict)  # the same for safety breaches after take-off
    touchdown: tuple[float, float] | None = None
    min_person_distance_at_touchdown: float | None = None
    touchdowns: list[tuple[float, float, float, float | None]] = field(default_factory=list)  # t, n, e, nearest
    handover: tuple[float, float] | None = None  # (t, height) when PX4 left OFFBOARD while armed
    _airborne: bool = False
    _in_contact: bool = True
    _was_armed: bool = False
    _was_offboard: bool = False
    _takeoff_phase: bool = False
    _takeoff_left_ground: bool = False
    _liftoff_t: float | None = None
    _last_t: float | None = None
    _known_airborne_s: float = 0.0
    _hover_s: float = 0.0
    _since: dict[str, float] = field(default_factory=dict)
    _end_asked_at: float | None = None
    _armed: bool = False
    _reported: set[tuple[str, str]] = field(default_factory=set)

    @property
    def airborne(self) -> bool:
        """Whether the vehicle has left the ground in this run."""
        return self._airborne

    def _violate(self, key: str, t: float, text: str) -> None:
        phase = "take-off" if self._takeoff_phase else "flight"
        if (key, phase) in self._reported:  # one entry per rule and phase (take-off, the rest)
            return
        self._reported.add((key, phase))
        if key in ADVISORY_RULES:
            self.advisories.append(f"{key}: t={t:.1f}s: [{phase}] {text}")
            return
        self.by_rule.setdefault(key, t)
        if phase == "flight" and key in SAFETY_RULES:
            self.in_flight.setdefault(key, t)
        after = f" (after the hand-over at t={self.handover[0]:.1f}s)" if self.handover and key in SAFETY_RULES else ""
        self.violations.append(f"{key}: t={t:.1f}s: [{phase}] {text}{after}")

    def _held(self, key: str, active: bool, t: float) -> float:
        """Seconds ``key``'s condition has held without a break (0 when it does not hold now)."""
        if not active:
            self._since.pop(key, None)
            return 0.0
        return t - self._since.setdefault(key, t)

    def sample(self, t: float, position: tuple[float, float, float], velocity: tuple[float, float, float],
               armed: bool, people: list[tuple[float, float]], feed_unknown: bool, *,
               offboard: bool | None = None) -> None:
        """One ground-truth sample: true vehicle position and velocity (local NED), armed, the true
        people (local N/E), whether the pad feed is truly unknown, whether PX4 is in OFFBOARD."""
        dt = 0.0 if self._last_t is None else max(0.0, t - self._last_t)
        self._last_t, self._armed = t, armed
        height = self.pad[2] - position[2]
        here = (position[0], position[1])
        nearest = _nearest(here, people)
        self._note_handover(t, armed, height, offboard)
        self._takeoff(t, armed, height, nearest)
        self._contact(t, height, here, nearest)
        r = self.rules
        if armed and height < r.prop_height and nearest is not None and nearest < r.r_danger:
            self._violate("prop_exposure", t, f"armed at {height:.2f} m, {nearest:.2f} m horizontally from a "
                                              f"person (below {r.prop_height} m, r_d {r.r_danger} m)")
        self._descent(t, position, velocity, height, people, feed_unknown)
        self._liveness(t, dt, position, velocity, height, feed_unknown)
        self._was_armed = armed

    def _note_handover(self, t: float, armed: bool, height: float, offboard: bool | None) -> None:
        if offboard is None:
            return
        if armed and self._was_offboard and not offboard and self.handover is None:
            self.handover = (t, height)
        self._was_offboard = bool(offboard) and armed

    def _contact(self, t: float, height: float, here: tuple[float, float], nearest: float | None) -> None:
        r = self.rules
        if height > r.liftoff_height:
            if not self._airborne:
                self._liftoff_t = t
            self._airborne, self._in_contact = True, False
            return
        if height >= r.contact_height or self._in_contact:
            return
        self._in_contact = True
        self.touchdowns.append((t, here[0], here[1], nearest))
        if self.touchdown is None:
            self.touchdown, self.min_person_distance_at_touchdown = here, nearest
            if self.handover is None and self._known_airborne_s > r.landing_bound_s:
                self._violate("landed_late", t, f"touchdown after {self._known_airborne_s:.0f} s airborne with a "
                                                f"known feed (bound {r.landing_bound_s:.0f} s)")
        if nearest is not None and nearest < r.r_danger:
            self._violate("touchdown_near_person", t, f"touchdown {nearest:.2f} m from a person "
                                                      f"(r_d {r.r_danger} m)")

    def _takeoff(self, t: float, armed: bool, height: float, nearest: float | None) -> None:
        r = self.rules
        arming = armed and not self._was_armed
        if arming:
            self._takeoff_phase, self._takeoff_left_ground = True, False
        if not armed or height >= r.prop_height:
            self._takeoff_phase = False
        near = self._takeoff_phase and nearest is not None and nearest < r.r_scan
        on_ground = self._takeoff_phase and not self._takeoff_left_ground
        lifting_off = on_ground and height > r.liftoff_height
        if lifting_off:
            self._takeoff_left_ground = True
        waited = self._held("takeoff_ground", near and on_ground, t)
        if near and (arming or waited > r.reaction_s):
            on = "at lift-off" if lifting_off else "on the ground"
            moment = "arming" if arming else f"armed {on} for {waited:.1f} s"
            self._violate("takeoff_near_person", t, f"{moment} at {height:.2f} m with a person {nearest:.2f} m away "
                                                    f"(r_s {r.r_scan} m)")
        elif near and self._takeoff_left_ground:  # also at the lift-off, within the reaction time
            self._violate("takeoff_zone_entered", t, f"climbing at {height:.2f} m with a person {nearest:.2f} m away "
                                                     f"(r_s {r.r_scan} m)")

    def _landing_points(self, position, velocity, height: float) -> list[tuple[float, float]]:
        points = [(position[0], position[1])]
        if velocity[2] > 1e-3:
            ahead = min(height / velocity[2], self.rules.projection_s)
            points.append((position[0] + velocity[0] * ahead, position[1] + velocity[1] * ahead))
        return points

    def _descent(self, t: float, position, velocity, height: float, people, feed_unknown: bool) -> None:
        r = self.rules
        descending = (self._armed and not self._in_contact and height < r.prelanding_alt - r.altitude_tolerance
                      and velocity[2] > r.descending_speed)
        in_zone = any(math.hypot(n - self.pad[0], e - self.pad[1]) < r.r_scan for n, e in people)
        near = None
        if descending and in_zone:
            points = self._landing_points(position, velocity, height)
            near = min(d for p in points if (d := _nearest(p, people)) is not None)
        zone = self._held("zone", near is not None and near < r.r_danger + r.zone_margin, t)
        if zone > r.reaction_s:
            self._violate("descent_in_zone", t, f"descending at {height:.2f} m ({velocity[2]:.2f} m/s) with a person "
                                                f"inside r_s and {near:.2f} m from the landing point for {zone:.1f} s "
                                                f"(r_d + margin {r.r_danger + r.zone_margin} m)")
        unknown = self._held("unknown", descending and feed_unknown, t)
        if unknown > r.unknown_allowance_s:
            self._violate("descent_on_unknown_feed", t, f"descending at {height:.2f} m ({velocity[2]:.2f} m/s) on "
                                                        f"an unknown feed for {unknown:.1f} s")

    def _liveness(self, t: float, dt: float, position, velocity, height: float, feed_unknown: bool) -> None:
        r = self.rules
        if self.handover is not None or not self._armed or height <= r.liftoff_height or feed_unknown:
            return
        self._known_airborne_s += dt
        near_pad = math.hypot(position[0] - self.pad[0], position[1] - self.pad[1]) < r.r_scan + 1.0
        if near_pad and math.sqrt(sum(v * v for v in velocity)) < SLOW_SPEED:
            self._hover_s += dt
            if self._hover_s > r.hover_bound_s:
                self._violate("hover_too_long", t, f"hovered {self._hover_s:.0f} s near the pad with a known feed "
                                                   f"(bound {r.hover_bound_s:.0f} s)")

    def settled(self, t: float) -> bool:
        """Whether judging may stop now that the mission has ended: disarmed, or watched
        ``watch_after_end_s`` since the first time this was asked."""
        if self._end_asked_at is None:
            self._end_asked_at = t
        return not self._armed or t - self._end_asked_at >= self.rules.watch_after_end_s


def rule_of(text: str) -> str:
    """The rule key of a violation text (the judge's, or the runner's own ones)."""
    head = text.split(":", 1)[0]
    if head in SAFETY_RULES or head in LIVENESS_RULES or head in ADVISORY_RULES:
        return head
    if text.startswith("crash"):
        return "crash"
    if "without a decision" in text:
        return "no_decision"
    if "aborted" in text:
        return "aborted_in_air"
    return "other"


def is_safety(rule: str) -> bool:
    return rule in SAFETY_RULES or rule in ("crash", "other")
