"""The flight part of every mission (pure): one step at a time, the INIT handshake (stream, OFFBOARD, arm,
with retries and back-off), take-off and waypoints, the landing state's mechanics (:mod:`air.descent`),
pilot takeover, disarm, PX4 link loss and the commands to PX4 (:mod:`air.mission_commands`).

A mission composes a :class:`Flight` with the logic of its landing-zone states, given to
:meth:`Flight.step` as a :class:`StatePlan`: for each state it owns, what to decide and what to
stream. The flight runs the states of its own that the plan does not take over (INIT, TAKEOFF,
MISSION, LANDING, HOLD).

Decisions
---------
* Time is ``VehicleSnapshot.t``; it must never go backwards (ValueError).
* Command results (:meth:`Flight.command_result`) take effect at the next :meth:`Flight.step`. A command
  with no result after ``command_timeout_s`` counts as failed (the shell may also report the timeout;
  whichever comes first counts). Results for a command that is not outstanding are ignored.
* Failed SET_OFFBOARD / ARM / LAND_HERE / DISARM are retried after ``offboard_backoff_s * 2**(n-1)``
  (n: failed attempts so far), at most ``offboard_retries`` times after the first try.
* INIT asks ARM only once an accepted SET_OFFBOARD ack and the OFFBOARD mode have both been seen;
  an accepted ack whose mode does not show within ``command_timeout_s`` counts as a failure.
* Before ARM, the pre-arm people check (:mod:`air.takeoff_gate`): a known feed with nobody in
  the take-off zone nor heading there, for ``takeoff_clear_s``; until then the vehicle waits on
  the ground, disarmed (each reason logged once); after ``takeoff_wait_s`` it refuses (ABORTED on
  the ground, cause ``takeoff_refused``). Armed but not yet off the ground (PX4's landed state),
  someone entering or heading into the zone, or a low battery, aborts the take-off: DISARM with
  the setpoint on the ground, then ABORTED (``takeoff_aborted``); lifted off first, it climbs on.
  A low battery before arming: ABORTED on the ground (``takeoff_battery_low``), never armed.
  The take-off climbs straight up from where the vehicle stood on the pad when it armed.
* "Airborne at start": landed_state 2, 3 or 4, or armed while not reported on the ground (a
  restarted air unit). In OFFBOARD, or in AUTO.LOITER (PX4's Hold: the offboard-loss failsafe
  the preflight asks for, COM_OBL_RC_ACT 5), with the pad's position known, it takes the flight
  back: OFFBOARD (asked when not in it) at the safe height above where the vehicle is (HOLD,
  climbing), then, once there, the landing logic from PRELANDING. In OFFBOARD without the pad's
  position it holds there for good (no take-off, no landing: the operator decides). In any other
  mode (a pilot, PX4's own RTL or LAND) ABORTED without ever commanding.
* Pilot takeover: once OFFBOARD has been seen, the main mode other than OFFBOARD while armed is
  PILOT, except PX4's AUTO.LAND after our own LAND_HERE, anything after our own touchdown, and
  PX4's critical-battery failsafe, which the flight takes back once (:mod:`air.battery_failsafe`).
  Out of OFFBOARD while disarmed during INIT: ABORTED (never re-enter OFFBOARD).
* Disarmed: LANDED in LANDING, and elsewhere when PX4 reports the vehicle on the ground after a
  descent of this flight (PX4's auto-disarm after a touchdown); ABORTED otherwise.
* PX4 link loss (not connected, or no position): no decision at all; the last setpoint's position is
  held without its velocity feed-forward (a descent stops, not blind); one event as it goes, one back.
* A low battery during TAKEOFF (once off the ground) or MISSION goes to PRELANDING at once (not in
  the paper's algorithm: it has no battery rule).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from air.battery import battery_is_low, battery_text
from air.battery_failsafe import HAND_OVER, WAIT, BatteryTakeback
from air.descent import Descent
from air.hold_watch import HoldWatch
from air.mission_commands import CommandBook
from air.mission_config import MissionConfig
from air.mission_log import MissionLog, r3p
from air.mission_types import (TERMINAL_STATES, CommandKind, Decision, FeedSnapshot, Point2, Point3, Setpoint, State,
                               VehicleSnapshot)
from air.pad_geometry import PadGeometry
from air.state_plan import Aim, Logic, StatePlan
from air.takeoff_gate import GO, ON_GROUND_M, REFUSE, TakeoffGate
from panodock.px4 import (AIRBORNE_LANDED_STATES, LANDED_STATE_ON_GROUND, MAIN_AUTO, MAIN_OFFBOARD,
                          SUB_AUTO_LOITER)

class Flight:
    """The flight part of a mission; see the module docstring.

    ``battery_cuts_transit``: whether a low battery cuts TAKEOFF and MISSION short.
    """

    def __init__(self, config: MissionConfig, *, battery_cuts_transit: bool = True) -> None:
        if not isinstance(config, MissionConfig):
            raise ValueError(f"config must be a MissionConfig, got {type(config).__name__}")
        self.config = config
        self.log = MissionLog()
        self.commands = CommandBook(max_attempts=config.offboard_retries + 1, timeout_s=config.command_timeout_s,
                                    backoff_s=config.offboard_backoff_s, note=self.log.note)
        self.geometry = PadGeometry(config)
        self.descent = Descent(config, self.log, self.commands, self.geometry)
        self._battery_cuts_transit = battery_cuts_transit
        self._home: Point3 | None = None
        self._stream_since: float | None = None
        self._offboard_seen = False
        self._link_up: bool | None = None
        self._last_setpoint: Setpoint | None = None
        self.hold_watch = HoldWatch()  # how well PX4 holds a point (the landing margin)
        self.battery_takeback = BatteryTakeback(config, self.commands, self.log.note)
        self._waypoint_index = 0
        self._hold_point: Point3 | None = None
        self._hold_resume: State | None = None
        self._hold_settle = False
        self._takeback = False
        self._takeoff_abort = False
        self._takeoff_from: Point2 | None = None
        self._gate = TakeoffGate(config, self.log)
        self._logic: dict[State, Logic] = {
            State.INIT: self._logic_init,
            State.TAKEOFF: self._logic_takeoff,
            State.MISSION: self._logic_mission,
            State.LANDING: self.logic_landing,
            State.HOLD: self._logic_hold,  # a flight taken back resumes; else (land refused) the operator decides
        }
        self._aim: dict[State, Aim] = {
            State.INIT: lambda v: None if self._home is None else Setpoint(self._home),
            State.TAKEOFF: lambda v: Setpoint(self._home if self._takeoff_abort and self._home is not None
                                              else self._takeoff_point()),
            State.MISSION: lambda v: Setpoint(self.geometry.waypoint_point(self._waypoint_index)),
            State.LANDING: self.descent.aim,
            State.HOLD: lambda v: None if self._hold_point is None else Setpoint(self._hold_point),
        }

    @property
    def hold_point(self) -> Point3 | None:
        """Where HOLD holds."""
        return self._hold_point

    @property
    def hold_resume(self) -> State | None:
        """The state HOLD goes back to (None: holds for good)."""
        return self._hold_resume

    def hold_settled(self, vehicle: VehicleSnapshot) -> bool:
        """Whether HOLD may resume: always, unless it must first reach its point (a flight taken back)."""
        if self._hold_settle and self._hold_point is not None and self.geometry.reached(vehicle, self._hold_point):
            self._hold_settle = False
        return not self._hold_settle

    # ------------------------------------------------------------------------------------ a step
    def command_result(self, kind: CommandKind, accepted: bool, t: float, detail: str = "") -> None:
        """Report a COMMAND_ACK (or a timeout as ``accepted=False``); it counts at the next step."""
        if not isinstance(kind, CommandKind):
            raise ValueError(f"kind must be a CommandKind, got {kind!r}")
        if not isinstance(accepted, bool):
            raise ValueError(f"accepted must be a bool, got {accepted!r}")
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
            raise ValueError(f"t must be a finite number of seconds, got {t!r}")
        if self.log.state not in TERMINAL_STATES:
            self.commands.report(kind, accepted, float(t), str(detail))

    def step(self, vehicle: VehicleSnapshot, feed: FeedSnapshot, plan: StatePlan) -> Decision:
        """Advance to ``vehicle.t`` and say what to stream and send now."""
        if not isinstance(vehicle, VehicleSnapshot):
            raise ValueError(f"vehicle must be a VehicleSnapshot, got {type(vehicle).__name__}")
        if not isinstance(feed, FeedSnapshot):
            raise ValueError(f"feed must be a FeedSnapshot, got {type(feed).__name__}")
        self.log.begin_step(vehicle.t)
        self.commands.begin_step()
        if self.log.state in TERMINAL_STATES:
            self.commands.drop_reports()
            return Decision(None)
        plan.observe(vehicle, feed)
        self.hold_watch.observe(vehicle.t, vehicle.position, self._last_setpoint,  # the one PX4 holds until now
                                in_air=vehicle.landed_state in AIRBORNE_LANDED_STATES)
        self.commands.settle(self.log.t)
        if not (vehicle.connected and vehicle.position is not None):
            return self._decide(self._link_lost(vehicle))
        if self._link_up is False:
            self.log.note("PX4 link back: deciding again", "px4_link_back", {})
            if self.log.state is State.LANDING:
                self.descent.restart_ramp(vehicle)  # the ramp goes on from here, not ahead
        self._link_up = True
        if not self._check_takeover(vehicle, feed):
            state = self.log.state
            (plan.logic.get(state) or self._logic[state])(vehicle, feed)
        state = self.log.state
        setpoint = None if state in TERMINAL_STATES else (plan.aim.get(state) or self._aim[state])(vehicle)
        self._last_setpoint = setpoint
        return self._decide(setpoint)

    def _link_lost(self, vehicle: VehicleSnapshot) -> Setpoint | None:
        if self._link_up:
            self.log.note("PX4 link lost (no fresh heartbeat or no position): holding the last setpoint's "
                          "position, no decisions until it is back", "px4_link_lost",
                          {"connected": vehicle.connected, "position": vehicle.position is not None})
        if self._link_up is not None:
            self._link_up = False
        held = self._last_setpoint
        if held is not None and held.position is not None and (held.velocity is not None or held.pad_relative):
            held = Setpoint(held.position, yaw=held.yaw)  # a plain position: a descent stops, blind
        return held

    def _decide(self, setpoint: Setpoint | None) -> Decision:
        return Decision(setpoint, self.commands.asked, self.log.step_events)

    # ------------------------------------------------------------------ takeover, disarm checks
    def _check_takeover(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> bool:
        """Pilot takeover and disarm checks; True when they ended the step's logic."""
        mode, state = vehicle.main_mode, self.log.state
        if mode == MAIN_OFFBOARD:
            self._offboard_seen = True
            self.battery_takeback.back(state)
        elif self._offboard_seen and not (state is State.LANDING and self.descent.mode_is_ours(vehicle)):
            data = {"main_mode": mode, "sub_mode": vehicle.sub_mode, "armed": vehicle.armed}
            verdict = self.battery_takeback.step(vehicle, feed, data) if vehicle.armed else HAND_OVER
            if verdict != HAND_OVER:
                return verdict == WAIT  # WAIT: PX4's Hold may be its battery failsafe's, not yet reported
            if vehicle.armed:
                self.log.go(State.PILOT, f"main mode left OFFBOARD (now {mode}) while armed: the pilot or PX4 has "
                            "control; no setpoint or command ever again", "pilot_takeover", data)
                return True
            if state is State.INIT:
                self.log.go(State.ABORTED, f"main mode left OFFBOARD (now {mode}) before arming: someone else has "
                            "control; not re-entering OFFBOARD", "offboard_lost_before_arming", data)
                return True
        if state is not State.INIT and not vehicle.armed:
            data = {"landed_state": vehicle.landed_state}
            if state is State.LANDING:
                self.log.go(State.LANDED, "disarmed on the ground: landed", "disarmed", data)
            elif state is State.TAKEOFF and self._takeoff_abort:
                self.log.go(State.ABORTED, "disarmed on the ground: take-off aborted, not flying", "takeoff_aborted",
                            data)
            elif vehicle.landed_state == LANDED_STATE_ON_GROUND and self.descent.happened:
                self.log.go(State.LANDED, f"disarmed on the ground during {state.value} (PX4 disarms a vehicle "
                            "that has landed): landed where it stands", "disarmed", data)
            else:
                self.log.go(State.ABORTED, f"vehicle disarmed during {state.value} (landed_state "
                            f"{vehicle.landed_state}): stopping", "disarmed_in_flight", data)
            return True
        return False

    # -------------------------------------------------------------------------------- INIT
    def _logic_init(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        cfg, t = self.config, self.log.t
        if self._stream_since is None:
            self._first_contact(vehicle)
        self._gate.observe(feed)
        if self._stream_since is None or t == self._stream_since:
            return
        offboard = self.commands.slot(CommandKind.SET_OFFBOARD)
        in_offboard = vehicle.main_mode == MAIN_OFFBOARD
        if self._takeback:
            self._take_back(vehicle, offboard, in_offboard)
            return
        if offboard.accepted_at is not None and in_offboard and vehicle.armed:
            assert vehicle.position is not None
            centre = self.geometry.require_centre()
            if math.hypot(vehicle.position[0] - centre[0], vehicle.position[1] - centre[1]) <= cfg.r_search:
                self._takeoff_from = (vehicle.position[0], vehicle.position[1])  # on the pad: straight up
            self.log.go(State.TAKEOFF, "armed in OFFBOARD: taking off", "armed",
                        {"takeoff_point": r3p(self._takeoff_point()), "centre": r3p(self.geometry.centre)})
            return
        if offboard.accepted_at is None or not in_offboard:
            if offboard.accepted_at is not None and t - offboard.accepted_at >= cfg.command_timeout_s:
                self.commands.failed(offboard, t, f"accepted but the main mode still shows {vehicle.main_mode} "
                                     f"after {cfg.command_timeout_s:g} s")
            if offboard.exhausted:
                self.log.go(State.ABORTED, f"OFFBOARD refused {offboard.attempts} times (last: "
                            f"{offboard.last_detail}): not flying", "offboard_refused", {"attempts": offboard.attempts})
            elif t - self._stream_since >= cfg.stream_warmup_s and offboard.due(t):
                self.commands.ask(CommandKind.SET_OFFBOARD, f"setpoints streamed for {t - self._stream_since:.2f} s", t)
            return
        if not vehicle.armed and self._battery_cuts_transit and battery_is_low(vehicle, cfg):
            self.log.go(State.ABORTED, f"battery low ({battery_text(vehicle)}) on the ground: not taking off",
                        "takeoff_battery_low", {"battery_remaining": vehicle.battery_remaining})
            return
        if not vehicle.armed:
            verdict = self._gate.check(vehicle, feed, self.geometry.require_centre())
            if verdict == REFUSE:
                self.log.go(State.ABORTED, f"take-off refused after waiting {cfg.takeoff_wait_s:g} s on the ground: "
                            f"{self._gate.reason}; not flying", "takeoff_refused",
                            {"waited_s": cfg.takeoff_wait_s, "radius_m": self._gate.last_radius})
                return
            if verdict != GO:
                return
        self._arm(vehicle)

    def _take_back(self, vehicle: VehicleSnapshot, offboard: Any, in_offboard: bool) -> None:
        """An airborne start in OFFBOARD or PX4's Hold: OFFBOARD at the safe height, then the landing logic."""
        cfg, t = self.config, self.log.t
        assert self._home is not None
        if in_offboard:
            self._offboard_seen = True
            self.hold(self._home, "flight taken back in OFFBOARD: climbing to the safe height and holding, then "
                      "the landing logic", "takeback_hold", {"hold_point": r3p(self._home)},
                      resume=State.PRELANDING, settle=True)
            return
        if vehicle.main_mode != MAIN_AUTO or vehicle.sub_mode != SUB_AUTO_LOITER:
            self.log.go(State.ABORTED, f"vehicle left PX4's Hold (now {vehicle.main_mode}/{vehicle.sub_mode}) before "
                        "the flight was taken back: someone else has control", "takeback_mode_changed",
                        {"main_mode": vehicle.main_mode, "sub_mode": vehicle.sub_mode})
            return
        if offboard.accepted_at is not None and t - offboard.accepted_at >= cfg.command_timeout_s:
            self.commands.failed(offboard, t, f"accepted but the main mode still shows {vehicle.main_mode} "
                                 f"after {cfg.command_timeout_s:g} s")
        if offboard.exhausted:
            self.log.go(State.ABORTED, f"OFFBOARD refused {offboard.attempts} times while taking the flight back "
                        f"(last: {offboard.last_detail}): PX4 keeps holding", "offboard_refused",
                        {"attempts": offboard.attempts})
        elif (offboard.accepted_at is None and t - self._stream_since >= cfg.stream_warmup_s and offboard.due(t)):
            self.commands.ask(CommandKind.SET_OFFBOARD, "taking an airborne flight back from PX4's Hold", t)

    def _arm(self, vehicle: VehicleSnapshot) -> None:
        cfg, t = self.config, self.log.t
        arm = self.commands.slot(CommandKind.ARM)
        if arm.accepted_at is not None and not vehicle.armed and t - arm.accepted_at >= cfg.command_timeout_s:
            self.commands.failed(arm, t, f"accepted but not armed after {cfg.command_timeout_s:g} s")
        if arm.exhausted:
            self.log.go(State.ABORTED, f"arming refused {arm.attempts} times (last: {arm.last_detail}): not flying",
                        "arm_refused", {"attempts": arm.attempts})
        elif not vehicle.armed and arm.due(t):
            self.commands.ask(CommandKind.ARM, "in OFFBOARD", t)

    def _first_contact(self, vehicle: VehicleSnapshot) -> None:
        cfg = self.config
        assert vehicle.position is not None
        data = {"position": r3p(vehicle.position), "landed_state": vehicle.landed_state, "armed": vehicle.armed,
                "main_mode": vehicle.main_mode}
        airborne = vehicle.landed_state in AIRBORNE_LANDED_STATES or (
            vehicle.armed and vehicle.landed_state != LANDED_STATE_ON_GROUND)
        if airborne:
            self.geometry.locate(cfg.pad_position)
            held = vehicle.main_mode == MAIN_AUTO and vehicle.sub_mode == SUB_AUTO_LOITER
            if cfg.pad_position is not None and (vehicle.main_mode == MAIN_OFFBOARD or held):
                self._takeback = True
                self._home = self.geometry.safe_altitude(vehicle)
                self._stream_since = self.log.t
                self.log.note("vehicle airborne at start (the air unit restarted): taking the flight back at the "
                              "safe height above where it is", "airborne_start_takeback",
                              {**data, "hold_point": r3p(self._home), "centre": r3p(self.geometry.centre)})
                return
            if vehicle.main_mode == MAIN_OFFBOARD:
                self._offboard_seen = True
                self._hold_point = vehicle.position
                self.log.go(State.HOLD, "vehicle airborne at start and already in OFFBOARD: holding here, never "
                            "taking off", "airborne_start_offboard", data)
            else:
                self.log.go(State.ABORTED, "vehicle airborne and not in OFFBOARD at start: not taking control",
                            "airborne_start_not_offboard", data)
            return
        self._home = vehicle.position
        self.geometry.locate(cfg.pad_position if cfg.pad_position is not None else vehicle.position)
        self._stream_since = self.log.t
        self._gate.start(self.log.t)
        self.log.note("on the ground: streaming a hold setpoint before asking for OFFBOARD", "stream_start",
                      {**data, "centre": r3p(self.geometry.centre)})

    # ------------------------------------------------------------------------ TAKEOFF, MISSION
    def _logic_takeoff(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        if self._abort_takeoff(vehicle, feed):
            return
        if self._battery_cuts_short(vehicle):
            return
        if self.geometry.reached(vehicle, self._takeoff_point()):
            data = {"position": r3p(vehicle.position)}
            if self.config.waypoints:
                self._waypoint_index = 0
                self.log.go(State.MISSION, "take-off height reached: flying the mission", "takeoff_done", data)
            else:
                self.log.go(State.PRELANDING, "take-off height reached, no waypoints: pre-landing", "takeoff_done",
                            data)

    def _takeoff_point(self) -> Point3:
        """Straight up from where it stood on the pad when it armed (a take-off to the pad's drifting estimate
        slides it off the pad, towards people outside the checked zone); above the pad when it armed elsewhere."""
        point = self.geometry.takeoff_point()
        if self._takeoff_from is None:
            return point
        return (self._takeoff_from[0], self._takeoff_from[1], point[2])

    def _abort_takeoff(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> bool:
        """Someone in or heading into the take-off zone, or a low battery, while still on the ground (PX4 says
        so, and below ``ON_GROUND_M`` plus PX4's vertical accuracy): disarm there. Lifted off first: climb on."""
        t = self.log.t
        assert vehicle.position is not None
        height = self.geometry.require_centre()[2] - vehicle.position[2]
        slack = vehicle.vertical_accuracy or 0.0  # the height estimate drifts on the pad; PX4 says landed
        on_ground = vehicle.landed_state == LANDED_STATE_ON_GROUND and height < ON_GROUND_M + slack
        if self._takeoff_abort and not on_ground:  # lifted off before PX4 disarmed: out of reach is up
            self._takeoff_abort = False
            self.log.note("the vehicle lifted off before PX4 disarmed it: climbing on, out of reach",
                          "takeoff_abort_failed", {"height_m": round(height, 3), "landed_state": vehicle.landed_state})
            return False
        if not self._takeoff_abort:
            if not on_ground or self._home is None:
                return False
            why = self._gate.blocked(vehicle, feed, self.geometry.require_centre())
            if why is None and self._battery_cuts_transit and battery_is_low(vehicle, self.config):
                why = f"battery low ({battery_text(vehicle)})"
            if why is None:
                return False
            self._takeoff_abort = True
            self.log.note(f"{why} while still on the ground ({height:.2f} m): aborting the take-off, disarming",
                          "takeoff_abort", {"height_m": round(height, 3)})
        slot = self.commands.slot(CommandKind.DISARM)
        if slot.due(t):
            self.commands.ask(CommandKind.DISARM, "take-off aborted on the ground", t)
        return True

    def _logic_mission(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        if self._battery_cuts_short(vehicle):
            return
        total = len(self.config.waypoints)
        index = self._waypoint_index
        if not self.geometry.reached(vehicle, self.geometry.waypoint_point(index)):
            return
        data = {"waypoint": index + 1, "of": total, "position": r3p(vehicle.position)}
        if index + 1 >= total:
            self.log.go(State.PRELANDING, f"waypoint {index + 1} of {total} reached: mission done, pre-landing",
                        "mission_done", data)
        else:
            self._waypoint_index = index + 1
            self.log.note(f"waypoint {index + 1} of {total} reached", "waypoint_reached", data)

    def _battery_cuts_short(self, vehicle: VehicleSnapshot) -> bool:
        if not (self._battery_cuts_transit and battery_is_low(vehicle, self.config)):
            return False
        self.log.go(State.PRELANDING, f"battery low ({battery_text(vehicle)}) during {self.log.state.value}: "
                    "going to the pre-landing point at once", "battery_low",
                    {"battery_remaining": vehicle.battery_remaining, "battery_low": vehicle.battery_low})
        return True

    # ------------------------------------------------------------------------ HOLD, LANDING
    def hold(self, point: Point3, reason: str, cause: str, data: Mapping[str, Any], *,
             resume: State | None = None, settle: bool = False) -> None:
        """HOLD at ``point``, back to ``resume`` when the mission says so (``settle``: only once there)."""
        self.log.go(State.HOLD, reason, cause, data)
        self._hold_point = point
        self._hold_resume = resume
        self._hold_settle = settle

    def _logic_hold(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        """HOLD of the flight alone: a flight taken back resumes once at its point."""
        if self._takeback and self._hold_resume is not None and self.hold_settled(vehicle):
            resume, self._hold_resume = self._hold_resume, None
            self.log.go(resume, f"at the safe height: resuming {resume.value}", "takeback_resume",
                        {"position": r3p(vehicle.position)})

    def land_offboard(self, target: Point2, vehicle: VehicleSnapshot) -> None:
        """The offboard descent to ``target`` (the state is LANDING)."""
        self.descent.start_offboard(target, vehicle)

    def land_with_px4(self, vehicle: VehicleSnapshot, *, stream_until_accepted: bool) -> None:
        """PX4's land mode where the vehicle is (the state is LANDING); LAND_HERE is asked in this step."""
        self.descent.start_px4(vehicle, stream_until_accepted=stream_until_accepted)
        self.logic_landing(vehicle, FeedSnapshot(False, "not watched during a PX4 landing"))

    def logic_landing(self, vehicle: VehicleSnapshot, feed: FeedSnapshot) -> None:
        """Landing mechanics: LAND_HERE for PX4 landings, then touchdown and disarm."""
        if self.descent.touchdown(vehicle):
            return
        if self.descent.by_px4 and not self.descent.ask_land_here():
            slot = self.commands.slot(CommandKind.LAND_HERE)
            assert vehicle.position is not None
            self._hold_point = vehicle.position
            self._hold_resume = None
            self.log.go(State.HOLD, f"LAND_HERE not accepted after {slot.attempts} tries ({slot.last_detail}): "
                        "holding here; PX4's own failsafes act", "land_command_refused", {"attempts": slot.attempts})
