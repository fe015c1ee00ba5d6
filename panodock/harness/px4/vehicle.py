"""The simulated PX4 on a real MAVLink 2 link: UDP, commands, telemetry, parameter protocol.

The shell around :class:`~panodock.harness.px4.model.Px4Model`: one background thread polls the UDP
socket without blocking, feeds the model, steps it and streams telemetry on simulated time, then
sleeps on the :class:`~panodock.clock.Clock` (never on anything else), so that with a
``LockstepClock`` a closed loop runs far faster than real time.

``udpin:HOST:PORT`` binds there and, like PX4, replies to whichever address last sent to it;
``udpout:HOST:PORT`` sends to that address (PX4 SITL's offboard link sends to 14540).
With a ``LockstepClock``, register the calling thread on the clock before :meth:`start`.
"""

from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"

import math  # noqa: E402
import socket  # noqa: E402
import struct  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from collections import deque  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from typing import Any  # noqa: E402

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from panodock.clock import Clock, RealClock  # noqa: E402
from panodock.params.wire import decode_param_id, decode_value, encode_value  # noqa: E402
from panodock.harness.px4 import modes as m  # noqa: E402
from panodock.harness.px4 import telemetry as tm  # noqa: E402
from panodock.harness.px4.estimator import EstimatorNoise  # noqa: E402
from panodock.harness.px4.model import Px4Model  # noqa: E402
from panodock.harness.px4.params import PX4_PARAM_DEFS, PX4_PARAM_INDEX  # noqa: E402

SYSID = 1
COMPID = 1
HASH_CHECK = "_HASH_CHECK"
MAV_PARAM_TYPE_UINT32 = 5
PARAMS_PER_TICK = 10  # a parameter list goes out at ~1000/s (100 Hz loop), not in one burst
_LINK_COMMANDS = (
    m.CMD_SET_MESSAGE_INTERVAL,
    m.CMD_GET_MESSAGE_INTERVAL,
    m.CMD_REQUEST_MESSAGE,
    m.CMD_REQUEST_AUTOPILOT_CAPABILITIES,
)
_RELATIVE_ALT_FRAMES = (3, 6, 11)  # MAV_FRAME_GLOBAL_RELATIVE_ALT(_INT), GLOBAL_TERRAIN_ALT


@dataclass(frozen=True)
class LinkStats:
    """Counters of the vehicle's link (messages, except ``malformed``: bad frames/bytes)."""

    received: int
    sent: int
    malformed: int
    dropped: int
    ignored: int


class _Outbox:
    """The ``file`` of the vehicle's MAVLink encoder: every packed frame goes through the link."""

    def __init__(self, vehicle: SimulatedPx4) -> None:
        self._vehicle = vehicle

    def write(self, buf: bytes) -> None:
        self._vehicle._queue_out(bytes(buf))


def _parse_url(url: str) -> tuple[str, str, int]:
    kind, _, rest = url.partition(":")
    host, _, port = rest.rpartition(":")
    if kind not in ("udpin", "udpout") or not host or not port.isdigit():
        raise ValueError(f"vehicle URL must be udpin:HOST:PORT or udpout:HOST:PORT, got {url!r}")
    return kind, host, int(port)


