"""The air unit: PX4 vehicle interface + pad feed + mission FSM + setpoint streamer, wired.

The FSM is pure; the companion ticks it at ``TICK_HZ`` through :class:`air.shell.MissionShell`
(the same tick the lockstep Monte Carlo loop flies): snapshots in, command requests out as MAVLink
commands and their acks back as results, every event logged as a JSON line. Around that tick it
connects and checks PX4, streams the setpoint from its own thread and tells the pad its landing
state and the cause of its latest decision (:mod:`air.landing_cause`).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from air import landing_optimizer  # noqa: F401  (SciPy loads at start-up, not at the first solve in flight)
from air.landing_cause import UNKNOWN, cause_changes
from air.mission_config import MissionConfig
from air.mission_types import CommandKind, Decision
from air.pad_feed import PadFeed
from air.pad_frame import pad_frame_from_params
from air.parameters import AIR_PARAMS
from air.preflight import PX4_PARAMS, REQUIRED_PX4, configuration_problems
from air.px4_protocol import FINAL_OUTCOMES, HOLD_COMMAND, MAV_COMMANDS, mission_state_code
from air.shell import MissionShell
from air.vehicle import Px4Vehicle, SetpointStreamer
from panodock.clock import Clock, RealClock
from panodock.dialect import mavlink
from panodock.eventlog import JsonLinesLog
from panodock.link import MavLink
from panodock.params import ParamStore
from panodock.params.protocol import ParamProtocol
from panodock.px4 import AIRBORNE_LANDED_STATES, LANDED_STATE_ON_GROUND, MAIN_OFFBOARD

TICK_HZ = 20.0
DISARM_COMMAND = MAV_COMMANDS[CommandKind.DISARM]
LAND_COMMAND = MAV_COMMANDS[CommandKind.LAND_HERE]
LANDING_STATE_PERIOD_S = 0.5
# PX4 answers each PARAM_REQUEST_READ at once when idle; a PX4 just booted on a loaded machine missed
# all its answers for 3 s (3 of 9 real-PX4 flights refused to start), and at 50 % loss each way a
# PARAM_SET was not confirmed within 3 s: waiting on the ground is free
PX4_PARAMS_TIMEOUT_S = 10.0


@dataclass
class CompanionReport:
    outcome: str | None
    state: str
    events: list[dict] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


class Companion:
    def __init__(self, *, fcu: MavLink, pad: MavLink, store: ParamStore, clock: Clock | None = None,
                 event_log: JsonLinesLog | None = None,
                 waypoints: tuple[tuple[float, float, float], ...] = (),
                 mission_factory: Callable[..., object] | None = None, realtime_priority: int = 0) -> None:
        if store.table is not AIR_PARAMS:
            raise ValueError("Companion needs the air unit's parameter store")
        self.clock = clock or RealClock()
        self.store = store
        self.values = store.snapshot()  # parameter changes take effect at the next start
        self.fcu_link, self.pad_link = fcu, pad
        protocol = ParamProtocol(store, system_id=fcu.source_system, component_id=fcu.source_component)
        self.vehicle = Px4Vehicle(fcu, clock=self.clock, target_system=int(self.values["PDA_SYSID"]),
                                  param_protocol=protocol)
        self.feed = PadFeed(pad, feed_timeout_s=self.values["PDA_FEED_TMO"],
                            pad_id=int(self.values["PDA_PAD_ID"]), pad_sysid=int(self.values["PDA_PAD_SYSID"]),
                            clock=self.clock)
        self.streamer = SetpointStreamer(self.vehicle, self.values["PDA_SP_RATE"], realtime_priority=realtime_priority)
        self.log = event_log or JsonLinesLog(None)
        self.waypoints = waypoints
        self._mission_factory = mission_factory
        self.mission = None
        self.shell: MissionShell | None = None
        self._stop = threading.Event()
        self._last_landing_state = -math.inf
        self._last_state: str | None = None
        self._cause = UNKNOWN  # PANODOCK_LANDING_CAUSE of the mission's latest decision
        self._last_cause = UNKNOWN
        self._started = self.clock.now()
        self.px4_params: dict[str, float | int] = {}

    # -- start-up ---------------------------------------------------------------------------
    def start_links(self) -> None:
        self.vehicle.start()
        self.feed.start()
        self.log.write({"t": self.clock.now(), "event": "links_started", "monotonic": time.monotonic()})

    def preflight(self, *, connect_timeout_s: float = 10.0) -> list[str]:
        """Connect to PX4, read its parameters and check the configuration: the problems found."""
        if not self.vehicle.wait_connected(connect_timeout_s):
            return [f"no PX4 heartbeat on {self.fcu_link.url} within {connect_timeout_s:g} s"]
        self.vehicle.request_streams()
        px4 = self.px4_params = self.vehicle.read_params(PX4_PARAMS, timeout_s=PX4_PARAMS_TIMEOUT_S)
        self.log.write({"t": self.clock.now(), "event": "px4_params", "values": px4})
        for name, (wanted, why) in REQUIRED_PX4.items():
            if name in px4 and px4[name] != wanted:  # set it, say so, and check what PX4 now holds
                now_value = self.vehicle.set_param(name, wanted, timeout_s=PX4_PARAMS_TIMEOUT_S)
                self.log.write({"t": self.clock.now(), "event": "px4_param_set", "name": name, "from": px4[name],
                                "to": wanted, "now": now_value, "reason": f"{name} {px4[name]} -> {wanted}: {why}"})
                if now_value is not None:
                    px4[name] = now_value
        return configuration_problems(self.values, px4)

    def _pad_position(self) -> tuple[float, float, float] | None:
        if int(self.values["PDA_PAD_SRC"]) == 1:
            return (self.values["PDA_PAD_N"], self.values["PDA_PAD_E"], self.values["PDA_PAD_D"])
        if self.vehicle.home is not None:  # PX4's home is the take-off point
            return self.vehicle.home
        snap = self.vehicle.snapshot()
        if snap.position is not None and snap.landed_state not in AIRBORNE_LANDED_STATES and not snap.armed:
            return snap.position
        return None

    def _make_mission(self, pad_position):
        config = MissionConfig.from_params(self.values, pad_position=pad_position, waypoints=self.waypoints)
        vz_max = self.px4_params.get("LNDMC_Z_VEL_MAX")
        if vz_max is not None and math.isfinite(float(vz_max)) and float(vz_max) > 0:
            config = replace(config, land_detector_vz_max=float(vz_max))
        if self._mission_factory is not None:
            return self._mission_factory(config)
        from air.mission import Mission

        return Mission(config)

    # -- the loop ------------------------------------------------------------------------------
    def run(self, *, max_s: float | None = None, stop_when_done: bool = True) -> CompanionReport:
        """Fly until the mission ends (landed, pilot, aborted), stop() or ``max_s``."""
        self.clock.register()
        try:
            problems = self.preflight()
            if problems:
                for p in problems:
                    self.log.write({"t": self.clock.now(), "event": "refused", "reason": p})
                return CompanionReport(None, "REFUSED", list(self.log.records), problems)
            deadline = None if max_s is None else self.clock.now() + max_s
            pad_position = None
            while pad_position is None and not self._stopped():
                pad_position = self._pad_position()
                if pad_position is None:
                    self.clock.sleep(0.05)
            self.feed.pad_position = pad_position
            self.mission = self._make_mission(pad_position)
            self.shell = MissionShell(self.mission, vehicle=self.vehicle, feed=self.feed, setpoints=self.streamer,
                                      command_timeout_s=self.values["PDA_CMD_TMO"], log=self.log,
                                      pad_frame=pad_frame_from_params(self.values, pad_position))
            self.log.write({"t": self.clock.now(), "event": "start", "pad_position": pad_position})
            self.streamer.start()
            if self.streamer.task.realtime_priority:
                self.log.write({"t": self.clock.now(), "event": "setpoint_thread",
                                "scheduling": self.streamer.task.wait_realtime_result()})
            period = 1.0 / TICK_HZ
            next_t = self.clock.now()
            while not self._stopped() and (deadline is None or self.clock.now() < deadline):
                self.tick(self.clock.now())
                if stop_when_done and self.mission.outcome in FINAL_OUTCOMES:
                    break
                next_t += period
                self.clock.sleep_until(next_t)
            return CompanionReport(self.mission.outcome, self.mission.state.value, list(self.log.records))
        finally:
            self.clock.unregister()

    def tick(self, now: float) -> Decision:
        decision = self.shell.tick(now)
        for cause in cause_changes(self._cause, decision.events):  # each one told, also several in a step
            self._cause = cause
            self._send_landing_state(now, self.shell.last_vehicle)
        self._send_landing_state(now, self.shell.last_vehicle)
        return decision

    def _send_landing_state(self, now: float, vehicle) -> None:
        state = self.mission.state.value
        unchanged = state == self._last_state and self._cause == self._last_cause
        if unchanged and now - self._last_landing_state < LANDING_STATE_PERIOD_S:
            return
        self._last_state, self._last_cause, self._last_landing_state = state, self._cause, now
        pad = self.feed.pad_position or (0.0, 0.0, 0.0)
        pos = vehicle.position or (math.nan, math.nan, math.nan)
        spot = self.mission.target_spot
        spot_n, spot_e = (spot[0] - pad[0], spot[1] - pad[1]) if spot is not None else (math.nan, math.nan)
        self.pad_link.send(mavlink.MAVLink_panodock_landing_state_message(
            time_boot_ms=int((now - self._started) * 1000) & 0xFFFFFFFF, spot_north=spot_n, spot_east=spot_e,
            vehicle_north=pos[0] - pad[0], vehicle_east=pos[1] - pad[1], vehicle_down=pos[2] - pad[2],
            nearest_person_dm=0xFFFF, pad_id=int(self.values["PDA_PAD_ID"]),
            state=mission_state_code(self.mission.state), cause=self._cause))

    # -- shutdown ---------------------------------------------------------------------------
    def _stopped(self) -> bool:
        return self._stop.is_set() or getattr(self.clock, "stopped", False)

    def request_stop(self) -> None:
        self._stop.set()

    def shutdown(self) -> None:
        """Leave the vehicle in a safe state, then stop. Flying it in OFFBOARD: Hold in the air; on the
        ground never Hold (PX4 lifts off again): DISARM once PX4 reports it on the ground, PX4's land
        mode while in ground contact it has not recognised yet (it detects the landing and disarms)."""
        snap = self.vehicle.snapshot()
        ours = self.mission is not None and self.mission.outcome not in FINAL_OUTCOMES
        if ours and snap.armed and snap.main_mode == MAIN_OFFBOARD:
            if snap.landed_state == LANDED_STATE_ON_GROUND:
                command, action = DISARM_COMMAND, "DISARM requested (on the ground)"
            elif getattr(self.mission, "on_ground", False):
                command, action = LAND_COMMAND, "AUTO.LAND requested (in ground contact, not yet detected)"
            else:
                command, action = HOLD_COMMAND, "AUTO.LOITER requested"
            self.vehicle.submit_command(*command)
            self.log.write({"t": self.clock.now(), "event": "shutdown", "action": action})
        self.streamer.stop()
        self.feed.stop()
        self.vehicle.stop()
        self.log.close()
