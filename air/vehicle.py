"""The PX4 autopilot as the companion sees it over MAVLink (the shell around the mission FSM).

A receive thread tracks heartbeat, mode, armed state, landed state, position, battery, command
acks and parameter values; commands are sent as COMMAND_LONG and resent until PX4 acknowledges
them or the timeout passes (the MAVLink command protocol); setpoints go out from their own
thread at a fixed rate (:class:`SetpointStreamer`) so nothing else can stall them.
"""

from __future__ import annotations

import threading

from air.mission_types import Setpoint, VehicleSnapshot
from air.px4_protocol import CommandResult, command_long_params, command_result, vehicle_snapshot
from panodock.clock import Clock, PeriodicTask, RealClock
from panodock.dialect import mavlink
from panodock.link import MavLink, heartbeat_sender
from panodock.params.protocol import ParamProtocol
from panodock.params.wire import MAV_PARAM_TYPE_INT32, decode_param_id, decode_value, encode_value
from panodock.px4 import LANDED_STATE_UNDEFINED, battery_low, split_custom_mode

PX4_STREAMS_HZ = {
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
    mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0,
    mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: 2.0,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: 2.0,
    mavlink.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    mavlink.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 2.0,
    mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: 2.0,
}
ACCURACY_STALE_S = 3.0  # an accuracy older than this is not reported (the mission assumes its default)
_UINT16_MAX = 0xFFFF
# SET_POSITION_TARGET_LOCAL_NED type_mask bits that say "ignore"
_IGNORE_POS, _IGNORE_VEL, _IGNORE_ACC = 0x7, 0x38, 0x1C0
_IGNORE_YAW, _IGNORE_YAW_RATE = 0x400, 0x800
_IGNORE_Z, _IGNORE_VX_VY, _FORCE = 0x4, 0x18, 0x200




class _PendingCommand:
    def __init__(self, command: int, params: tuple[float, ...], deadline: float, resend_at: float,
                 timeout_s: float) -> None:
        self.command = command
        self.timeout_s = timeout_s
        self.params = params
        self.deadline = deadline
        self.resend_at = resend_at
        self.confirmation = 0
        self.result: CommandResult | None = None


def setpoint_fields(sp: Setpoint) -> tuple[int, tuple[float, float, float], tuple[float, float, float], float]:
    """(type_mask, position, velocity, yaw) of SET_POSITION_TARGET_LOCAL_NED for a setpoint."""
    mask = _IGNORE_ACC | _IGNORE_YAW_RATE
    if sp.down_by_velocity:  # x, y position + vz (4060 without yaw): the descent PX4 detects as landing
        mask |= _IGNORE_Z | _IGNORE_VX_VY | _FORCE
    if sp.position is None:
        mask |= _IGNORE_POS
    if sp.velocity is None:
        mask |= _IGNORE_VEL
    if sp.yaw is None:
        mask |= _IGNORE_YAW
    return mask, sp.position or (0.0, 0.0, 0.0), sp.velocity or (0.0, 0.0, 0.0), sp.yaw or 0.0


def setpoint_message(sp: Setpoint, target_system: int, target_component: int, time_boot_ms: int):
    """SET_POSITION_TARGET_LOCAL_NED (frame LOCAL_NED) for a position and/or velocity setpoint."""
    mask, pos, vel, yaw = setpoint_fields(sp)
    return mavlink.MAVLink_set_position_target_local_ned_message(
        time_boot_ms & 0xFFFFFFFF, target_system, target_component, mavlink.MAV_FRAME_LOCAL_NED, mask,
        pos[0], pos[1], pos[2], vel[0], vel[1], vel[2], 0.0, 0.0, 0.0, yaw, 0.0)


