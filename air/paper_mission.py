"""The paper's Algorithm 1 ("Safe landing algorithm") as written, for comparison with ``Mission``.

Same interface as :class:`air.mission.Mission`. INIT (stream, OFFBOARD, arm), TAKEOFF, MISSION,
the land command, touchdown, pilot takeover and PX4 link loss are the same flight part
(:mod:`air.flight`); what differs is the algorithm's own part:

* ``bbox_callback`` runs once per NEW pad frame (a ``frame_seq`` not seen just before): when a
  person is within ``r_s`` (``r_scan``) of the camera, ``EMERGENCY`` is set and ``danger_counter``
  grows by one (once per message: the loop breaks). When ``danger_counter >= danger_threshold``
  and not yet ``EMERGENCY_LANDING``: the persons within ``r_s`` in that message go to the
  optimizer (called once; ``paper_single_start`` unless another solver is passed in), the
  pre-landing position is shifted by the result, and ``EMERGENCY_LANDING`` is set. Neither flag, nor the counter, is ever reset.
* The main loop: PRELANDING streams ``retreat_pos`` while ``EMERGENCY and not EMERGENCY_LANDING``
  ("hover and wait"), else ``prelanding_pos``; LANDING streams nothing and sends the land command.

What the text leaves open, and what this module does
----------------------------------------------------
1. When the callback runs: it is a subscriber, so in every mode from the first message on (also
   during take-off and the mission, and on the ground before take-off) once the camera position is
   known. A person near the pad during the mission therefore already sets EMERGENCY, and 300 such
   messages before pre-landing trigger the optimizer before the vehicle is back.
2. What a "message" is: a feed snapshot whose ``frame_seq`` differs from the previous one counted
   (a snapshot without ``frame_seq`` counts every step). An unknown feed (stale, unsigned,
   unhealthy) delivers no message: it is "no person", nothing is counted, and landing goes on.
3. ``box.dist``: the horizontal distance from the camera (Xc) to the person.
4. Leaving PRELANDING is not in the algorithm: LANDING starts when the streamed ``prelanding_pos``
   is reached (within ``waypoint_radius``) and the retreat branch is not active, i.e. with no
   EMERGENCY, or with EMERGENCY_LANDING at the shifted point. TAKEOFF -> MISSION -> PRELANDING
   (reached / waypoints done) is the flight part's.
5. ``retreat_pos`` is not defined: Xc + ``retreat_offset`` at ``retreat_alt`` (the authors' code
   hovers 2.5 m above the pad). The retreat branch has no exit other than the counter: if the person
   leaves before ``danger_threshold`` messages, the vehicle hovers there for good.
6. ``optim_search(X_ppl, x_s, x_r, x_l, alpha)`` works in the camera frame (the search box is
   ``[-r_l, r_l]``), so ``X_o`` is an offset from Xc: ``X_o = spot - Xc``. When the optimizer ends
   outside a constraint ``paper_single_start`` gives no spot; then ``X_o = (0, 0)`` (the landing
   point stays above the pad) and EMERGENCY_LANDING is still set, as the algorithm sets it
   unconditionally.
7. ``land_command()``: PX4's land mode at the current position (LAND_HERE), sent once and
   retried on refusal, not re-sent every loop; the setpoint is None from the first LANDING step,
   as written. Nobody is watched after the spot is chosen or during the descent.
8. The battery: the algorithm's line "cond" has only the counter, but the text says the vehicle
   "can also resort to this behavior [the emergency landing] ... when the battery is low". This
   variant takes the text at its word with the mission's own low-battery condition
   (:func:`air.battery.battery_is_low`, shared for a fair comparison): a low battery cuts TAKEOFF
   and MISSION short (to PRELANDING, as the mission does), and with EMERGENCY set and the battery
   low the optimizer is called at once (persons within r_s of the newest message), as if the
   counter had reached the threshold. With no EMERGENCY a low battery lands on the pad as usual.
9. The state names report the algorithm's branches: PRELANDING (default branch), RETREAT / HOVER
   (retreat branch, HOVER once ``retreat_pos`` was reached), EMERGENCY_LANDING (the shifted
   pre-landing point), LANDING. The flags and the counter are properties.
"""

from __future__ import annotations

