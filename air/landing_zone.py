"""The landing zone (pure): the mission's states between the flight and the touchdown.

Xc: the pad; who is "in the zone", and the hidden persons kept there: :mod:`air.zone_watch`.
The safe height: ``retreat_alt`` above the pad plus ``accuracy_k`` times PX4's reported vertical
accuracy (:meth:`air.pad_geometry.PadGeometry.safe_d`); every wait with people near (retreat, hover, the
emergency's approach and hover, HOLD) is at or above it, so neither the people nor a drifting
height estimate meet the props.

PRELANDING
    Fly to Xc at ``prelanding_alt``. Feed unknown: HOLD above Xc at the safe height (resume
    PRELANDING). Someone in
    the zone: RETREAT, or EMERGENCY_LANDING at once when the battery is low. At the point with the
    zone clear (known feed) for ``clear_dwell_s`` in this state: LANDING on the pad.
RETREAT / HOVER
    Fly to Xc + ``retreat_offset`` at the safe height (after a vertical climb to it when coming out
    of a descent); HOVER on arrival (or after 2 s within 1 m of it: PX4's hold wanders). The hover
    timer counts the time hovering at the retreat point, as the paper's danger counter does (it
    counts detections while the vehicle hovers and waits there): it starts on arrival (HOVER), not
    while flying there. Zone clear for
    ``clear_dwell_s``: PRELANDING. Someone in the zone (known feed) and the timer past
    ``hover_timeout_s`` or the battery low: EMERGENCY_LANDING. An unknown feed keeps it hovering
    (the timer runs; the emergency waits for a known feed).
EMERGENCY_LANDING
    Climb to the safe height first (vertically, where the vehicle is); then solve for a spot with
    all persons seen, keeping ``r_danger`` plus the zone watch's margin (perception and position) from each
    (:mod:`air.landing_spot`; no spot when that does not fit); fly to it at the safe height, then
    LANDING there. No feasible spot: hover at the safe height, re-solve at most once per
    ``replan_interval_s`` while someone is in the zone, back to PRELANDING once the zone has been
    clear for ``clear_dwell_s``. Someone within the watch radius of the spot before the descent:
    re-plan. Each re-plan (here or from the descent) counts; after ``replan_max`` of them in one
    approach no spot is planned any more: hover at the safe height until the zone clears (holding),
    unless the battery is low (then it goes on planning: a landing is needed). Nothing fits within
    ``r_search``: the search widens up to ``emergency_search_max``; with the battery low and still
    nothing, the accuracy part of the margin is halved, then dropped (:mod:`air.landing_spot`).
    Feed unknown: HOLD at the safe height (resume EMERGENCY_LANDING, which re-plans).
LANDING
    Offboard descent (:mod:`air.descent`), people watched until touchdown. Pad: anyone in the zone
    aborts (RETREAT, climbing first). Emergency spot: anyone within the watch radius of it, or a
    tracked person whose velocity (fitted over the last second, :mod:`air.approach`) brings them
    within it before touchdown (walking: ``APPROACH_MIN_SPEED`` or faster), re-plans
    (EMERGENCY_LANDING, climbing to the safe height first).
    Feed unknown: HOLD at the safe height above the target (resume PRELANDING for the pad,
    EMERGENCY_LANDING for a spot). Once in ground contact the descent is committed: nothing aborts it;
    someone near the props then stops the motors (:mod:`air.motor_stop`). Nor does anyone in its
    committed last decimetres (:meth:`air.descent.Descent.committed`).
HOLD
    Hold the point; the feed known again: back to the resume state. Battery low with the feed
    unknown: ``unknown_lowbat_action`` 0 keeps holding (PX4's battery failsafe acts); 1 lands on the
    pad with PX4's land mode (LAND_HERE above the pad), but only when holding above the pad
    (resume PRELANDING): after people were seen (hover, emergency) a blind landing on the pad is not
    taken, PX4's failsafe acts.

A flight taken back after a restart (:mod:`air.flight`) holds at the safe height and, once there
with a known feed, resumes PRELANDING.

Holding outcome: HOLD, RETREAT/HOVER on an unknown feed, and EMERGENCY_LANDING without a feasible
spot (or with no re-plan left).

Decisions
---------
* "Within r_scan" is ``<=``; "within the watch radius of the spot" is ``<`` (the optimizer often
  puts the spot exactly on a danger circle, which must not count as unsafe).
* The clear dwell (:mod:`air.dwell`) counts only known-clear steps in the current state (RETREAT ->
  HOVER keeps it), also on the way to the point; landing needs the point reached as well.
* The hover timeout is strict (``>``) and adds up over the retreats of one approach. A timed-out
  hover whose zone is clear at that moment does not land in an emergency: the clear dwell decides.
* One transition per step; entering EMERGENCY_LANDING solves in the same step, and a LAND_HERE
  landing asks the command in the same step.
"""