class Px4Vehicle:
    """MAVSDK-like view of one PX4 vehicle on a link (the companion is component ``AIR_COMPONENT_ID``)."""

    def __init__(self, link: MavLink, *, clock: Clock | None = None, target_system: int = 1,
                 target_component: int = 1, heartbeat_timeout_s: float = 2.0,
                 param_protocol: ParamProtocol | None = None, poll_period_s: float = 0.005) -> None:
        self.link = link
        self.clock = clock or RealClock()
        self.target_system = target_system
        self.target_component = target_component
        self._hb_timeout = heartbeat_timeout_s
        self._params_server = param_protocol
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._receiver = PeriodicTask(self._receive_once, poll_period_s, clock=self.clock, name="px4-receive")
        self._heartbeat: PeriodicTask | None = None
        self._pending: dict[int, _PendingCommand] = {}
        self._px4_params: dict[str, float | int] = {}
        self._started_at = self.clock.now()
        # tracked state
        self.last_heartbeat: float | None = None
        self.armed = False
        self.main_mode = 0
        self.sub_mode = 0
        self.landed_state = LANDED_STATE_UNDEFINED
        self.position: tuple[float, float, float] | None = None
        self.velocity: tuple[float, float, float] | None = None
        self.position_t: float | None = None  # when LOCAL_POSITION_NED last came (this clock)
        self.battery_remaining: float | None = None
        self.battery_low = False
        self.battery_charge_state = 0  # MAV_BATTERY_CHARGE_STATE (0: not reported)
        self.home: tuple[float, float, float] | None = None
        # (horizontal m, vertical m, time) from ESTIMATOR_STATUS, and from GPS_RAW_INT as the fallback
        self._estimator_accuracy: tuple[float | None, float | None, float] | None = None
        self._gps_accuracy: tuple[float | None, float | None, float] | None = None
        self.statustexts: list[tuple[float, int, str]] = []
        self.foreign_system = 0  # messages from another system id, ignored

    # -- lifecycle -------------------------------------------------------------------------
    def start(self) -> Px4Vehicle:
        self._heartbeat = heartbeat_sender(self.link, mav_type=mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                                           clock=self.clock)
        self._receiver.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._heartbeat is not None:
            self._heartbeat.stop()
        self._receiver.stop()

    # -- state -----------------------------------------------------------------------------
    def connected(self, now: float | None = None) -> bool:
        now = self.clock.now() if now is None else now
        return self.last_heartbeat is not None and now - self.last_heartbeat <= self._hb_timeout

    def snapshot(self, now: float | None = None) -> VehicleSnapshot:
        now = self.clock.now() if now is None else now
        with self._lock:
            horizontal, vertical = self.accuracy(now)
            return vehicle_snapshot(now, connected=self.connected(now), armed=self.armed,
                                    main_mode=self.main_mode, sub_mode=self.sub_mode, landed_state=self.landed_state,
                                    position=self.position, velocity=self.velocity,
                                    battery_remaining=self.battery_remaining, battery_low=self.battery_low,
                                    horizontal_accuracy=horizontal, vertical_accuracy=vertical,
                                    position_t=self.position_t, battery_charge_state=self.battery_charge_state)

    def accuracy(self, now: float) -> tuple[float | None, float | None]:
        """(horizontal, vertical) position accuracy in metres: ESTIMATOR_STATUS's when fresh, else
        GPS_RAW_INT's; None where neither is fresh (older than ``ACCURACY_STALE_S``)."""
        out: list[float | None] = [None, None]
        for source in (self._gps_accuracy, self._estimator_accuracy):  # the estimator's wins
            if source is None or now - source[2] > ACCURACY_STALE_S:
                continue
            for i in (0, 1):
                if source[i] is not None:
                    out[i] = source[i]
        return out[0], out[1]

    def wait_connected(self, timeout_s: float) -> bool:
        deadline = self.clock.now() + timeout_s
        while not self.connected() and self.clock.now() < deadline and not self._stopped():
            self.clock.sleep(0.05)
        return self.connected()

    def _stopped(self) -> bool:
        return self._stop.is_set() or getattr(self.clock, "stopped", False)

    # -- commands ----------------------------------------------------------------------------
    def submit_command(self, command: int, params: tuple[float, ...] = (), *, timeout_s: float = 1.5,
                       resend_s: float = 0.5) -> _PendingCommand:
        """Send COMMAND_LONG now; resent every ``resend_s`` until acknowledged or ``timeout_s``."""
        params = command_long_params(params)
        now = self.clock.now()
        pending = _PendingCommand(command, params, now + timeout_s, now + resend_s, timeout_s)
        with self._lock:
            old = self._pending.get(command)
            if old is not None and old.result is None:  # PX4 acks by command id: the newer request takes its ack
                old.result = CommandResult(command, None, "superseded by a newer request for the same command")
            self._pending[command] = pending
        self._send_command(pending)
        return pending

    def command(self, command: int, params: tuple[float, ...] = (), *, timeout_s: float = 1.5) -> CommandResult:
        """Send a command and wait (on the clock) for its COMMAND_ACK."""
        pending = self.submit_command(command, params, timeout_s=timeout_s)
        while pending.result is None and not self._stopped():
            self.clock.sleep(0.01)
        return pending.result or CommandResult(command, None, "stopped")

    def _send_command(self, pending: _PendingCommand) -> None:
        self.link.send(mavlink.MAVLink_command_long_message(
            self.target_system, self.target_component, pending.command, pending.confirmation, *pending.params))

    def _service_commands(self, now: float) -> None:
        with self._lock:
            pending = [p for p in self._pending.values() if p.result is None]
        for p in pending:
            if now >= p.deadline:
                p.result = CommandResult(p.command, None, f"no COMMAND_ACK within {p.timeout_s:.1f} s")
            elif now >= p.resend_at:
                p.confirmation = min(p.confirmation + 1, 255)
                p.resend_at = now + 0.5
                self._send_command(p)

    # -- parameters of PX4 -----------------------------------------------------------------
    def read_params(self, names: tuple[str, ...], *, timeout_s: float = 3.0) -> dict[str, float | int]:
        """Read PX4 parameters by name (PARAM_REQUEST_READ); missing ones are absent in the result."""
        deadline = self.clock.now() + timeout_s
        next_ask = 0.0
        while not self._stopped():
            now = self.clock.now()
            with self._lock:
                missing = [n for n in names if n not in self._px4_params]
            if not missing or now >= deadline:
                break
            if now >= next_ask:
                for name in missing:
                    self.link.send(mavlink.MAVLink_param_request_read_message(
                        self.target_system, self.target_component, name.encode("ascii"), -1))
                next_ask = now + 0.5
            self.clock.sleep(0.02)
        with self._lock:
            return {n: self._px4_params[n] for n in names if n in self._px4_params}

    def set_param(self, name: str, value: int, *, timeout_s: float = 3.0) -> float | int | None:
        """Set an INT32 PX4 parameter (PARAM_SET, resent every 0.5 s) and return the value PX4 then
        reports (PARAM_VALUE): the new one as soon as it is reported; at ``timeout_s`` the last one
        reported (the old one when PX4 refused), or None when it never answered. A PARAM_VALUE
        still in flight from the read before can arrive after the set with the old value, so an old
        value alone does not end the wait."""
        wire = encode_value(int(value), MAV_PARAM_TYPE_INT32)
        deadline = self.clock.now() + timeout_s
        with self._lock:
            self._px4_params.pop(name, None)
        next_send = 0.0
        while not self._stopped():
            now = self.clock.now()
            with self._lock:
                seen = self._px4_params.get(name)
            if seen is not None and float(seen) == float(value):
                return seen
            if now >= deadline:
                return seen
            if now >= next_send:
                self.link.send(mavlink.MAVLink_param_set_message(
                    self.target_system, self.target_component, name.encode("ascii"), wire, MAV_PARAM_TYPE_INT32))
                next_send = now + 0.5
            self.clock.sleep(0.02)
        return None

    # -- setpoints and streams ---------------------------------------------------------------
    def send_setpoint(self, sp: Setpoint) -> None:
        ms = int((self.clock.now() - self._started_at) * 1000)
        self.link.send(setpoint_message(sp, self.target_system, self.target_component, ms))

    def request_streams(self, rates_hz: dict[int, float] | None = None) -> None:
        for msg_id, hz in (rates_hz or PX4_STREAMS_HZ).items():
            self.submit_command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, (float(msg_id), 1e6 / hz))

    # -- receive loop --------------------------------------------------------------------------
    def _receive_once(self) -> None:
        now = self.clock.now()
        for msg in self.link.poll():
            self._handle(msg, now)
        self._service_commands(now)

    def _handle(self, msg, now: float) -> None:
        kind = msg.get_type()
        if self._params_server is not None and kind.startswith("PARAM_") and kind != "PARAM_VALUE":
            for reply in self._params_server.handle(msg):
                self.link.send(reply)
            return
        if msg.get_srcSystem() != self.target_system:
            self.foreign_system += 1
            return
        handler = getattr(self, f"_on_{kind.lower()}", None)
        if handler is not None:
            with self._lock:
                handler(msg, now)

    def _on_heartbeat(self, msg, now: float) -> None:
        if msg.get_srcComponent() != self.target_component or msg.autopilot != mavlink.MAV_AUTOPILOT_PX4:
            return
        self.last_heartbeat = now
        self.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        self.main_mode, self.sub_mode = split_custom_mode(msg.custom_mode)

    def _on_local_position_ned(self, msg, now: float) -> None:
        self.position = (msg.x, msg.y, msg.z)
        self.velocity = (msg.vx, msg.vy, msg.vz)
        self.position_t = now

    def _on_extended_sys_state(self, msg, now: float) -> None:
        self.landed_state = msg.landed_state

    def _on_sys_status(self, msg, now: float) -> None:
        if msg.battery_remaining >= 0:
            self.battery_remaining = min(msg.battery_remaining, 100) / 100.0

    def _on_battery_status(self, msg, now: float) -> None:
        if msg.battery_remaining >= 0:
            self.battery_remaining = min(msg.battery_remaining, 100) / 100.0
        self.battery_low = battery_low(msg.charge_state)
        self.battery_charge_state = msg.charge_state

    def _on_estimator_status(self, msg, now: float) -> None:
        self._estimator_accuracy = (_metres(msg.pos_horiz_accuracy), _metres(msg.pos_vert_accuracy), now)

    def _on_gps_raw_int(self, msg, now: float) -> None:
        # h_acc / v_acc (mm, MAVLink 2 extensions) when given; else eph / epv (cm in the older definition)
        h_acc, v_acc = getattr(msg, "h_acc", 0) or 0, getattr(msg, "v_acc", 0) or 0
        horizontal = h_acc / 1000.0 if h_acc > 0 else (msg.eph / 100.0 if msg.eph != _UINT16_MAX else None)
        vertical = v_acc / 1000.0 if v_acc > 0 else (msg.epv / 100.0 if msg.epv != _UINT16_MAX else None)
        self._gps_accuracy = (horizontal, vertical, now)

    def _on_home_position(self, msg, now: float) -> None:
        self.home = (msg.x, msg.y, msg.z)

    def _on_statustext(self, msg, now: float) -> None:
        self.statustexts.append((now, msg.severity, str(msg.text)))
        del self.statustexts[:-100]

    def _on_command_ack(self, msg, now: float) -> None:
        pending = self._pending.get(msg.command)
        if pending is None or pending.result is not None:
            return
        if msg.result == mavlink.MAV_RESULT_IN_PROGRESS:
            pending.deadline = max(pending.deadline, now + 3.0)
            pending.resend_at = pending.deadline
            return
        pending.result = command_result(msg.command, msg.result)

    def _on_param_value(self, msg, now: float) -> None:
        if msg.get_srcComponent() != self.target_component:
            return
        self._px4_params[decode_param_id(msg.param_id)] = decode_value(msg.param_value, msg.param_type)