class SimulatedPx4:
    """A PX4 multicopter (sysid 1, compid 1) on a UDP MAVLink link.

    Parameters
    ----------
    url
        ``udpin:HOST:PORT`` or ``udpout:HOST:PORT``.
    clock
        What the loop reads time from and sleeps on (``RealClock`` by default).
    model
        The vehicle behaviour; by default ``Px4Model(seed=seed, noise=noise, boot_time=clock.now())``.
    step_dt
        Loop period (s): physics, link polling and telemetry run at this rate.

    ``model`` is shared with the loop thread: hold :attr:`lock` to read several of its fields
    consistently or to call its methods directly; the hooks below take it themselves.
    """

    def __init__(
        self,
        url: str,
        *,
        clock: Clock | None = None,
        model: Px4Model | None = None,
        seed: int = 0,
        noise: bool | EstimatorNoise = True,
        step_dt: float = 0.01,
    ) -> None:
        kind, host, port = _parse_url(url)
        if not 0.0 < step_dt <= 0.1:
            raise ValueError(f"step_dt must be in (0, 0.1] s, got {step_dt}")
        self.url = url
        self.clock: Clock = clock if clock is not None else RealClock()
        self.model = model if model is not None else Px4Model(seed=seed, noise=noise, boot_time=self.clock.now())
        self.step_dt = float(step_dt)
        self._conn = mavutil.mavlink_connection(url, source_system=SYSID, source_component=COMPID)
        self._sock: socket.socket = self._conn.port
        self._sock.setblocking(False)
        self._udpin = kind == "udpin"
        self._peer: tuple[str, int] | None = None if self._udpin else (socket.gethostbyname(host), port)
        self._mav = mavlink2.MAVLink(_Outbox(self), srcSystem=SYSID, srcComponent=COMPID)
        self._mav.robust_parsing = True
        self.lock = threading.RLock()
        self._lock = self.lock
        self._stop = threading.Event()
        self._registered = threading.Event()
        self._thread: threading.Thread | None = None
        self._inbox: deque[tuple[float, bytes, tuple[str, int]]] = deque()
        self._outbox: deque[tuple[float, bytes]] = deque()
        self._drop = False
        self._delay = 0.0
        self._now = self.clock.now()
        self._intervals: dict[int, float] = {k: 1.0 / hz for k, hz in tm.DEFAULT_RATES_HZ.items()}
        self._next_due: dict[int, float] = {k: self._now for k in self._intervals}
        self._received = self._sent = self._malformed = self._dropped = self._ignored = 0
        self._param_queue: deque[int] = deque()

    # ------------------------------------------------------------------ lifecycle
    @property
    def address(self) -> str:
        """Where the vehicle listens or sends, in words."""
        if self._udpin:
            host, port = self._sock.getsockname()[:2]
            return f"listening on {host}:{port} (udpin), replying to the last sender"
        host, port = self._peer if self._peer is not None else ("?", 0)
        return f"sending to {host}:{port} (udpout)"

    @property
    def local_port(self) -> int:
        return int(self._sock.getsockname()[1])

    def start(self) -> None:
        """Run the vehicle in a background thread (returns once the thread is on the clock)."""
        if self._thread is not None:
            raise RuntimeError("vehicle already started")
        self._thread = threading.Thread(target=self._run, name="simulated-px4", daemon=True)
        self._thread.start()
        self._registered.wait(timeout=5.0)

    def stop(self, timeout: float = 5.0) -> bool:
        """Stop the loop and close the socket; False if the thread is still running after ``timeout``.

        Safe to call from a thread that takes part in a LockstepClock (it keeps sleeping on the
        clock so that simulated time moves on) and from one that does not.
        """
        self._stop.set()
        thread = self._thread
        if thread is None:
            self._conn.close()
            return True
        if thread is threading.current_thread():
            return False
        deadline = time.monotonic() + timeout
        while thread.is_alive() and time.monotonic() < deadline:
            try:
                self.clock.sleep(self.step_dt)
            except RuntimeError:  # not registered on the lockstep clock: just wait
                thread.join(timeout=0.05)
        return not thread.is_alive()

    # ------------------------------------------------------------------ test hooks
    def pilot_set_mode(self, main: int, sub: int = 0) -> bool:
        """A pilot switching mode on the RC (refusals come as STATUSTEXT)."""
        with self._lock:
            return self.model.pilot_set_mode(self.clock.now(), main, sub)

    def pilot_move_sticks(self) -> bool:
        """A pilot moving the sticks (takes over where COM_RC_OVERRIDE allows it)."""
        with self._lock:
            return self.model.pilot_move_sticks(self.clock.now())

    def set_battery(self, fraction: float) -> None:
        with self._lock:
            self.model.set_battery(fraction)

    def set_link(self, drop: bool = False, delay_s: float = 0.0) -> None:
        """Drop, or delay by ``delay_s``, everything the link carries in both directions."""
        if not (math.isfinite(delay_s) and delay_s >= 0.0):
            raise ValueError(f"link delay must be a finite number >= 0, got {delay_s}")
        with self._lock:
            self._drop, self._delay = bool(drop), float(delay_s)

    @property
    def stats(self) -> LinkStats:
        with self._lock:
            return LinkStats(self._received, self._sent, self._malformed, self._dropped, self._ignored)

    # ------------------------------------------------------------------ loop
    def _run(self) -> None:
        clock = self.clock
        clock.register()
        self._registered.set()
        try:
            next_tick = clock.now()
            while not self._stop.is_set() and not getattr(clock, "stopped", False):
                with self._lock:
                    self._tick(clock.now())
                next_tick += self.step_dt
                now = clock.now()
                if next_tick < now:  # fell behind real time: do not try to catch up in a burst
                    next_tick = now + self.step_dt
                clock.sleep_until(next_tick)
        finally:
            clock.unregister()
            self._conn.close()

    def _tick(self, now: float) -> None:
        self._now = now
        self._poll_socket(now)
        while self._inbox and self._inbox[0][0] <= now:
            _, data, addr = self._inbox.popleft()
            self._handle_datagram(data, addr)
        self.model.step(now)
        for _ in range(min(PARAMS_PER_TICK, len(self._param_queue))):
            index = self._param_queue.popleft()
            self._send_param(index) if index >= 0 else self._send_hash_check()
        for text in self.model.pop_statustexts():
            self._send(tm.statustext(self._mav, text))
        self._stream_telemetry(now)
        self._flush_outbox(now)

    def _poll_socket(self, now: float) -> None:
        while True:
            try:
                data, addr = self._sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionError:  # ICMP port unreachable from an earlier send
                continue
            except OSError:
                return
            if self._drop:
                self._dropped += 1
                continue
            self._inbox.append((now + self._delay, data, addr))

    def _handle_datagram(self, data: bytes, addr: tuple[str, int]) -> None:
        if self._udpin:
            self._peer = addr
        try:
            msgs = self._mav.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - a malformed datagram must never stop the vehicle
            self._malformed += 1
            self._mav.buf, self._mav.buf_index = bytearray(), 0
            return
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                self._malformed += 1
                continue
            self._received += 1
            try:
                self._handle_message(msg)
            except (ValueError, TypeError, OverflowError):
                self._malformed += 1

    def _stream_telemetry(self, now: float) -> None:
        for msg_id, interval in self._intervals.items():
            due = self._next_due.get(msg_id, now)
            if now + 1e-9 < due:
                continue
            self._send(tm.ENCODERS[msg_id](self._mav, self.model, now))
            due += interval
            self._next_due[msg_id] = due if due > now else now + interval

    # ------------------------------------------------------------------ sending
    def _send(self, msg: Any) -> None:
        self._mav.send(msg)

    def _queue_out(self, buf: bytes) -> None:
        if self._drop:
            self._dropped += 1
            return
        self._outbox.append((self._now + self._delay, buf))
        if self._delay == 0.0:
            self._flush_outbox(self._now)

    def _flush_outbox(self, now: float) -> None:
        while self._outbox and self._outbox[0][0] <= now:
            _, buf = self._outbox.popleft()
            if self._peer is None:
                continue
            try:
                self._sock.sendto(buf, self._peer)
                self._sent += 1
            except OSError:
                pass

    def _ack(self, msg: Any, command: int, result: int) -> None:
        self._send(
            self._mav.command_ack_encode(
                command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
            )
        )

    # ------------------------------------------------------------------ receiving
    def _handle_message(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "COMMAND_LONG":
            if self._for_me(msg):
                params = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]
                self._handle_command(msg, msg.command, params)
        elif kind == "COMMAND_INT":
            if self._for_me(msg):
                z = msg.z
                if msg.command == m.CMD_NAV_TAKEOFF and msg.frame in _RELATIVE_ALT_FRAMES:
                    z = self.model.local_to_global(self.model.home_ned)[2] + z
                params = [msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), z]
                self._handle_command(msg, msg.command, params)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            if not self._for_me(msg) or not self.model.set_position_target(
                self._now, msg.type_mask, (msg.x, msg.y, msg.z), (msg.vx, msg.vy, msg.vz), msg.yaw,
                acceleration=(msg.afx, msg.afy, msg.afz), yaw_rate=msg.yaw_rate, frame=msg.coordinate_frame,
            ):
                self._ignored += 1
        elif kind == "SET_MODE":
            if msg.target_system == SYSID:
                main, sub = m.split_custom_mode(msg.custom_mode)
                self._handle_command(msg, m.CMD_DO_SET_MODE, [msg.base_mode, main, sub, 0.0, 0.0, 0.0, 0.0])
        elif kind == "PARAM_REQUEST_LIST":
            if self._params_for_me(msg):  # sent over the next ticks, then _HASH_CHECK
                self._param_queue = deque(range(len(PX4_PARAM_DEFS))) + deque([-1])
        elif kind == "PARAM_REQUEST_READ":
            if self._params_for_me(msg):
                index = msg.param_index
                if index < 0 and decode_param_id(msg.param_id) == HASH_CHECK:
                    self._send_hash_check()
                    return
                if index < 0:
                    index = PX4_PARAM_INDEX.get(decode_param_id(msg.param_id), -1)
                if 0 <= index < len(PX4_PARAM_DEFS):
                    self._send_param(index)
                else:
                    self._ignored += 1
        elif kind == "PARAM_SET":
            if self._params_for_me(msg):
                self._handle_param_set(msg)

    @staticmethod
    def _for_me(msg: Any) -> bool:
        return msg.target_system in (0, SYSID) and msg.target_component in (0, COMPID)

    @staticmethod
    def _params_for_me(msg: Any) -> bool:
        return msg.target_system == SYSID and msg.target_component in (0, COMPID)

    def _handle_command(self, msg: Any, command: int, params: list[float]) -> None:
        if command in _LINK_COMMANDS:
            self._handle_link_command(msg, command, params)
            return
        result, texts = self.model.command_long(self._now, command, params, source_component=msg.get_srcComponent())
        self._ack(msg, command, result)
        for text in texts:
            self._send(tm.statustext(self._mav, text))

    def _handle_link_command(self, msg: Any, command: int, params: list[float]) -> None:
        msg_id = int(params[0]) if math.isfinite(params[0]) else -1
        if command == m.CMD_SET_MESSAGE_INTERVAL:
            interval_us = params[1]
            if msg_id not in tm.ENCODERS or msg_id == tm.MSG_AUTOPILOT_VERSION or not math.isfinite(interval_us):
                self._ack(msg, command, m.MAV_RESULT_FAILED)
                return
            if interval_us < 0:
                self._intervals.pop(msg_id, None)
            else:
                default = tm.DEFAULT_RATES_HZ.get(msg_id)
                if interval_us == 0 and default is None:
                    self._intervals.pop(msg_id, None)
                else:
                    self._intervals[msg_id] = 1.0 / default if interval_us == 0 else interval_us / 1e6
                    self._next_due[msg_id] = self._now
            self._ack(msg, command, m.MAV_RESULT_ACCEPTED)
        elif command == m.CMD_GET_MESSAGE_INTERVAL:
            self._ack(msg, command, m.MAV_RESULT_ACCEPTED)
            interval = self._intervals.get(msg_id)
            us = 0 if msg_id not in tm.ENCODERS else (-1 if interval is None else int(interval * 1e6))
            self._send(self._mav.message_interval_encode(max(msg_id, 0), us))
        else:
            if command == m.CMD_REQUEST_AUTOPILOT_CAPABILITIES:
                msg_id = tm.MSG_AUTOPILOT_VERSION
            encoder = tm.ENCODERS.get(msg_id)
            self._ack(msg, command, m.MAV_RESULT_ACCEPTED if encoder else m.MAV_RESULT_DENIED)
            if encoder is not None:
                self._send(encoder(self._mav, self.model, self._now))

    def _send_param(self, index: int) -> None:
        d = PX4_PARAM_DEFS[index]
        value = self.model.params[d.name]
        wire = encode_value(int(value) if d.is_int else value, d.param_type)
        self._send(
            self._mav.param_value_encode(d.name.encode("ascii"), wire, d.param_type, len(PX4_PARAM_DEFS), index)
        )

    def _send_hash_check(self) -> None:
        """PX4 ends a parameter list with ``_HASH_CHECK`` (UINT32, param_index -1 = 65535)."""
        wire = struct.unpack("<f", struct.pack("<I", self.model.params.hash_check()))[0]
        self._send(self._mav.param_value_encode(HASH_CHECK.encode("ascii"), wire, MAV_PARAM_TYPE_UINT32,
                                                len(PX4_PARAM_DEFS), 0xFFFF))

    def _handle_param_set(self, msg: Any) -> None:
        name = decode_param_id(msg.param_id)
        index = PX4_PARAM_INDEX.get(name)
        if index is None:
            self._ignored += 1
            return
        d = PX4_PARAM_DEFS[index]
        if msg.param_type == d.param_type:  # PX4 refuses another type and answers the current value
            self.model.set_param(name, decode_value(msg.param_value, d.param_type))
        self._send_param(index)