from air.battery import battery_is_low, battery_text
from air.flight import Flight
from air.landing_optimizer import LandingSolution, paper_single_start
from air.landing_spot import LandingSpots, Solver
from air.mission_config import MissionConfig
from air.mission_log import r3, r3p
from air.mission_types import (
    CommandKind,
    Decision,
    Event,
    FeedSnapshot,
    Point2,
    Point3,
    Setpoint,
    State,
    VehicleSnapshot,
)
from air.pad_geometry import nearest_first
from air.state_plan import StatePlan

__all__ = ["PaperMission"]

_PRELANDING_STATES = (State.PRELANDING, State.RETREAT, State.HOVER, State.EMERGENCY_LANDING)


class PaperMission:
    """Algorithm 1 of the paper as written (see the module docstring).

    Parameters
    ----------
    config
        Mission parameters; ``danger_threshold`` is the message count (300 = 15 s at 20 Hz).
    solver
        ``LandingProblem -> LandingSolution``; default ``air.landing_optimizer.paper_single_start``.
    """

    def __init__(self, config: MissionConfig, *, solver: Solver | None = None) -> None:
        self._flight = Flight(config, battery_cuts_transit=True)  # the shared low-battery condition
        self._log = self._flight.log
        self._geometry = self._flight.geometry
        self._spots = LandingSpots(config, self._log, self._geometry,
                                   paper_single_start if solver is None else solver)
        self._emergency = False
        self._emergency_landing = False
        self._danger_counter = 0
        self._messages = 0
        self._seq_seen = False
        self._last_seq: int | None = None
        self._offset: Point2 = (0.0, 0.0)
        self._inside: tuple[Point2, ...] = ()
        self._target_spot: Point2 | None = None
        self._plan = StatePlan(
            logic=dict.fromkeys(_PRELANDING_STATES, self._logic_prelanding),
            aim={State.RETREAT: lambda v: Setpoint(self._geometry.retreat_point()),
                 State.HOVER: lambda v: Setpoint(self._geometry.retreat_point()),
                 State.PRELANDING: lambda v: Setpoint(self.landing_point()),
                 State.EMERGENCY_LANDING: lambda v: Setpoint(self.landing_point())},
            observe=self._bbox_callback,
        )

    # ----------------------------------------------------------------------------- the surface
    @property
    def config(self) -> MissionConfig:
        return self._flight.config

    @property
    def state(self) -> State:
        return self._log.state

    @property
    def events(self) -> tuple[Event, ...]:
        return self._log.events

    @property
    def outcome(self) -> str | None:
        """"landed", "holding", "pilot", "aborted", or None while the mission goes on."""
        return self._log.outcome(holding=False)

    @property
    def centre(self) -> Point3 | None:
        """Xc: the pad / camera position in local NED (None until INIT knows it)."""
        return self._geometry.centre

    @property
    def target_spot(self) -> Point2 | None:
        """The optimizer's spot (north, east), or None."""
        return self._target_spot

    @property
    def landing_solution(self) -> LandingSolution | None:
        """The optimizer's solution, or None before it was called."""
        return self._spots.solution

    def command_result(self, kind: CommandKind, accepted: bool, t: float, detail: str = "") -> None:
        """Report a COMMAND_ACK (or a timeout as ``accepted=False``); it counts at the next step."""
        self._flight.command_result(kind, accepted, t, detail)

    def step(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> Decision:
        """Advance to ``vehicle.t`` and say what to stream and send now."""
        return self._flight.step(vehicle, feed, self._plan)

    # ------------------------------------------------------------------------ the algorithm's own
    @property
    def emergency(self) -> bool:
        """The algorithm's EMERGENCY flag (never cleared)."""
        return self._emergency

    @property
    def emergency_landing(self) -> bool:
        """The algorithm's EMERGENCY_LANDING flag (never cleared)."""
        return self._emergency_landing

    @property
    def danger_counter(self) -> int:
        """Messages with a person within r_s so far (never reset)."""
        return self._danger_counter

    @property
    def messages(self) -> int:
        """Pad messages the callback has processed."""
        return self._messages

    def landing_point(self) -> Point3:
        """``prelanding_pos``: above the pad, shifted by ``X_o`` once EMERGENCY_LANDING is set."""
        base = self._geometry.prelanding_point()
        return (base[0] + self._offset[0], base[1] + self._offset[1], base[2])

    # ------------------------------------------------------------------------- bbox_callback
    def _bbox_callback(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        centre = self._geometry.centre
        if centre is None or not feed.known:
            return
        seq = feed.frame_seq
        if seq is not None and self._seq_seen and seq == self._last_seq:
            return
        self._seq_seen, self._last_seq = seq is not None, seq
        self._messages += 1
        r_s = self.config.r_scan
        inside = [(d, p) for d, p in nearest_first(feed.persons, centre) if d <= r_s]
        self._inside = tuple((p.north, p.east) for _, p in inside)
        if inside:
            if not self._emergency:
                self._log.note(f"person at {inside[0][0]:.2f} m within r_s {r_s:g} m: EMERGENCY set (never "
                               "cleared)", "emergency_set", {"distance_m": r3(inside[0][0]), "frame_seq": seq})
            self._emergency = True
            self._danger_counter += 1
        if self._danger_counter >= self.config.danger_threshold and not self._emergency_landing:
            self._call_optimizer(tuple((p.north, p.east) for _, p in inside), seq)

    def _transit_battery_low(self, vehicle: VehicleSnapshot) -> bool:
        """The text's "when the battery is low": the mission's own condition."""
        return battery_is_low(vehicle, self.config)

    def _call_optimizer(self, persons: tuple[Point2, ...], seq: int | None, *, why: str = "") -> None:
        centre = self._geometry.require_centre()
        solution = self._spots.solve(persons)
        data = {"persons": len(persons), "danger_counter": self._danger_counter, "frame_seq": seq,
                "feasible": solution.feasible, "reason": solution.reason}
        if solution.spot is not None:
            self._offset = (solution.spot[0] - centre[0], solution.spot[1] - centre[1])
            self._target_spot = (float(solution.spot[0]), float(solution.spot[1]))
            text = f"spot ({solution.spot[0]:.2f}, {solution.spot[1]:.2f})"
        else:
            text = f"no spot ({solution.reason}): pre-landing point left above the pad"
        self._emergency_landing = True
        why = why or f"danger counter reached {self.config.danger_threshold}"
        self._log.note(f"{why}: optimizer called once, {text}; "
                       "EMERGENCY_LANDING set", "emergency_landing_set",
                       {**data, "spot": r3p(self._target_spot), "offset": r3p(self._offset)})

    # ------------------------------------------------------------------ PRELANDING branches
    def _logic_prelanding(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        threshold = self.config.danger_threshold
        counts = {"danger_counter": self._danger_counter, "danger_threshold": threshold}
        if self._emergency and not self._emergency_landing and self._transit_battery_low(vehicle):
            self._call_optimizer(self._inside, self._last_seq, why=f"battery low ({battery_text(vehicle)}) with "
                                 "EMERGENCY set")
        if self._emergency and not self._emergency_landing:
            if self.state is State.RETREAT and self._geometry.reached(vehicle, self._geometry.retreat_point()):
                self._log.go(State.HOVER, "at the retreat point: hovering until the danger counter reaches "
                             f"{threshold} (now {self._danger_counter})", "retreat_reached", counts)
            elif self.state is State.PRELANDING:
                self._log.go(State.RETREAT, "EMERGENCY is set: to the retreat point to hover and wait",
                             "emergency_retreat", {**counts, "retreat_point": r3p(self._geometry.retreat_point())})
            return
        point = self.landing_point()
        if self._emergency_landing and self.state is not State.EMERGENCY_LANDING:
            self._log.go(State.EMERGENCY_LANDING, "EMERGENCY_LANDING is set: flying to the shifted pre-landing "
                         f"point ({point[0]:.2f}, {point[1]:.2f})", "emergency_landing",
                         {**counts, "landing_point": r3p(point)})
            return
        if self._geometry.reached(vehicle, point):
            if self._emergency_landing:
                text = "shifted pre-landing point reached"
            else:
                text = "pre-landing point reached with no EMERGENCY"
            self._log.go(State.LANDING, f"{text}: land command", "prelanding_reached",
                         {**counts, "landing_point": r3p(point)})
            self._flight.land_with_px4(vehicle, stream_until_accepted=False)
