"""The air unit's mission state machine: the paper's Algorithm 1 with its gaps closed.

Pure: no sockets, no clock. The shell calls :meth:`Mission.step` with the vehicle and the pad feed
at time ``t`` (at the setpoint rate, e.g. 20 Hz) and streams the returned setpoint, sends the
returned commands, and logs the events. INIT, TAKEOFF, MISSION, the landing mechanics, pilot
takeover and link loss come from :mod:`air.mission_base`.

Landing-zone behaviour (Xc: the pad; "in the zone": within ``r_scan`` of Xc, horizontally)
-------------------------------------------------------------------------------------------
PRELANDING
    Fly to Xc at ``prelanding_alt``. Feed unknown: HOLD there (resume PRELANDING). Someone in
    the zone: RETREAT, or EMERGENCY_LANDING at once when the battery is low. At the point with the
    zone clear (known feed) for ``clear_dwell_s`` in this state: LANDING on the pad.
RETREAT / HOVER
    Fly to Xc + ``retreat_offset`` at ``retreat_alt`` (after a vertical climb to ``prelanding_alt``
    when coming out of a descent); HOVER on arrival. The hover timer starts on entering RETREAT,
    i.e. when the danger was seen. Zone clear for ``clear_dwell_s``: PRELANDING. Someone in the zone
    (known feed) and the timer past ``hover_timeout_s`` or the battery low: EMERGENCY_LANDING. An
    unknown feed keeps it hovering (the timer runs; the emergency waits for a known feed).
EMERGENCY_LANDING
    Solve for a spot with all persons seen (the optimizer weights those in the scan zone and
    keeps every person's danger disc); fly to it at ``prelanding_alt``, then LANDING there. No
    feasible spot: hover where it is (never lower than ``prelanding_alt``), re-solve at most once
    per ``replan_interval_s`` while someone is in the zone, back to PRELANDING once the zone has been
    clear for ``clear_dwell_s``. Someone within ``r_danger`` of the spot before the descent:
    re-plan. Feed unknown: HOLD (resume EMERGENCY_LANDING, which re-plans).
LANDING
    Offboard descent at ``descent_speed`` to below the ground, people watched until touchdown. Pad:
    anyone in the zone aborts (RETREAT, climbing first). Emergency spot: anyone within the watch
    radius of it (``r_danger`` plus half the margin), or a tracked person whose velocity (fitted over
    the last second, :mod:`air.approach`) brings them within it before touchdown, re-plans
    (EMERGENCY_LANDING, climbing first). Feed unknown: HOLD at ``prelanding_alt`` above
    the target (resume PRELANDING for the pad, EMERGENCY_LANDING for a spot). Once in ground
    contact (see ``CONTACT_*``) the descent is committed: nothing aborts it.
HOLD
    Hold the point; the feed known again: back to the resume state. Battery low with the feed
    unknown: ``unknown_lowbat_action`` 0 keeps holding (PX4's battery failsafe acts); 1 lands on the
    pad with PX4's land mode (LAND_HERE above the pad), but only when holding on the way to the pad
    (resume PRELANDING): after people were seen (hover, emergency) a blind landing on the pad is not
    taken, PX4's failsafe acts.

Holding outcome: HOLD, RETREAT/HOVER on an unknown feed, and EMERGENCY_LANDING without a feasible spot.

Decisions
---------
* "Within r_scan" is ``<=``; "within r_danger of the spot" is ``<`` (the optimizer often puts the
  spot exactly on a danger circle, which must not count as unsafe).
* The clear dwell counts only known-clear steps in the current state (RETREAT -> HOVER keeps it),
  also on the way to the point; landing needs the point reached as well.
* The hover timeout is strict (``>``). A timed-out hover whose zone is clear at that moment does
  not land in an emergency: the clear dwell decides (back to PRELANDING).
* One transition per step; entering EMERGENCY_LANDING solves in the same step, and a LAND_HERE
  landing asks the command in the same step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from air.approach import MotionEstimator, closest_approach
from air.mission_base import MissionBase, Point2, Point3, Solver, battery_is_low, battery_text, r3, r3p
from air.mission_types import CommandKind, FeedSnapshot, MissionConfig, Person, Setpoint, State, VehicleSnapshot

__all__ = ["Mission"]

# Ground contact before PX4's land detector says so: low, commanded down for a while, and not moving
# down any more (the ground stops it). The speed carries it: PX4's height estimate wanders by tens
# of centimetres, so height alone would commit in the air.
CONTACT_HEIGHT_M = 0.5
CONTACT_SPEED_MPS = 0.1
CONTACT_AFTER_S = 1.0


class Mission(MissionBase):
    """The air unit's mission state machine (see the module docstring).

    Parameters
    ----------
    config
        Mission parameters.
    solver
        ``LandingProblem -> LandingSolution``; default ``air.landing_optimizer.choose_landing_spot``.
    """

    default_solver_name = "choose_landing_spot"

    def __init__(self, config: MissionConfig, *, solver: Solver | None = None) -> None:
        super().__init__(config, solver=solver)
        self._clear_since: float | None = None
        self._hover_started: float | None = None
        self._hover_accum = 0.0  # seconds hovered in earlier retreats of this approach
        self._watch_radius = config.r_danger
        self._climb_leg: Point3 | None = None
        self._hover_point: Point3 | None = None
        self._resume: State | None = None
        self._landing_on_pad = True
        self._lowbat_noted = False
        self._infeasible_reason: str | None = None
        self._hover_feed_known = True
        self._motion = MotionEstimator()

    @property
    def hover_time(self) -> float | None:
        """Seconds hovered with someone in the zone in this approach (all retreats), or None."""
        if self._hover_started is None or self._t is None or self.state not in (State.RETREAT, State.HOVER):
            return None
        return self._hover_accum + self._t - self._hover_started

    def _observe_feed(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        if feed.known:
            self._motion.update(vehicle.t, feed.persons)

    # ------------------------------------------------------------------------------- tables
    def _logic_for(self, state: State) -> Callable[[VehicleSnapshot, FeedSnapshot], None]:
        own = {
            State.PRELANDING: self._logic_prelanding,
            State.RETREAT: self._logic_hover,
            State.HOVER: self._logic_hover,
            State.EMERGENCY_LANDING: self._logic_emergency,
            State.LANDING: self._logic_watched_landing,
            State.HOLD: self._logic_hold,
        }
        return own.get(state) or super()._logic_for(state)

    def _aim_for(self, state: State) -> Callable[[VehicleSnapshot], Setpoint | None]:
        own = {
            State.PRELANDING: lambda v: Setpoint(self.prelanding_point()),
            State.RETREAT: lambda v: Setpoint(self._climb_leg or self.retreat_point()),
            State.HOVER: lambda v: Setpoint(self._climb_leg or self.retreat_point()),
            State.EMERGENCY_LANDING: self._aim_emergency,
        }
        return own.get(state) or super()._aim_for(state)

    def _entered(self, new: State, old: State) -> None:
        if not (old is State.RETREAT and new is State.HOVER):
            self._clear_since = None
            self._climb_leg = None
        if new is not State.HOLD:
            self._lowbat_noted = False
        self._hover_feed_known = True

    def _is_holding(self) -> bool:
        if self.state in (State.RETREAT, State.HOVER):
            return not self._hover_feed_known  # hovering on an unknown feed: no decision can be taken
        return self.state is State.EMERGENCY_LANDING and self._target_spot is None

    # ------------------------------------------------------------------------------ helpers
    def _zone(self, feed: FeedSnapshot) -> list[tuple[float, Person]]:
        """Persons within r_scan of the pad, nearest first (empty when unknown)."""
        if not feed.known:
            return []
        return [(d, p) for d, p in self._distances(feed.persons, self._require_centre()) if d <= self._config.r_scan]

    def _zone_data(self, feed: FeedSnapshot, zone: list[tuple[float, Person]]) -> dict[str, Any]:
        data: dict[str, Any] = {"feed_known": feed.known, "persons": len(feed.persons) if feed.known else None,
                                "in_zone": len(zone)}
        if zone:
            data["nearest_m"] = r3(zone[0][0])
            data["nearest_track"] = zone[0][1].track_id
        if not feed.known:
            data["feed_reason"] = feed.reason
        return data

    def _clear_for(self, clear: bool) -> float | None:
        """Seconds the zone has been clear (known feed) without a break in this state, or None."""
        assert self._t is not None
        if not clear:
            self._clear_since = None
            return None
        if self._clear_since is None:
            self._clear_since = self._t
        return self._t - self._clear_since

    def _kept_altitude(self, vehicle: VehicleSnapshot) -> Point3:
        """Where the vehicle is, but never lower than the pre-landing height."""
        assert vehicle.position is not None
        north, east, down = vehicle.position
        return (north, east, min(down, self._prelanding_d()))

    def _enter_hold(self, point: Point3, resume: State, reason: str, cause: str, data: dict[str, Any]) -> None:
        self._go(State.HOLD, reason, cause, {**data, "hold_point": r3p(point), "resume": resume.value})
        self._hold_point = point
        self._resume = resume

    def _enter_retreat(self, vehicle: VehicleSnapshot, reason: str, cause: str, data: dict[str, Any],
                       *, climb: bool = False) -> None:
        self._go(State.RETREAT, reason, cause, {**data, "retreat_point": r3p(self.retreat_point())})
        self._hover_started = self._t
        if climb:
            assert vehicle.position is not None
            self._climb_leg = (vehicle.position[0], vehicle.position[1], self._prelanding_d())

    def _enter_emergency(self, vehicle: VehicleSnapshot, feed: FeedSnapshot, reason: str, cause: str,
                         data: dict[str, Any], *, climb: bool = False) -> None:
        self._go(State.EMERGENCY_LANDING, reason, cause, data)
        self._target_spot = None
        self._infeasible_reason = None
        self._hover_point = self._kept_altitude(vehicle)
        if climb:
            self._hover_point = (self._hover_point[0], self._hover_point[1], self._prelanding_d())
            self._climb_leg = self._hover_point
        if self._solve_due():
            self._plan(feed)

    def _plan(self, feed: FeedSnapshot) -> None:
        cfg = self._config
        persons = tuple((p.north, p.east) for p in feed.persons)
        margin = cfg.danger_margin
        solution = self._solve(persons, r_danger=cfg.r_danger + margin)
        if margin > 0 and not solution.feasible:  # no room for the margin: keep r_danger itself
            margin = 0.0
            solution = self._solve(persons)
        self._watch_radius = cfg.r_danger + margin / 2
        data: dict[str, Any] = {"persons": len(persons), "reason": solution.reason, "starts": solution.starts,
                                "margin_m": margin}
        if solution.feasible and solution.spot is not None:
            self._target_spot = (float(solution.spot[0]), float(solution.spot[1]))
            self._infeasible_reason = None
            data.update(spot=r3p(self._target_spot), objective=solution.objective,
                        min_person_distance=solution.min_person_distance)
            self._note(f"landing spot ({self._target_spot[0]:.2f}, {self._target_spot[1]:.2f}) chosen: "
                       f"{solution.reason}", "spot_chosen", data)
            return
        self._target_spot = None
        if solution.reason != self._infeasible_reason:
            self._note(f"no feasible landing spot ({solution.reason}): hovering here, re-solving at most every "
                       f"{self._config.replan_interval_s:g} s", "spot_infeasible", data)
        self._infeasible_reason = solution.reason

    # ----------------------------------------------------------------------------- PRELANDING
    def _logic_prelanding(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        if not feed.known:
            self._enter_hold(self.prelanding_point(), State.PRELANDING,
                             f"pad feed unknown ({feed.reason}): holding at the pre-landing point, not descending",
                             "feed_unknown", self._zone_data(feed, []))
            return
        zone = self._zone(feed)
        data = self._zone_data(feed, zone)
        if zone:
            nearest = zone[0][0]
            if battery_is_low(vehicle, self._config):
                self._enter_emergency(vehicle, feed, f"person at {nearest:.2f} m within r_scan "
                                      f"{self._config.r_scan:g} m and battery low ({battery_text(vehicle)}): "
                                      "emergency landing without hovering", "person_in_zone_battery_low", data)
            elif self._hover_accum > self._config.hover_timeout_s:
                self._enter_emergency(vehicle, feed, f"person at {nearest:.2f} m within r_scan "
                                      f"{self._config.r_scan:g} m again after hovering {self._hover_accum:.2f} s "
                                      f"in all (timeout {self._config.hover_timeout_s:g} s): emergency landing",
                                      "hover_timeout", {**data, "hovered_s": r3(self._hover_accum)})
            else:
                self._enter_retreat(vehicle, f"person at {nearest:.2f} m within r_scan {self._config.r_scan:g} m: "
                                    "retreating to hover", "person_in_zone", data)
            return
        clear_for = self._clear_for(True)
        assert clear_for is not None
        if clear_for >= self._config.clear_dwell_s and self._reached(vehicle, self.prelanding_point()):
            centre = self._require_centre()
            self._go(State.LANDING, f"zone clear for {clear_for:.2f} s at the pre-landing point: landing on the pad",
                     "zone_clear", {**data, "clear_s": r3(clear_for), "target": r3p((centre[0], centre[1]))})
            self._landing_on_pad = True
            self._start_offboard_descent((centre[0], centre[1]), vehicle)

    # ------------------------------------------------------------------------- RETREAT / HOVER
    def _logic_hover(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        cfg = self._config
        assert self._t is not None and self._hover_started is not None
        if self._climb_leg is not None and self._reached(vehicle, self._climb_leg):
            self._climb_leg = None
        hovered = self._hover_accum + self._t - self._hover_started
        if self.state is State.RETREAT and self._climb_leg is None and self._reached(vehicle, self.retreat_point()):
            self._go(State.HOVER, f"at the retreat point: hovering ({hovered:.2f} s since the danger was seen)",
                     "retreat_reached", {"timer_s": r3(hovered), "position": r3p(vehicle.position)})
            return
        if feed.known != self._hover_feed_known:
            self._hover_feed_known = feed.known
            self._note("pad feed known again" if feed.known else f"pad feed unknown ({feed.reason}): keep hovering, "
                       "the timer runs; an emergency landing waits for a known feed", "feed_known" if feed.known
                       else "feed_unknown", {**self._zone_data(feed, []), "timer_s": r3(hovered)})
        if not feed.known:
            self._clear_for(False)
            return
        zone = self._zone(feed)
        data = {**self._zone_data(feed, zone), "timer_s": r3(hovered)}
        if not zone:
            clear_for = self._clear_for(True)
            assert clear_for is not None
            if clear_for >= cfg.clear_dwell_s:
                self._hover_accum = hovered  # a person who comes back does not restart the hover timeout
                self._go(State.PRELANDING, f"zone clear for {clear_for:.2f} s: resuming pre-landing",
                         "zone_clear", {**data, "clear_s": r3(clear_for), "hovered_s": r3(hovered)})
            return
        self._clear_for(False)
        if battery_is_low(vehicle, cfg):
            self._enter_emergency(vehicle, feed, f"battery low ({battery_text(vehicle)}) while hovering with a "
                                  f"person at {zone[0][0]:.2f} m: emergency landing", "battery_low", data)
        elif hovered > cfg.hover_timeout_s:
            self._enter_emergency(vehicle, feed, f"hovered {hovered:.2f} s > timeout {cfg.hover_timeout_s:g} s with a "
                                  f"person at {zone[0][0]:.2f} m: emergency landing", "hover_timeout", data)

    # ---------------------------------------------------------------------- EMERGENCY_LANDING
    def _logic_emergency(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        cfg = self._config
        if not feed.known:
            self._enter_hold(self._kept_altitude(vehicle), State.EMERGENCY_LANDING,
                             f"pad feed unknown ({feed.reason}) during the emergency landing: holding, not descending",
                             "feed_unknown", {**self._zone_data(feed, []), "spot": r3p(self._target_spot)})
            return
        if self._climb_leg is not None and self._reached(vehicle, self._climb_leg):
            self._climb_leg = None
        zone = self._zone(feed)
        spot = self._target_spot
        if spot is None:
            clear_for = self._clear_for(not zone)
            if clear_for is not None and clear_for >= cfg.clear_dwell_s:
                self._go(State.PRELANDING, f"zone clear for {clear_for:.2f} s while no spot was found: back to "
                         "pre-landing", "zone_clear", {**self._zone_data(feed, zone), "clear_s": r3(clear_for)})
            elif zone and self._solve_due():
                self._plan(feed)
            return
        danger = [(d, p) for d, p in self._distances(feed.persons, spot) if d < self._watch_radius]
        if danger:
            self._note(f"person at {danger[0][0]:.2f} m from the spot, within {self._watch_radius:g} m: "
                       "re-planning", "spot_unsafe", {"spot": r3p(spot), "distance_m": r3(danger[0][0])})
            self._target_spot = None
            self._hover_point = self._kept_altitude(vehicle)
            if self._solve_due():
                self._plan(feed)
            return
        if self._climb_leg is None and self._reached(vehicle, (spot[0], spot[1], self._prelanding_d())):
            self._go(State.LANDING, f"above the emergency spot ({spot[0]:.2f}, {spot[1]:.2f}): descending",
                     "spot_reached", {**self._zone_data(feed, zone), "target": r3p(spot)})
            self._landing_on_pad = False
            self._start_offboard_descent(spot, vehicle)

    def _aim_emergency(self, vehicle: VehicleSnapshot) -> Setpoint:
        if self._climb_leg is not None:
            return Setpoint(self._climb_leg)
        if self._target_spot is not None:
            return Setpoint((self._target_spot[0], self._target_spot[1], self._prelanding_d()))
        assert self._hover_point is not None
        return Setpoint(self._hover_point)

    # --------------------------------------------------------------------------------- LANDING
    def _logic_watched_landing(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        if self._landing_by_px4:
            self._logic_landing(vehicle, feed)
            return
        if self._logic_touchdown(vehicle):
            return
        assert vehicle.position is not None and self._centre is not None
        if self._ground_contact(vehicle):
            return  # on the ground in all but name: climbing back out, blind or not, is the worse act
        cfg = self._config
        assert self._landing_target is not None
        target: Point2 = self._landing_target
        if not feed.known:
            resume = State.PRELANDING if self._landing_on_pad else State.EMERGENCY_LANDING
            self._enter_hold((target[0], target[1], self._prelanding_d()), resume,
                             f"pad feed unknown ({feed.reason}) during the descent: stopping, climbing to the "
                             "pre-landing height and holding", "feed_unknown", self._zone_data(feed, []))
            return
        if self._landing_on_pad:
            zone = self._zone(feed)
            if zone:
                self._enter_retreat(vehicle, f"person at {zone[0][0]:.2f} m within r_scan {cfg.r_scan:g} m during "
                                    "the descent: landing aborted, climbing back", "landing_aborted",
                                    self._zone_data(feed, zone), climb=True)
            return
        danger = [(d, p) for d, p in self._distances(feed.persons, target) if d < self._watch_radius]
        if danger:
            self._enter_emergency(vehicle, feed, f"person at {danger[0][0]:.2f} m from the spot, within "
                                  f"{self._watch_radius:g} m, during the descent: climbing and re-planning",
                                  "spot_unsafe", {"spot": r3p(target), "distance_m": r3(danger[0][0])}, climb=True)
            return
        to_touchdown_s = max(0.0, self._centre[2] - vehicle.position[2]) / cfg.descent_speed
        for person in feed.persons:
            velocity = self._motion.velocity(person.track_id)
            if velocity is None:
                continue
            nearest = closest_approach((person.north, person.east), velocity, target, to_touchdown_s)
            if nearest < self._watch_radius:
                speed = (velocity[0] ** 2 + velocity[1] ** 2) ** 0.5
                self._enter_emergency(vehicle, feed, f"person heading for the spot at {speed:.1f} m/s: within "
                                      f"{nearest:.2f} m of it before touchdown in {to_touchdown_s:.1f} s: climbing "
                                      "and re-planning", "spot_approached",
                                      {"spot": r3p(target), "predicted_distance_m": r3(nearest),
                                       "speed_mps": r3(speed), "to_touchdown_s": r3(to_touchdown_s)}, climb=True)
                return

    def _ground_contact(self, vehicle: VehicleSnapshot) -> bool:
        assert vehicle.position is not None and self._centre is not None and self._t is not None
        if self._descent_start is None or self._t - self._descent_start[0] < CONTACT_AFTER_S:
            return False
        low = self._centre[2] - vehicle.position[2] < CONTACT_HEIGHT_M
        return low and vehicle.velocity is not None and vehicle.velocity[2] < CONTACT_SPEED_MPS

    # ------------------------------------------------------------------------------------ HOLD
    def _logic_hold(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        resume = self._resume
        if resume is None:
            return
        if feed.known:
            zone = self._zone(feed)
            self._go(resume, f"pad feed known again: resuming {resume.value}", "feed_known",
                     self._zone_data(feed, zone))
            if resume is State.EMERGENCY_LANDING:
                self._target_spot = None
                self._hover_point = self._hold_point
            return
        if not battery_is_low(vehicle, self._config):
            return
        data = {"battery_remaining": vehicle.battery_remaining, "battery_low": vehicle.battery_low,
                "feed_reason": feed.reason, "action": self._config.unknown_lowbat_action}
        if self._config.unknown_lowbat_action == 1 and resume is State.PRELANDING and self._can_ask(
                CommandKind.LAND_HERE):
            # HOLD with resume PRELANDING always holds at the pre-landing point above the pad.
            if self._reached(vehicle, self.prelanding_point()):
                self._go(State.LANDING, f"battery low ({battery_text(vehicle)}) with the pad feed unknown "
                         f"({feed.reason}): landing on the pad with PX4's land mode", "battery_low_feed_unknown", data)
                self._start_px4_land(vehicle, stream_until_accepted=True)
        elif not self._lowbat_noted:
            self._lowbat_noted = True
            self._note(f"battery low ({battery_text(vehicle)}) with the pad feed unknown: holding; PX4's battery "
                       "failsafe acts", "battery_low_feed_unknown", data)
