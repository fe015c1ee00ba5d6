"""One MAVLink 2 UDP link of the simulated PX4: socket, peer, encoder, streams, fault injection.

PX4 runs one MAVLink instance per link, each with its own socket, sequence numbers, stream
rates (its mode's profile, changed per link by SET_MESSAGE_INTERVAL), parameter and mission
transfers. :class:`MavLink` is one such instance; the vehicle shell owns one per link and feeds
every link's messages to the same model.

``udpin:HOST:PORT`` binds there and replies to whichever address last sent to it;
``udpout:HOST:PORT`` sends to that address from ``local_port`` (any free port by default) and,
with ``follow_sender`` (PX4's GCS link), switches to whoever last sent to it.
"""

from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"

import socket  # noqa: E402
from collections import deque  # noqa: E402
from collections.abc import Callable, Iterator, Mapping  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from typing import Any  # noqa: E402

from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

SYSID = 1
COMPID = 1


@dataclass(frozen=True)
class LinkStats:
    """Counters of a link (messages, except ``malformed``: bad frames/bytes)."""

    received: int
    sent: int
    malformed: int
    dropped: int
    ignored: int


def parse_url(url: str) -> tuple[str, str, int]:
    kind, _, rest = url.partition(":")
    host, _, port = rest.rpartition(":")
    if kind not in ("udpin", "udpout") or not host or not port.isdigit():
        raise ValueError(f"vehicle URL must be udpin:HOST:PORT or udpout:HOST:PORT, got {url!r}")
    return kind, host, int(port)


class _Outbox:
    """The ``file`` of a link's MAVLink encoder: every packed frame goes through the link."""

    def __init__(self, link: MavLink) -> None:
        self._link = link

    def write(self, buf: bytes) -> None:
        self._link.queue_out(bytes(buf))


class MavLink:
    """One link: ``rates_hz`` is its stream profile (message id -> Hz)."""

    def __init__(
        self,
        url: str,
        rates_hz: Mapping[int, float],
        *,
        name: str = "link",
        local_port: int | None = None,
        follow_sender: bool | None = None,
        now: float = 0.0,
    ) -> None:
        kind, host, port = parse_url(url)
        self.url, self.name = url, name
        self.udpin = kind == "udpin"
        self.follow_sender = self.udpin if follow_sender is None else bool(follow_sender)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        if self.udpin:
            self.sock.bind((host, port))
            self.peer: tuple[str, int] | None = None
        else:
            self.sock.bind(("0.0.0.0", local_port or 0))
            self.peer = (socket.gethostbyname(host), port)
        self.sock.setblocking(False)
        self.mav = mavlink2.MAVLink(_Outbox(self), srcSystem=SYSID, srcComponent=COMPID)
        self.mav.robust_parsing = True
        self.profile = dict(rates_hz)
        self.drop, self.delay = False, 0.0
        self.now = now
        self.inbox: deque[tuple[float, bytes, tuple[str, int]]] = deque()
        self.outbox: deque[tuple[float, bytes]] = deque()
        self.param_queue: deque[int] = deque()
        self.received = self.sent = self.malformed = self.dropped = self.ignored = 0
        self.reset_streams(now)
        self.mission: Any = None  # the link's mission transfer (set by the shell)

    # ------------------------------------------------------------------ streams
    def reset_streams(self, now: float) -> None:
        """Back to the profile's rates (at boot and after a reboot)."""
        self.intervals: dict[int, float] = {k: 1.0 / hz for k, hz in self.profile.items() if hz > 0}
        self.next_due: dict[int, float] = {k: now for k in self.intervals}

    def set_interval(self, msg_id: int, interval_us: float, now: float) -> None:
        """SET_MESSAGE_INTERVAL: -1 stops, 0 back to the profile's rate, else every ``interval_us``."""
        default = self.profile.get(msg_id)
        if interval_us < 0 or (interval_us == 0 and not default):
            self.intervals.pop(msg_id, None)
            return
        self.intervals[msg_id] = 1.0 / default if interval_us == 0 and default else interval_us / 1e6
        self.next_due[msg_id] = now

    def stream(self, now: float, encode: Callable[[int], Any]) -> None:
        """Send every stream that is due (``encode`` may answer None: nothing to send)."""
        for msg_id, interval in list(self.intervals.items()):
            due = self.next_due.get(msg_id, now)
            if now + 1e-9 < due:
                continue
            msg = encode(msg_id)
            if msg is not None:
                self.send(msg)
            due += interval
            self.next_due[msg_id] = due if due > now else now + interval

    # ------------------------------------------------------------------ receiving
    def poll(self, now: float) -> None:
        self.now = now
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionError:  # ICMP port unreachable from an earlier send
                continue
            except OSError:
                return
            if self.drop:
                self.dropped += 1
                continue
            self.inbox.append((now + self.delay, data, addr))

    def due_messages(self, now: float) -> Iterator[Any]:
        """The messages whose (delayed) datagrams are due, parsed; bad frames are counted."""
        while self.inbox and self.inbox[0][0] <= now:
            _, data, addr = self.inbox.popleft()
            if self.follow_sender:
                self.peer = addr
            try:
                msgs = self.mav.parse_buffer(data) or []
            except Exception:  # noqa: BLE001 - a malformed datagram must never stop the vehicle
                self.malformed += 1
                self.mav.buf, self.mav.buf_index = bytearray(), 0
                continue
            for msg in msgs:
                if msg.get_type() == "BAD_DATA":
                    self.malformed += 1
                    continue
                self.received += 1
                yield msg

    # ------------------------------------------------------------------ sending
    def send(self, msg: Any) -> None:
        self.mav.send(msg)

    def queue_out(self, buf: bytes) -> None:
        if self.drop:
            self.dropped += 1
            return
        self.outbox.append((self.now + self.delay, buf))
        if self.delay == 0.0:
            self.flush(self.now)

    def flush(self, now: float) -> None:
        while self.outbox and self.outbox[0][0] <= now:
            _, buf = self.outbox.popleft()
            if self.peer is None:
                continue
            try:
                self.sock.sendto(buf, self.peer)
                self.sent += 1
            except OSError:
                pass

    def ack(self, msg: Any, command: int, result: int) -> None:
        self.send(self.mav.command_ack_encode(command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    # ------------------------------------------------------------------ misc
    @property
    def local_port(self) -> int:
        return int(self.sock.getsockname()[1])

    @property
    def address(self) -> str:
        if self.udpin:
            host, port = self.sock.getsockname()[:2]
            return f"listening on {host}:{port} (udpin), replying to the last sender"
        host, port = self.peer if self.peer is not None else ("?", 0)
        follow = ", replying to the last sender" if self.follow_sender else ""
        return f"sending to {host}:{port} from port {self.local_port} (udpout){follow}"

    @property
    def stats(self) -> LinkStats:
        return LinkStats(self.received, self.sent, self.malformed, self.dropped, self.ignored)

    def close(self) -> None:
        self.sock.close()
