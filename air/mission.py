"""The air unit's mission state machine: the paper's Algorithm 1 with its gaps closed.

Pure: no sockets, no clock. The shell calls :meth:`Mission.step` with the vehicle and the pad feed
at time ``t`` (at the setpoint rate, e.g. 20 Hz) and streams the returned setpoint, sends the
returned commands, and logs the events.

A mission is composed of parts, each in its own module:

* :mod:`air.flight` -- INIT, TAKEOFF, MISSION, pilot takeover, disarm, PX4 link loss, commands; it
  runs each step and owns the shared pieces: the state and event log (:mod:`air.mission_log`),
  the commands (:mod:`air.mission_commands`), the points around the pad (:mod:`air.pad_geometry`)
  and the final descent (:mod:`air.descent`);
* :mod:`air.landing_zone` -- PRELANDING, RETREAT/HOVER, EMERGENCY_LANDING, the watched LANDING
  and HOLD on an unknown feed, with its timers (:mod:`air.dwell`) and the landing spot
  (:mod:`air.landing_spot`, with the solver passed in).

The paper's algorithm as written (:mod:`air.paper_mission`) flies with the same flight part.
"""

from __future__ import annotations

from air.flight import Flight
from air.landing_optimizer import LandingSolution, choose_landing_spot
from air.landing_spot import Solver
from air.landing_zone import LandingZone
from air.mission_config import MissionConfig
from air.mission_types import CommandKind, Decision, Event, FeedSnapshot, Point2, Point3, State, VehicleSnapshot

__all__ = ["Mission"]


class Mission:
    """The air unit's mission state machine (see :mod:`air.landing_zone` for its behaviour).

    Parameters
    ----------
    config
        Mission parameters (:meth:`MissionConfig.from_params`).
    solver
        ``LandingProblem -> LandingSolution``; default ``air.landing_optimizer.choose_landing_spot``.
    """

    def __init__(self, config: MissionConfig, *, solver: Solver | None = None) -> None:
        self._flight = Flight(config)
        self._zone = LandingZone(self._flight, choose_landing_spot if solver is None else solver)

    @property
    def config(self) -> MissionConfig:
        return self._flight.config

    @property
    def state(self) -> State:
        return self._flight.log.state

    @property
    def events(self) -> tuple[Event, ...]:
        return self._flight.log.events

    @property
    def outcome(self) -> str | None:
        """"landed", "holding", "pilot", "aborted", or None while the mission goes on."""
        return self._flight.log.outcome(holding=self._zone.is_holding())

    @property
    def centre(self) -> Point3 | None:
        """Xc: the pad / camera position in local NED (None until INIT knows it)."""
        return self._flight.geometry.centre

    @property
    def target_spot(self) -> Point2 | None:
        """The chosen emergency landing spot (north, east), or None."""
        return self._zone.spots.spot

    @property
    def landing_solution(self) -> LandingSolution | None:
        """The latest landing-spot solution, or None when none was asked for."""
        return self._zone.spots.solution

    @property
    def hover_time(self) -> float | None:
        """Seconds hovered at the retreat point in this approach (all retreats), or None."""
        return self._zone.hover_time

    @property
    def descent_target(self) -> Point2 | None:
        """Where the final descent goes or went (north, east), or None before any descent."""
        return self._flight.descent.target

    @property
    def on_ground(self) -> bool:
        """Whether the final descent has touched down or is in ground contact (never Hold then)."""
        return self._flight.descent.on_ground

    def command_result(self, kind: CommandKind, accepted: bool, t: float, detail: str = "") -> None:
        """Report a COMMAND_ACK (or a timeout as ``accepted=False``); it counts at the next step."""
        self._flight.command_result(kind, accepted, t, detail)

    def step(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> Decision:
        """Advance to ``vehicle.t`` and say what to stream and send now."""
        return self._flight.step(vehicle, feed, self._zone.plan)