def _metres(value: float) -> float | None:
    """An accuracy field as metres, None when not a finite non-negative number (NaN: not known)."""
    return float(value) if value == value and 0.0 <= value < float("inf") else None


class SetpointStreamer:
    """Streams the current setpoint at ``rate_hz`` from its own thread; None = send nothing.

    A setpoint flown by velocity alone (the pad-relative loop's) is a command for the next tick,
    not a place: left unrenewed for ``velocity_max_age_s`` (the mission's tick stalled) it is sent
    with no horizontal velocity, so the vehicle stops where it is rather than going on."""

    def __init__(self, vehicle: Px4Vehicle, rate_hz: float, *, realtime_priority: int = 0,
                 velocity_max_age_s: float = 0.5) -> None:
        self._vehicle = vehicle
        self._setpoint: Setpoint | None = None
        self._set_at = 0.0
        self.velocity_max_age_s = velocity_max_age_s
        self.sent_times: list[float] = []
        self.record_times = False
        self._sender = PeriodicTask(self._tick, 1.0 / rate_hz, clock=vehicle.clock, name="setpoints",
                                    realtime_priority=realtime_priority)

    @property
    def task(self) -> PeriodicTask:
        return self._sender

    @property
    def setpoint(self) -> Setpoint | None:
        return self._setpoint

    @setpoint.setter
    def setpoint(self, value: Setpoint | None) -> None:
        self._set_at = self._vehicle.clock.now()
        self._setpoint = value  # one reference assignment: atomic

    def _tick(self) -> None:
        sp = self._setpoint
        if sp is not None and sp.position is None and sp.velocity is not None \
                and self._vehicle.clock.now() - self._set_at > self.velocity_max_age_s:
            sp = Setpoint(None, velocity=(0.0, 0.0, sp.velocity[2]), yaw=sp.yaw)
        if sp is not None:
            self._vehicle.send_setpoint(sp)
            if self.record_times:
                self.sent_times.append(self._vehicle.clock.now())

    def start(self) -> SetpointStreamer:
        self._sender.start()
        return self

    def stop(self) -> None:
        self._sender.stop()
