"""MAVLink connections from URLs, with signing, counters for what was dropped, and heartbeats.

URLs: ``udpin:HOST:PORT`` (listen; reply to the last sender), ``udpout:HOST:PORT`` (send to),
``tcp:HOST:PORT`` (connect), ``tcpin:HOST:PORT`` (listen), serial ``/dev/ttyX:BAUD`` or
``serial:/dev/ttyX:BAUD``. Everything speaks MAVLink 2 with the PanoDock dialect.

Input is never trusted: malformed bytes, wrong CRCs, unknown message ids and frames failing the
signature check are dropped and counted in :class:`LinkStats`; nothing raises on bad input.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from panodock.clock import Clock, PeriodicTask
from panodock.dialect import mavlink, mavutil
from panodock.signing import SigningConfig

_EPOCH_2015 = 1420070400.0


class LinkError(RuntimeError):
    """A link could not be opened (bad URL, port in use, device missing)."""


@dataclass
class LinkStats:
    received: int = 0
    sent: int = 0
    malformed: int = 0  # bad prefix, bad length, undecodable payload
    bad_crc: int = 0
    bad_signature: int = 0  # signed with another key, replayed or too old
    unsigned_rejected: int = 0
    unknown_id: int = 0

    @property
    def dropped(self) -> int:
        return self.malformed + self.bad_crc + self.bad_signature + self.unsigned_rejected + self.unknown_id

    def as_dict(self) -> dict[str, int]:
        return {**self.__dict__, "dropped": self.dropped}


def _serial_parts(url: str) -> tuple[str, int] | None:
    path = url[len("serial:"):] if url.startswith("serial:") else url
    if not (path.startswith("/dev/") or path.upper().startswith("COM")):
        return None
    device, sep, baud = path.rpartition(":")
    if not sep:
        device, sep, baud = path.rpartition(",")
    if not sep or not baud.isdigit():
        raise LinkError(f"serial URL {url!r} needs a baud rate, e.g. /dev/ttyUSB0:57600")
    return device, int(baud)


def _open(url: str, source_system: int, source_component: int):
    serial = _serial_parts(url)
    try:
        if serial is not None:
            device, baud = serial
            return mavutil.mavlink_connection(device, baud=baud, source_system=source_system,
                                              source_component=source_component)
        if not url.startswith(("udpin:", "udpout:", "tcp:", "tcpin:")):
            raise LinkError(f"unsupported MAVLink URL {url!r} (use udpin:, udpout:, tcp:, tcpin: or /dev/...:baud)")
        return mavutil.mavlink_connection(url, source_system=source_system,
                                          source_component=source_component, retries=0,
                                          autoreconnect=False)
    except LinkError:
        raise
    except Exception as exc:  # pymavlink raises OSError, SerialException, ValueError...
        raise LinkError(f"cannot open {url}: {exc}") from exc


def _guard_stream_timestamps(mav: mavlink.MAVLink) -> None:
    """Let only frames whose signature checks move a stream's signing timestamp.

    pymavlink stores a frame's timestamp before it checks the signature (and the signature block
    is not covered by the CRC), so one forged or corrupted frame with a far-future timestamp made
    every later genuine frame of that stream "old": a denial of service needing no key.
    """
    check = mav.check_signature

    def checked(msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        stamps = mav.signing.stream_timestamps
        stream = (msgbuf[-13], src_system, src_component)  # link id, sysid, compid
        before = stamps.get(stream)
        ok = check(msgbuf, src_system, src_component)
        if not ok:
            if before is None:
                stamps.pop(stream, None)
            else:
                stamps[stream] = before
        return ok

    mav.check_signature = checked


class MavLink:
    """One MAVLink 2 connection speaking the PanoDock dialect.

    ``poll()`` returns the good messages that arrived since the last call, never blocking;
    ``send()`` packs and sends one message, signed when the link signs.
    """

    def __init__(self, url: str, *, source_system: int, source_component: int,
                 signing: SigningConfig | None = None) -> None:
        if not (1 <= source_system <= 255 and 0 <= source_component <= 255):
            raise ValueError(f"bad MAVLink ids sysid={source_system} compid={source_component}")
        self.url = url
        self.stats = LinkStats()
        self._lock = threading.Lock()
        self._conn = _open(url, source_system, source_component)
        self._conn.mav.robust_parsing = True
        self.signing = signing
        if signing is not None:
            allowed = signing.allow_unsigned_ids
            self._conn.setup_signing(signing.key, sign_outgoing=signing.sign_outgoing,
                                     allow_unsigned_callback=lambda _mav, msg_id: msg_id in allowed,
                                     link_id=signing.link_id)
            _guard_stream_timestamps(self._conn.mav)
        self._seen_badsig = 0
        self._closed = False

    @property
    def mav(self) -> mavlink.MAVLink:
        return self._conn.mav

    @property
    def source_system(self) -> int:
        return self._conn.mav.srcSystem

    @property
    def source_component(self) -> int:
        return self._conn.mav.srcComponent

    def send(self, msg) -> None:
        """Send one message (a ``MAVLink_*_message``); a send error is counted, not raised."""
        with self._lock:
            if self._closed:
                return
            sig = self._conn.mav.signing
            if sig.sign_outgoing:  # signing timestamps follow wall time, not a counter
                sig.timestamp = max(sig.timestamp, int((time.time() - _EPOCH_2015) * 100_000))
            try:
                self._conn.mav.send(msg)
                self.stats.sent += 1
            except OSError:
                pass  # nobody listening yet (udpin before the first packet), network down

    def poll(self, max_messages: int = 2000) -> list:
        """Good messages received since the last call (bad ones counted and dropped)."""
        out = []
        with self._lock:
            if self._closed:
                return out
            errors = 0
            while len(out) < max_messages and errors < 8:
                try:
                    batch = self._next_messages()
                except (OSError, mavlink.MAVError, ValueError, IndexError):
                    self.stats.malformed += 1
                    errors += 1
                    continue
                if batch is None:
                    break
                out.extend(self._classify(batch))
        return out

    def _next_messages(self) -> list | None:
        """The messages of the next input: one whole UDP datagram, or one message of a stream link."""
        conn = self._conn
        if not isinstance(conn, mavutil.mavudp):
            msg = conn.recv_msg()
            return None if msg is None else [msg]
        data = conn.recv()
        if not data:
            return None
        mav = conn.mav
        if mav.buf_len() > 0:  # a frame cut short at the end of the last datagram: never completed by this one
            self.stats.malformed += 1
        mav.buf, mav.buf_index, mav.expected_length = bytearray(), 0, mavlink.HEADER_LEN_V1 + 2
        msgs = mav.parse_buffer(data) or []
        for msg in msgs:
            conn.post_message(msg)
        return msgs

    def _classify(self, batch: list) -> list:
        """Good messages of ``batch``; the bad ones are counted."""
        out = []
        for msg in batch:
            kind = msg.get_type()
            if kind == "BAD_DATA":
                self._count_bad(str(getattr(msg, "reason", "")))
            elif kind.startswith("UNKNOWN"):
                self.stats.unknown_id += 1
            else:
                self.stats.received += 1
                self._seen_badsig = self._conn.mav.signing.badsig_count
                out.append(msg)
        return out

    def _count_bad(self, reason: str) -> None:
        if "signature" in reason:
            # pymavlink counts badly signed frames in badsig_count; otherwise the frame was unsigned
            badsig = self._conn.mav.signing.badsig_count
            if badsig > self._seen_badsig:
                self._seen_badsig = badsig
                self.stats.bad_signature += 1
            else:
                self.stats.unsigned_rejected += 1
        elif "CRC" in reason:
            self.stats.bad_crc += 1
        else:
            self.stats.malformed += 1

    def close(self) -> None:
        with self._lock:
            if not self._closed:
                self._closed = True
                try:
                    self._conn.close()
                except OSError:
                    pass

    def __enter__(self) -> MavLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def heartbeat_sender(link: MavLink, *, mav_type: int, autopilot: int = mavlink.MAV_AUTOPILOT_INVALID,
                     clock: Clock | None = None, period_s: float = 1.0,
                     status: Callable[[], int] | None = None) -> PeriodicTask:
    """A started 1 Hz HEARTBEAT sender for ``link`` (``status`` gives MAV_STATE, default ACTIVE)."""

    def send() -> None:
        state = status() if status else mavlink.MAV_STATE_ACTIVE
        link.send(mavlink.MAVLink_heartbeat_message(mav_type, autopilot, 0, 0, state, 3))

    return PeriodicTask(send, period_s, clock=clock, name=f"heartbeat-{link.url}").start()