from __future__ import annotations

from typing import Any

from air.approach import closest_approach
from air.battery import battery_is_low, battery_text
from air.dwell import Dwell
from air.flight import Flight
from air.landing_spot import LandingSpots, Solver
from air.mission_log import r3, r3p
from air.motor_stop import motor_stop_reason
from air.mission_types import CommandKind, FeedSnapshot, Point3, Setpoint, State, VehicleSnapshot
from air.pad_geometry import horizontal_distance, nearest_first
from air.state_plan import StatePlan
from air.zone_watch import ZoneWatch, zone_data

APPROACH_MIN_SPEED = 0.4  # m/s: slower fitted velocities (a second of noisy bearings) make no walker
# PX4's position hold wanders from its setpoint: on PX4 SITL up to 0.9 m in its own estimate for
# many seconds (its heading estimate drifting in the hover), so PDA_WP_RADIUS may never be met. The
# retreat point also counts as reached after SETTLE_S within SETTLE_RADIUS_M of it: hovering there.
SETTLE_RADIUS_M = 1.0
SETTLE_S = 2.0


class LandingZone:
    """The mission's landing-zone states on a :class:`~air.flight.Flight` (see the module docstring);
    :attr:`plan` gives them to :meth:`Flight.step`."""

    def __init__(self, flight: Flight, solver: Solver) -> None:
        self._flight = flight
        self._config = flight.config
        self._log = flight.log
        self._geometry = flight.geometry
        self.spots = LandingSpots(flight.config, flight.log, flight.geometry, solver)
        self._clear = Dwell(self._config.clear_dwell_s)
        self._hover = Dwell(self._config.hover_timeout_s, strict=True)
        self._settle = Dwell(SETTLE_S)
        self._climb_leg: Point3 | None = None
        self._hover_point: Point3 | None = None
        self._replans = 0
        self._withheld = False
        self._landing_on_pad = True
        self._lowbat_noted = False
        self._hover_feed_known = True
        self._watch = ZoneWatch(flight.config, flight.geometry, flight.hold_watch)
        self._log.on_enter(self._entered)
        self.plan = StatePlan(
            logic={
                State.PRELANDING: self._remembering(self._logic_prelanding),
                State.RETREAT: self._remembering(self._logic_hover),
                State.HOVER: self._remembering(self._logic_hover),
                State.EMERGENCY_LANDING: self._remembering(self._logic_emergency),
                State.LANDING: self._remembering(self._logic_watched_landing),
                State.HOLD: self._remembering(self._logic_hold),
            },
            aim={
                State.PRELANDING: lambda v: Setpoint(self._geometry.prelanding_point(), pad_relative=True),
                State.RETREAT: lambda v: Setpoint(self._climb_leg or self._retreat_point(v)),
                State.HOVER: lambda v: Setpoint(self._climb_leg or self._retreat_point(v)),
                State.EMERGENCY_LANDING: self._aim_emergency,
            },
            observe=self._observe,
        )

    @property
    def hover_time(self) -> float | None:
        """Seconds hovered at the retreat point in this approach (all retreats), or None."""
        if not self._log.started or self._log.state not in (State.RETREAT, State.HOVER):
            return None
        elapsed = self._hover.elapsed(self._log.t)
        return self._hover.banked if elapsed is None else elapsed

    def is_holding(self) -> bool:
        """Whether the state waits with no decision it can take (see "Holding outcome")."""
        if self._log.state in (State.RETREAT, State.HOVER):
            return not self._hover_feed_known  # hovering on an unknown feed: no decision can be taken
        return self._log.state is State.EMERGENCY_LANDING and self.spots.spot is None and self._climb_leg is None

    def _observe(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        if feed.known:
            self._watch.motion.update(vehicle.t, feed.persons)

    def _remembering(self, logic):
        """``logic`` given the feed with the hidden persons added (see the module docstring)."""
        def with_memory(vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
            logic(vehicle, self._watch.with_hidden(vehicle, feed))
        return with_memory

    def _entered(self, new: State, old: State) -> None:
        if not (old is State.RETREAT and new is State.HOVER):
            self._clear.stop()
            self._climb_leg = None
        if new is not State.HOLD:
            self._lowbat_noted = False
        if new is State.PRELANDING:  # a new approach: re-plans counted afresh
            self._replans, self._withheld = 0, False
        self._hover_feed_known = True

    # ------------------------------------------------------------------------------ helpers
    def _retreat_point(self, vehicle: VehicleSnapshot) -> Point3:
        """The retreat point, at the safe height when that is higher."""
        n, e, d = self._geometry.retreat_point()
        return (n, e, min(d, self._geometry.safe_d(vehicle)))

    def _climbed(self, vehicle: VehicleSnapshot) -> None:
        if self._climb_leg is not None and self._geometry.reached(vehicle, self._climb_leg):
            self._climb_leg = None

    def _enter_hold(self, point: Point3, resume: State, reason: str, cause: str, data: dict[str, Any]) -> None:
        self._flight.hold(point, reason, cause, {**data, "hold_point": r3p(point), "resume": resume.value},
                          resume=resume)

    def _at_retreat_point(self, vehicle: VehicleSnapshot, t: float) -> bool:
        """Within PDA_WP_RADIUS / PDA_WP_VRAD of it, or settled near it (:data:`SETTLE_RADIUS_M`)."""
        assert vehicle.position is not None
        point = self._retreat_point(vehicle)
        near = (horizontal_distance(vehicle.position, point) <= SETTLE_RADIUS_M
                and abs(vehicle.position[2] - point[2]) <= self._config.waypoint_vradius)
        settled = self._settle.enough(self._settle.hold(near, t))
        return self._geometry.reached(vehicle, point) or settled

    def _enter_retreat(self, vehicle: VehicleSnapshot, reason: str, cause: str, data: dict[str, Any],
                       *, climb: bool = False) -> None:
        self._log.go(State.RETREAT, reason, cause, {**data, "retreat_point": r3p(self._retreat_point(vehicle))})
        self._hover.stop()  # the hover timer starts at the retreat point (HOVER); banked time is kept
        self._settle.stop()
        if climb:
            self._climb_leg = self._geometry.safe_altitude(vehicle)

    def _enter_emergency(self, vehicle: VehicleSnapshot, feed: FeedSnapshot, reason: str, cause: str,
                         data: dict[str, Any], *, climb: bool = False) -> None:
        self._log.go(State.EMERGENCY_LANDING, reason, cause, data)
        self.spots.forget(reason_too=True)
        if climb:
            self._replan_counted(data)
        self._climb_to_safe_height(vehicle)
        if self._may_plan(vehicle):
            self._plan(vehicle, feed)

    def _climb_to_safe_height(self, vehicle: VehicleSnapshot) -> None:
        """Hover where the vehicle is at the safe height, climbing there first when lower."""
        self._hover_point = self._geometry.safe_altitude(vehicle)
        assert vehicle.position is not None
        if vehicle.position[2] > self._hover_point[2] + self._config.waypoint_radius:
            self._climb_leg = self._hover_point

    def _replan_counted(self, data: dict[str, Any]) -> None:
        self._replans += 1
        if self._replans > self._config.replan_max and not self._withheld:
            self._withheld = True
            self._log.note(f"{self._replans - 1} re-plans in this approach (at most {self._config.replan_max}): no "
                           "more spots; holding at the safe height until the zone clears", "replans_exhausted",
                           {**data, "replans": self._replans - 1})

    def _may_plan(self, vehicle: VehicleSnapshot) -> bool:
        """A solve now: not climbing, due, and re-plans left (or the battery low: a landing is needed,
        and holding would only wait for PX4's battery failsafe to fly home to the pad)."""
        withheld = self._withheld and not battery_is_low(vehicle, self._config)
        return self._climb_leg is None and not withheld and self.spots.due()

    def _plan(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        cfg, margin = self._config, self._watch.margin(vehicle)
        accuracy_term = margin - cfg.danger_margin
        fallback = (cfg.danger_margin + accuracy_term / 2, cfg.danger_margin) \
            if battery_is_low(vehicle, cfg) and accuracy_term > 0 else ()
        self.spots.plan(feed, margin=margin, accuracy=self._watch.accuracy(vehicle), widen=True,
                        fallback_margins=fallback)

    # ----------------------------------------------------------------------------- PRELANDING
    def _logic_prelanding(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        cfg = self._config
        if not feed.known:
            centre = self._geometry.require_centre()
            self._enter_hold((centre[0], centre[1], self._geometry.safe_d(vehicle)), State.PRELANDING,
                             f"pad feed unknown ({feed.reason}): holding above the pad at the safe height, not "
                             "descending", "feed_unknown", zone_data(feed, []))
            return
        zone = self._watch.zone(feed, vehicle)
        data = zone_data(feed, zone)
        if zone:
            nearest, hovered = zone[0][0], self._hover.banked
            if battery_is_low(vehicle, cfg):
                self._enter_emergency(vehicle, feed, f"person at {nearest:.2f} m within r_scan {cfg.r_scan:g} m "
                                      f"and battery low ({battery_text(vehicle)}): emergency landing without "
                                      "hovering", "person_in_zone_battery_low", data)
            elif self._hover.enough(hovered):
                self._enter_emergency(vehicle, feed, f"person at {nearest:.2f} m within r_scan {cfg.r_scan:g} m "
                                      f"again after hovering {hovered:.2f} s in all (timeout "
                                      f"{cfg.hover_timeout_s:g} s): emergency landing", "hover_timeout",
                                      {**data, "hovered_s": r3(hovered)})
            else:
                self._enter_retreat(vehicle, f"person at {nearest:.2f} m within r_scan {cfg.r_scan:g} m: "
                                    "retreating to hover", "person_in_zone", data)
            return
        clear_for = self._clear.hold(True, self._log.t)
        assert clear_for is not None
        if self._clear.enough(clear_for) and self._geometry.reached(vehicle, self._geometry.prelanding_point()):
            centre = self._geometry.require_centre()
            self._log.go(State.LANDING, f"zone clear for {clear_for:.2f} s at the pre-landing point: landing on "
                         "the pad", "zone_clear",
                         {**data, "clear_s": r3(clear_for), "target": r3p((centre[0], centre[1]))})
            self._landing_on_pad = True
            self._flight.land_offboard((centre[0], centre[1]), vehicle)

    # ------------------------------------------------------------------------- RETREAT / HOVER
    def _logic_hover(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        cfg, t = self._config, self._log.t
        self._climbed(vehicle)
        if self._log.state is State.RETREAT and self._climb_leg is None and self._at_retreat_point(vehicle, t):
            self._hover.start(t)
            self._log.go(State.HOVER, f"at the retreat point: hovering ({self._hover.banked:.2f} s hovered before "
                         "in this approach)", "retreat_reached",
                         {"timer_s": r3(self._hover.banked), "position": r3p(vehicle.position)})
            return
        hovered = self._hover.elapsed(t)
        if hovered is None:  # flying to the retreat point: only earlier hovers count
            hovered = self._hover.banked
        if feed.known != self._hover_feed_known:
            self._hover_feed_known = feed.known
            self._log.note("pad feed known again" if feed.known else f"pad feed unknown ({feed.reason}): keep "
                           "hovering, the timer runs; an emergency landing waits for a known feed",
                           "feed_known" if feed.known else "feed_unknown",
                           {**zone_data(feed, []), "timer_s": r3(hovered)})
        if not feed.known:
            self._clear.hold(False, t)
            return
        zone = self._watch.zone(feed, vehicle)
        data = {**zone_data(feed, zone), "timer_s": r3(hovered)}
        clear_for = self._clear.hold(not zone, t)
        if not zone:
            if self._clear.enough(clear_for):
                self._hover.bank(t)  # a person who comes back does not restart the hover timeout
                self._log.go(State.PRELANDING, f"zone clear for {clear_for:.2f} s: resuming pre-landing",
                             "zone_clear", {**data, "clear_s": r3(clear_for), "hovered_s": r3(hovered)})
            return
        if battery_is_low(vehicle, cfg):
            self._enter_emergency(vehicle, feed, f"battery low ({battery_text(vehicle)}) while hovering with a "
                                  f"person at {zone[0][0]:.2f} m: emergency landing", "battery_low", data)
        elif self._hover.enough(hovered):
            self._enter_emergency(vehicle, feed, f"hovered {hovered:.2f} s > timeout {cfg.hover_timeout_s:g} s with "
                                  f"a person at {zone[0][0]:.2f} m: emergency landing", "hover_timeout", data)

    # ---------------------------------------------------------------------- EMERGENCY_LANDING
    def _logic_emergency(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        spots = self.spots
        if not feed.known:
            self._enter_hold(self._geometry.safe_altitude(vehicle), State.EMERGENCY_LANDING,
                             f"pad feed unknown ({feed.reason}) during the emergency landing: holding at the safe "
                             "height, not descending", "feed_unknown", {**zone_data(feed, []),
                                                                        "spot": r3p(spots.spot)})
            return
        self._climbed(vehicle)
        zone = self._watch.zone(feed, vehicle)
        spot = spots.spot
        if spot is None:
            clear_for = self._clear.hold(not zone, self._log.t)
            if self._clear.enough(clear_for):
                self._log.go(State.PRELANDING, f"zone clear for {clear_for:.2f} s while no spot was found: back to "
                             "pre-landing", "zone_clear", {**zone_data(feed, zone), "clear_s": r3(clear_for)})
            elif zone and self._may_plan(vehicle):
                self._plan(vehicle, feed)
            return
        danger = [(d, p) for d, p in nearest_first(feed.persons, spot) if d < spots.watch_radius]
        if danger:
            data = {"spot": r3p(spot), "distance_m": r3(danger[0][0])}
            self._log.note(f"person at {danger[0][0]:.2f} m from the spot, within {spots.watch_radius:g} m: "
                           "re-planning", "spot_unsafe", data)
            spots.forget()
            self._replan_counted(data)
            self._climb_to_safe_height(vehicle)
            if self._may_plan(vehicle):
                self._plan(vehicle, feed)
            return
        above_spot = (spot[0], spot[1], self._geometry.safe_d(vehicle))
        if self._climb_leg is None and self._geometry.reached(vehicle, above_spot):
            self._log.go(State.LANDING, f"above the emergency spot ({spot[0]:.2f}, {spot[1]:.2f}) at the safe "
                         "height: descending", "spot_reached", {**zone_data(feed, zone), "target": r3p(spot)})
            self._landing_on_pad = False
            self._flight.land_offboard(spot, vehicle)

    def _aim_emergency(self, vehicle: VehicleSnapshot) -> Setpoint:
        if self._climb_leg is not None:
            return Setpoint(self._climb_leg)
        spot = self.spots.spot
        if spot is not None:
            return Setpoint((spot[0], spot[1], self._geometry.safe_d(vehicle)), pad_relative=True)
        assert self._hover_point is not None
        return Setpoint(self._hover_point)

    # --------------------------------------------------------------------------------- LANDING
    def _logic_watched_landing(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        descent = self._flight.descent
        if descent.by_px4:
            self._flight.logic_landing(vehicle, feed)
            return
        if descent.touchdown(vehicle):
            return
        if descent.in_ground_contact(vehicle):  # on the ground in all but name: climbing back out is the worse act
            why = motor_stop_reason(vehicle, feed, self._watch.motion, self._config.r_danger + self._watch.margin(vehicle),
                                    descent.contact_s())
            if why is not None:
                descent.stop_motors(why)
            return
        target = descent.target
        assert target is not None
        if not feed.known:
            resume = State.PRELANDING if self._landing_on_pad else State.EMERGENCY_LANDING
            self._enter_hold((target[0], target[1], self._geometry.safe_d(vehicle)), resume,
                             f"pad feed unknown ({feed.reason}) during the descent: stopping, climbing to the "
                             "safe height and holding", "feed_unknown", zone_data(feed, []))
            return
        if descent.committed(vehicle):  # landing, then the motor stop, is less exposure than a climb out
            return
        if self._landing_on_pad:
            zone = self._watch.zone(feed, vehicle)
            if zone:
                radius = self._watch.radius(vehicle)
                self._enter_retreat(vehicle, f"person at {zone[0][0]:.2f} m in the zone ({radius:g} m) during the "
                                    "descent: landing aborted, climbing back", "landing_aborted",
                                    zone_data(feed, zone), climb=True)
            return
        self._watch_spot(vehicle, feed, target)

    def _watch_spot(self, vehicle: VehicleSnapshot, feed: FeedSnapshot, target: tuple[float, float]) -> None:
        """The descent to an emergency spot: re-plan when someone is, or is about to be, too near it."""
        radius = self.spots.watch_radius
        danger = [(d, p) for d, p in nearest_first(feed.persons, target) if d < radius]
        if danger:
            self._enter_emergency(vehicle, feed, f"person at {danger[0][0]:.2f} m from the spot, within "
                                  f"{radius:g} m, during the descent: climbing to the safe height and re-planning",
                                  "spot_unsafe", {"spot": r3p(target), "distance_m": r3(danger[0][0])}, climb=True)
            return
        assert vehicle.position is not None
        to_touchdown_s = self._flight.descent.time_to_touchdown(vehicle)
        for person in feed.persons:
            velocity = self._watch.motion.velocity(person.track_id)
            speed = 0.0 if velocity is None else (velocity[0] ** 2 + velocity[1] ** 2) ** 0.5
            if velocity is None or speed < APPROACH_MIN_SPEED:
                continue  # a standing person's fitted velocity is noise: the watch radius covers them
            nearest = closest_approach((person.north, person.east), velocity, target, to_touchdown_s)
            if nearest < radius:
                self._enter_emergency(vehicle, feed, f"person heading for the spot at {speed:.1f} m/s: within "
                                      f"{nearest:.2f} m of it before touchdown in {to_touchdown_s:.1f} s: climbing "
                                      "to the safe height and re-planning", "spot_approached",
                                      {"spot": r3p(target), "predicted_distance_m": r3(nearest),
                                       "speed_mps": r3(speed), "to_touchdown_s": r3(to_touchdown_s)}, climb=True)
                return

    # ------------------------------------------------------------------------------------ HOLD
    def _logic_hold(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        resume = self._flight.hold_resume
        if resume is not None and not self._flight.hold_settled(vehicle):
            return
        if resume is None and (feed.known or self._geometry.centre is None):
            return  # holding for good (PX4 refused to land, no pad known): the operator decides
        if feed.known:
            self._log.go(resume, f"pad feed known: resuming {resume.value}", "feed_known",
                         zone_data(feed, self._watch.zone(feed, vehicle)))
            if resume is State.EMERGENCY_LANDING:
                self.spots.forget()
                self._hover_point = self._flight.hold_point
            return
        if not battery_is_low(vehicle, self._config):
            return
        action = self._config.unknown_lowbat_action
        data = {"battery_remaining": vehicle.battery_remaining, "battery_low": vehicle.battery_low,
                "feed_reason": feed.reason, "action": action}
        hold, centre = self._flight.hold_point, self._geometry.require_centre()
        above_pad = hold is not None and (hold[0], hold[1]) == (centre[0], centre[1])
        if (action == 1 and resume is State.PRELANDING and above_pad
                and self._flight.commands.can_ask(CommandKind.LAND_HERE)):
            if self._geometry.reached(vehicle, hold):
                self._log.go(State.LANDING, f"battery low ({battery_text(vehicle)}) with the pad feed unknown "
                             f"({feed.reason}): landing on the pad with PX4's land mode", "battery_low_feed_unknown",
                             data)
                self._flight.land_with_px4(vehicle, stream_until_accepted=True)
        elif not self._lowbat_noted:
            self._lowbat_noted = True
            self._log.note(f"battery low ({battery_text(vehicle)}) with the pad feed unknown: holding; PX4's battery "
                           "failsafe acts", "battery_low_feed_unknown", data)
