"""Flight plumbing shared by the mission state machines (``Mission`` and ``PaperMission``).

What lives here is what both variants do the same way: the INIT handshake (stream, OFFBOARD, arm,
with retries and back-off), take-off and waypoints, the landing mechanics (an offboard descent
ramp, or PX4's own land mode), touchdown and disarm, pilot takeover, PX4 link loss, command
tracking (``air.mission_commands``), and the event log. Each variant adds the logic of its
landing-zone states.

Decisions
---------
* Time is ``VehicleSnapshot.t``; it must never go backwards (ValueError).
* Command results reported with :meth:`MissionBase.command_result` take effect at the next
  :meth:`MissionBase.step`. A command with no result after ``command_timeout_s`` counts as failed
  (the shell may also report the timeout; whichever comes first counts, the other is ignored).
  Results for a command that is not outstanding are ignored.
* Failed SET_OFFBOARD / ARM / LAND_HERE / DISARM are retried after ``offboard_backoff_s * 2**(n-1)``
  (n: failed attempts so far), at most ``offboard_retries`` times after the first try.
* INIT asks ARM only once an accepted SET_OFFBOARD ack and the OFFBOARD mode have both been seen;
  an accepted ack whose mode does not show within ``command_timeout_s`` counts as a failure.
* "Airborne at start": landed_state 2, 3 or 4, or armed while not reported on the ground.
  In OFFBOARD it holds there for good (HOLD, no take-off, no landing: the operator decides);
  otherwise ABORTED without ever commanding.
* Pilot takeover: once OFFBOARD has been seen, the main mode other than OFFBOARD while armed is
  PILOT, except PX4's AUTO.LAND after our own LAND_HERE and anything after our own touchdown.
  Out of OFFBOARD while disarmed during INIT: ABORTED (never re-enter OFFBOARD).
* Disarmed: LANDED in LANDING, and also elsewhere when PX4 reports the vehicle on the ground after
  a descent of this flight (PX4's auto-disarm after a touchdown the mission was climbing out of);
  ABORTED otherwise.
* PX4 link loss (not connected, or no position): no decision at all; the last setpoint's
  position is held without its velocity feed-forward (a descent stops where it had got to rather
  than going on blind); one event when it goes and one when it comes back.
* The offboard descent ramps D from where the vehicle is down at ``descent_speed`` to
  ``below_ground_m`` under the pad's ground level (flat ground is assumed for emergency spots).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from air.mission_commands import CommandBook, CommandSlot
from air.mission_types import (
    LANDED_IN_AIR,
    LANDED_LANDING,
    LANDED_ON_GROUND,
    LANDED_TAKEOFF,
    MAIN_MODE_AUTO,
    MAIN_MODE_OFFBOARD,
    SUB_MODE_AUTO_LAND,
    TERMINAL_STATES,
    CommandKind,
    CommandRequest,
    Decision,
    Event,
    FeedSnapshot,
    MissionConfig,
    Person,
    Setpoint,
    State,
    VehicleSnapshot,
)

if TYPE_CHECKING:
    from air.landing_optimizer import LandingProblem, LandingSolution

Solver = Callable[["LandingProblem"], "LandingSolution"]
Point3 = tuple[float, float, float]
Point2 = tuple[float, float]


def horizontal_distance(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    """North/east distance between two points (metres)."""
    return math.hypot(a[0] - b[0], a[1] - b[1])


def distance3(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    """3-D distance between two NED points (metres)."""
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)


def battery_is_low(vehicle: VehicleSnapshot, config: MissionConfig) -> bool:
    """PX4 says LOW or worse, or the remaining fraction is at/below ``battery_low_fraction``."""
    fraction = vehicle.battery_remaining
    return vehicle.battery_low or (fraction is not None and fraction <= config.battery_low_fraction)


def r3(value: float) -> float:
    """A number rounded for event data (millimetres / milliseconds)."""
    return round(float(value), 3)


def r3p(point: tuple[float, ...] | None) -> list[float] | None:
    """A point rounded for event data."""
    return None if point is None else [r3(v) for v in point]


class MissionBase:
    """Shared plumbing of the mission state machines; see the module docstring.

    Parameters
    ----------
    config
        Mission parameters.
    solver
        Landing-spot solver ``LandingProblem -> LandingSolution``; None uses
        :attr:`default_solver_name` from ``air.landing_optimizer`` (imported on first use).
    """

    default_solver_name = "choose_landing_spot"

    def __init__(self, config: MissionConfig, *, solver: Solver | None = None) -> None:
        if not isinstance(config, MissionConfig):
            raise ValueError(f"config must be a MissionConfig, got {type(config).__name__}")
        if solver is not None and not callable(solver):
            raise ValueError(f"solver must be callable (LandingProblem -> LandingSolution), got {solver!r}")
        self._config = config
        self._solver = solver
        self._state = State.INIT
        self._events: list[Event] = []
        self._out_events: list[Event] = []
        self._out_commands: list[CommandRequest] = []
        self._commands = CommandBook(max_attempts=config.offboard_retries + 1, timeout_s=config.command_timeout_s,
                                     backoff_s=config.offboard_backoff_s, note=self._note)
        self._t: float | None = None
        self._centre: Point3 | None = None
        self._home: Point3 | None = None
        self._stream_since: float | None = None
        self._offboard_seen = False
        self._link_up: bool | None = None
        self._last_setpoint: Setpoint | None = None
        self._waypoint_index = 0
        self._hold_point: Point3 | None = None
        self._target_spot: Point2 | None = None
        self._solution: LandingSolution | None = None
        self._last_solve_t: float | None = None
        self._landing_target: Point2 | None = None
        self._landing_by_px4 = False
        self._px4_land_streams = False
        self._descent_start: tuple[float, float] | None = None
        self._touchdown_at: float | None = None

    # ----------------------------------------------------------------------------- public surface
    @property
    def config(self) -> MissionConfig:
        return self._config

    @property
    def state(self) -> State:
        return self._state

    @property
    def centre(self) -> Point3 | None:
        """Xc: the pad / camera position in local NED (None until INIT knows it)."""
        return self._centre

    @property
    def target_spot(self) -> Point2 | None:
        """The chosen emergency landing spot (north, east), or None."""
        return self._target_spot

    @property
    def landing_solution(self) -> LandingSolution | None:
        """The latest landing-spot solution, or None when none was asked for."""
        return self._solution

    @property
    def events(self) -> tuple[Event, ...]:
        return tuple(self._events)

    @property
    def outcome(self) -> str | None:
        """"landed", "holding", "pilot", "aborted", or None while the mission goes on."""
        if self._state is State.LANDED:
            return "landed"
        if self._state is State.PILOT:
            return "pilot"
        if self._state is State.ABORTED:
            return "aborted"
        if self._state is State.HOLD or self._is_holding():
            return "holding"
        return None

    def command_result(self, kind: CommandKind, accepted: bool, t: float, detail: str = "") -> None:
        """Report a COMMAND_ACK (or a timeout as ``accepted=False``); it counts at the next step."""
        if not isinstance(kind, CommandKind):
            raise ValueError(f"kind must be a CommandKind, got {kind!r}")
        if not isinstance(accepted, bool):
            raise ValueError(f"accepted must be a bool, got {accepted!r}")
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
            raise ValueError(f"t must be a finite number of seconds, got {t!r}")
        if self._state not in TERMINAL_STATES:
            self._commands.report(kind, accepted, float(t), str(detail))

    def step(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> Decision:
        """Advance to ``vehicle.t`` and say what to stream and send now."""
        if not isinstance(vehicle, VehicleSnapshot):
            raise ValueError(f"vehicle must be a VehicleSnapshot, got {type(vehicle).__name__}")
        if not isinstance(feed, FeedSnapshot):
            raise ValueError(f"feed must be a FeedSnapshot, got {type(feed).__name__}")
        if self._t is not None and vehicle.t < self._t:
            raise ValueError(f"time went backwards: step at t={vehicle.t} after t={self._t}")
        self._t = vehicle.t
        self._out_events, self._out_commands = [], []
        if self._state in TERMINAL_STATES:
            self._commands.drop_reports()
            return Decision(None)
        self._observe_feed(vehicle, feed)
        self._commands.settle(self._t)
        if not (vehicle.connected and vehicle.position is not None):
            if self._link_up:
                self._note("PX4 link lost (no fresh heartbeat or no position): holding the last setpoint's "
                           "position, no decisions until it is back", "px4_link_lost",
                           {"connected": vehicle.connected, "position": vehicle.position is not None})
            if self._link_up is not None:
                self._link_up = False
            held = self._last_setpoint
            if held is not None and held.position is not None and held.velocity is not None:
                held = Setpoint(held.position, yaw=held.yaw)  # no feed-forward: a descent stops, blind
            return self._decide(held)
        if self._link_up is False:
            self._note("PX4 link back: deciding again", "px4_link_back", {})
            if self._state is State.LANDING and self._descent_start is not None:
                self._descent_start = (self._t, vehicle.position[2])  # the ramp goes on from here, not ahead
        self._link_up = True
        if not self._check_takeover(vehicle):
            self._logic_for(self._state)(vehicle, feed)
        setpoint = None if self._state in TERMINAL_STATES else self._aim_for(self._state)(vehicle)
        self._last_setpoint = setpoint
        return self._decide(setpoint)

    # ------------------------------------------------------------------------- hooks for variants
    def _logic_for(self, state: State) -> Callable[[VehicleSnapshot, FeedSnapshot], None]:
        table: Mapping[State, Callable[[VehicleSnapshot, FeedSnapshot], None]] = {
            State.INIT: self._logic_init,
            State.TAKEOFF: self._logic_takeoff,
            State.MISSION: self._logic_mission,
            State.LANDING: self._logic_landing,
            State.HOLD: self._logic_hold,
        }
        return table[state]

    def _aim_for(self, state: State) -> Callable[[VehicleSnapshot], Setpoint | None]:
        table: Mapping[State, Callable[[VehicleSnapshot], Setpoint | None]] = {
            State.INIT: lambda v: None if self._home is None else Setpoint(self._home),
            State.TAKEOFF: lambda v: Setpoint(self.takeoff_point()),
            State.MISSION: lambda v: Setpoint(self.waypoint_point(self._waypoint_index)),
            State.LANDING: self._aim_landing,
            State.HOLD: lambda v: None if self._hold_point is None else Setpoint(self._hold_point),
        }
        return table[state]

    def _observe_feed(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        """Called first in every non-terminal step (the paper variant's message callback)."""

    def _transit_battery_low(self, vehicle: VehicleSnapshot) -> bool:
        """Whether a low battery cuts TAKEOFF/MISSION short."""
        return battery_is_low(vehicle, self._config)

    def _entered(self, new: State, old: State) -> None:
        """Called on every transition, after the state changed."""

    def _is_holding(self) -> bool:
        return False

    def _logic_hold(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        """HOLD with nothing to wait for (airborne start): hold until the operator takes over."""

    def _px4_land_failed(self, vehicle: VehicleSnapshot) -> None:
        slot = self._slot(CommandKind.LAND_HERE)
        self._hold_point = vehicle.position
        self._go(State.HOLD, f"LAND_HERE not accepted after {slot.attempts} tries ({slot.last_detail}): holding "
                 "here; PX4's own failsafes act", "land_command_refused", {"attempts": slot.attempts})

    # ------------------------------------------------------------------------------- geometry
    def _require_centre(self) -> Point3:
        if self._centre is None:
            raise RuntimeError("the pad position is not known yet (INIT has not seen the vehicle)")
        return self._centre

    def takeoff_point(self) -> Point3:
        c = self._require_centre()
        return (c[0], c[1], c[2] - self._config.takeoff_alt)

    def waypoint_point(self, index: int) -> Point3:
        c, w = self._require_centre(), self._config.waypoints[index]
        return (c[0] + w[0], c[1] + w[1], c[2] + w[2])

    def prelanding_point(self) -> Point3:
        c = self._require_centre()
        return (c[0], c[1], c[2] - self._config.prelanding_alt)

    def retreat_point(self) -> Point3:
        c, off = self._require_centre(), self._config.retreat_offset
        return (c[0] + off[0], c[1] + off[1], c[2] - self._config.retreat_alt)

    def _prelanding_d(self) -> float:
        return self._require_centre()[2] - self._config.prelanding_alt

    def _floor_d(self) -> float:
        return self._require_centre()[2] + self._config.below_ground_m

    def _reached(self, vehicle: VehicleSnapshot, point: tuple[float, ...]) -> bool:
        assert vehicle.position is not None
        return distance3(vehicle.position, point) <= self._config.waypoint_radius

    def _distances(self, persons: tuple[Person, ...], point: tuple[float, ...]) -> list[tuple[float, Person]]:
        """(horizontal distance to ``point``, person), nearest first."""
        return sorted(((horizontal_distance((p.north, p.east), point), p) for p in persons), key=lambda x: x[0])

    # ------------------------------------------------------------------------------ event helpers
    def _event(self, state_to: State, reason: str, cause: str, data: Mapping[str, Any]) -> None:
        assert self._t is not None
        event = Event(self._t, self._state.value, state_to.value, reason, dict(data), cause)
        self._events.append(event)
        self._out_events.append(event)

    def _note(self, reason: str, cause: str, data: Mapping[str, Any]) -> None:
        """Log a decision that does not change the state."""
        self._event(self._state, reason, cause, data)

    def _go(self, new: State, reason: str, cause: str, data: Mapping[str, Any]) -> None:
        old = self._state
        self._event(new, reason, cause, data)
        self._state = new
        self._entered(new, old)

    def _decide(self, setpoint: Setpoint | None) -> Decision:
        return Decision(setpoint, tuple(self._out_commands), tuple(self._out_events))

    # ------------------------------------------------------------------------------- commands
    def _slot(self, kind: CommandKind) -> CommandSlot:
        return self._commands.slot(kind)

    def _can_ask(self, kind: CommandKind) -> bool:
        """Whether a command of ``kind`` has tries left."""
        return self._commands.can_ask(kind)

    def _ask(self, kind: CommandKind, reason: str) -> None:
        assert self._t is not None
        self._out_commands.append(self._commands.ask(kind, reason, self._t))

    # ------------------------------------------------------------------ takeover, disarm checks
    def _mode_is_ours(self, vehicle: VehicleSnapshot) -> bool:
        if self._state is State.LANDING and self._touchdown_at is not None:
            return True
        if self._state is State.LANDING and self._landing_by_px4:
            return vehicle.main_mode == MAIN_MODE_AUTO and vehicle.sub_mode == SUB_MODE_AUTO_LAND
        return False

    def _check_takeover(self, vehicle: VehicleSnapshot) -> bool:
        """Pilot takeover and disarm checks; True when they ended the step's logic."""
        mode = vehicle.main_mode
        if mode == MAIN_MODE_OFFBOARD:
            self._offboard_seen = True
        elif self._offboard_seen and not self._mode_is_ours(vehicle):
            data = {"main_mode": mode, "sub_mode": vehicle.sub_mode, "armed": vehicle.armed}
            if vehicle.armed:
                self._go(State.PILOT, f"main mode left OFFBOARD (now {mode}) while armed: the pilot or PX4 has "
                         "control; no setpoint or command ever again", "pilot_takeover", data)
                return True
            if self._state is State.INIT:
                self._go(State.ABORTED, f"main mode left OFFBOARD (now {mode}) before arming: someone else has "
                         "control; not re-entering OFFBOARD", "offboard_lost_before_arming", data)
                return True
        if self._state is not State.INIT and not vehicle.armed:
            data = {"landed_state": vehicle.landed_state}
            if self._state is State.LANDING:
                self._go(State.LANDED, "disarmed on the ground: landed", "disarmed", data)
            elif vehicle.landed_state == LANDED_ON_GROUND and (self._descent_start is not None or self._landing_by_px4):
                self._go(State.LANDED, f"disarmed on the ground during {self._state.value} (PX4 disarms a vehicle "
                         "that has landed): landed where it stands", "disarmed", data)
            else:
                self._go(State.ABORTED, f"vehicle disarmed during {self._state.value} (landed_state "
                         f"{vehicle.landed_state}): stopping", "disarmed_in_flight", data)
            return True
        return False

    # -------------------------------------------------------------------------------- INIT
    def _logic_init(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        cfg = self._config
        assert vehicle.position is not None and self._t is not None
        t = self._t
        if self._stream_since is None:
            self._first_contact(vehicle)
            return
        offboard, arm = self._slot(CommandKind.SET_OFFBOARD), self._slot(CommandKind.ARM)
        in_offboard = vehicle.main_mode == MAIN_MODE_OFFBOARD
        if offboard.accepted_at is not None and in_offboard and vehicle.armed:
            self._go(State.TAKEOFF, "armed in OFFBOARD: taking off", "armed",
                     {"takeoff_point": r3p(self.takeoff_point()), "centre": r3p(self._centre)})
            return
        if offboard.accepted_at is None or not in_offboard:
            if offboard.accepted_at is not None and t - offboard.accepted_at >= cfg.command_timeout_s:
                self._commands.failed(offboard, t, f"accepted but the main mode still shows {vehicle.main_mode} "
                                     f"after {cfg.command_timeout_s:g} s")
            if offboard.exhausted:
                self._go(State.ABORTED, f"OFFBOARD refused {offboard.attempts} times (last: {offboard.last_detail}): "
                         "not flying", "offboard_refused", {"attempts": offboard.attempts})
            elif t - self._stream_since >= cfg.stream_warmup_s and offboard.due(t):
                self._ask(CommandKind.SET_OFFBOARD, f"setpoints streamed for {t - self._stream_since:.2f} s")
            return
        if arm.accepted_at is not None and not vehicle.armed and t - arm.accepted_at >= cfg.command_timeout_s:
            self._commands.failed(arm, t, f"accepted but not armed after {cfg.command_timeout_s:g} s")
        if arm.exhausted:
            self._go(State.ABORTED, f"arming refused {arm.attempts} times (last: {arm.last_detail}): not flying",
                     "arm_refused", {"attempts": arm.attempts})
        elif not vehicle.armed and arm.due(t):
            self._ask(CommandKind.ARM, "in OFFBOARD")

    def _first_contact(self, vehicle: VehicleSnapshot) -> None:
        cfg = self._config
        assert vehicle.position is not None
        data = {"position": r3p(vehicle.position), "landed_state": vehicle.landed_state, "armed": vehicle.armed,
                "main_mode": vehicle.main_mode}
        airborne = vehicle.landed_state in (LANDED_IN_AIR, LANDED_TAKEOFF, LANDED_LANDING) or (
            vehicle.armed and vehicle.landed_state != LANDED_ON_GROUND)
        if airborne:
            self._centre = cfg.pad_position
            if vehicle.main_mode == MAIN_MODE_OFFBOARD:
                self._offboard_seen = True
                self._hold_point = vehicle.position
                self._go(State.HOLD, "vehicle airborne at start and already in OFFBOARD: holding here, never "
                         "taking off", "airborne_start_offboard", data)
            else:
                self._go(State.ABORTED, "vehicle airborne and not in OFFBOARD at start: not taking control",
                         "airborne_start_not_offboard", data)
            return
        self._home = vehicle.position
        self._centre = cfg.pad_position if cfg.pad_position is not None else vehicle.position
        assert self._t is not None
        self._stream_since = self._t
        self._note("on the ground: streaming a hold setpoint before asking for OFFBOARD", "stream_start",
                   {**data, "centre": r3p(self._centre)})

    # ------------------------------------------------------------------------ TAKEOFF, MISSION
    def _logic_takeoff(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        if self._battery_cuts_short(vehicle):
            return
        if self._reached(vehicle, self.takeoff_point()):
            data = {"position": r3p(vehicle.position)}
            if self._config.waypoints:
                self._waypoint_index = 0
                self._go(State.MISSION, "take-off height reached: flying the mission", "takeoff_done", data)
            else:
                self._go(State.PRELANDING, "take-off height reached, no waypoints: pre-landing", "takeoff_done", data)

    def _logic_mission(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        if self._battery_cuts_short(vehicle):
            return
        total = len(self._config.waypoints)
        index = self._waypoint_index
        if not self._reached(vehicle, self.waypoint_point(index)):
            return
        data = {"waypoint": index + 1, "of": total, "position": r3p(vehicle.position)}
        if index + 1 >= total:
            self._go(State.PRELANDING, f"waypoint {index + 1} of {total} reached: mission done, pre-landing",
                     "mission_done", data)
        else:
            self._waypoint_index = index + 1
            self._note(f"waypoint {index + 1} of {total} reached", "waypoint_reached", data)

    def _battery_cuts_short(self, vehicle: VehicleSnapshot) -> bool:
        if not self._transit_battery_low(vehicle):
            return False
        self._go(State.PRELANDING, f"battery low ({battery_text(vehicle)}) during {self._state.value}: "
                 "going to the pre-landing point at once", "battery_low",
                 {"battery_remaining": vehicle.battery_remaining, "battery_low": vehicle.battery_low})
        return True

    # ----------------------------------------------------------------------- landing plumbing
    def _start_offboard_descent(self, target: Point2, vehicle: VehicleSnapshot) -> None:
        assert vehicle.position is not None and self._t is not None
        self._landing_target = target
        self._landing_by_px4 = False
        self._descent_start = (self._t, vehicle.position[2])
        self._touchdown_at = None

    def _start_px4_land(self, vehicle: VehicleSnapshot, *, stream_until_accepted: bool) -> None:
        assert vehicle.position is not None
        self._landing_target = (vehicle.position[0], vehicle.position[1])
        self._landing_by_px4 = True
        self._px4_land_streams = stream_until_accepted
        self._hold_point = vehicle.position
        self._touchdown_at = None
        self._logic_landing(vehicle, FeedSnapshot(False, "not watched during a PX4 landing"))

    def _logic_landing(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        """Landing mechanics: LAND_HERE for PX4 landings, then touchdown and disarm."""
        if self._logic_touchdown(vehicle):
            return
        if self._landing_by_px4:
            slot = self._slot(CommandKind.LAND_HERE)
            assert self._t is not None
            if slot.exhausted:
                self._px4_land_failed(vehicle)
            elif slot.due(self._t):
                self._ask(CommandKind.LAND_HERE, "landing with PX4's land mode")

    def _logic_touchdown(self, vehicle: VehicleSnapshot) -> bool:
        """On the ground: disarm (PX4 also auto-disarms); True once touched down."""
        if vehicle.landed_state != LANDED_ON_GROUND and self._touchdown_at is None:
            return False
        assert self._t is not None
        if self._touchdown_at is None:
            self._touchdown_at = self._t
            self._note("touchdown: PX4 reports on ground; disarming", "touchdown",
                       {"position": r3p(vehicle.position), "target": r3p(self._landing_target)})
        slot = self._slot(CommandKind.DISARM)
        if slot.due(self._t):
            self._ask(CommandKind.DISARM, "on the ground after landing")
        return True

    def _aim_landing(self, vehicle: VehicleSnapshot) -> Setpoint | None:
        assert self._landing_target is not None and self._t is not None
        north, east = self._landing_target
        if self._landing_by_px4:
            accepted = self._slot(CommandKind.LAND_HERE).accepted_at is not None
            if self._px4_land_streams and not accepted and self._touchdown_at is None:
                return Setpoint(self._hold_point)
            return None
        floor = self._floor_d()
        if self._touchdown_at is not None or self._descent_start is None:
            return Setpoint((north, east, floor))
        t0, d0 = self._descent_start
        depth = d0 + self._config.descent_speed * (self._t - t0)
        if depth >= floor:
            return Setpoint((north, east, floor))
        return Setpoint((north, east, depth), velocity=(0.0, 0.0, self._config.descent_speed))

    # --------------------------------------------------------------------------- solving
    def _solve_due(self) -> bool:
        assert self._t is not None
        return self._last_solve_t is None or self._t - self._last_solve_t >= self._config.replan_interval_s

    def _solve(self, persons: tuple[Point2, ...], *, r_danger: float | None = None) -> LandingSolution:
        from air import landing_optimizer

        cfg, centre = self._config, self._require_centre()
        problem = landing_optimizer.LandingProblem(persons, (centre[0], centre[1]), cfg.r_search,
                                                   cfg.r_danger if r_danger is None else r_danger,
                                                   cfg.r_scan, cfg.alpha)
        solver = self._solver if self._solver is not None else getattr(landing_optimizer, self.default_solver_name)
        solution = solver(problem)
        self._solution = solution
        self._last_solve_t = self._t
        return solution


def battery_text(vehicle: VehicleSnapshot) -> str:
    """The battery state in words, for event reasons."""
    parts = []
    if vehicle.battery_remaining is not None:
        parts.append(f"{vehicle.battery_remaining * 100:.0f} %")
    if vehicle.battery_low:
        parts.append("PX4 reports LOW")
    return ", ".join(parts) or "unknown level"
