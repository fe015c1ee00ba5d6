"""The pad feed: the ground unit's persons, status and drone fixes, judged fresh, signed and healthy.

Runs on its own link (PX4 drops custom dialects, so the pad's messages come over a second radio or
Wi-Fi, not through PX4). Only complete frames count; pad-frame positions are converted to the
vehicle's local NED with the pad position. The feed is *unknown* (never "clear") when no frame has
arrived, the newest is older than the feed timeout, the pad's status is missing or not healthy, or
the pad id does not match. Unsigned or badly signed frames never get this far (the link drops and
counts them).

A frame's age is the time since it arrived, plus its age on the pad when sent (capture to
publish), plus its time on the radio. The last is measured with the pad's clock: the feed sends
TIMESYNC to the pad once a second (``panodock.timesync``); until the pad has answered, the radio's
part is taken as zero (a pad that never answers is judged as before).

The pad's drone fixes (PANODOCK_DRONE_FIX) come the same way, through the same pad-id and system
checks; each is decoded (a malformed one is counted and dropped), its capture time mapped to this
clock through TIMESYNC, and kept for :meth:`PadFeed.take_drone_fixes` (the newest few; the filter
of :mod:`air.pad_fix` uses them).
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass

from air.mission_types import FeedSnapshot, Person
from air.pad_fix import ReceivedFix
from panodock.clock import Clock, PeriodicTask, RealClock
from panodock.dialect import mavlink
from panodock.drone_fix_codec import decode_fix
from panodock.link import MavLink
from panodock.persons_codec import FrameAssembler, PersonsFrame
from panodock.timesync import PadClock

TIMESYNC_PERIOD_S = 1.0

STATUS_TIMEOUT_S = 3.0
DRONE_FIXES_KEPT = 32


@dataclass(frozen=True)
class PadStatus:
    received_at: float
    health: int
    faults: int
    rate_hz: float
    latency_ms: int


def judge_feed(now: float, frame: PersonsFrame | None, frame_received_at: float | None,
               status: PadStatus | None, *, feed_timeout_s: float, transit_s: float = 0.0,
               pad_position: tuple[float, float, float] | None) -> FeedSnapshot:
    """Pure: what the air unit may conclude from the newest frame and status it has."""
    if frame is None or frame_received_at is None:
        return FeedSnapshot(False, "no pad data yet")
    age = max(0.0, now - frame_received_at) + frame.latency_ms / 1000.0 + transit_s
    if age > feed_timeout_s:
        radio = f", {transit_s:.2f} s of it on the radio" if transit_s >= 0.005 else ""
        return FeedSnapshot(False, f"stale ({age:.2f} s old{radio})", age_s=age, frame_seq=frame.frame_seq)
    if status is None or now - status.received_at > STATUS_TIMEOUT_S:
        return FeedSnapshot(False, "no pad status", age_s=age, frame_seq=frame.frame_seq)
    if status.health != mavlink.PANODOCK_PAD_HEALTH_HEALTHY:
        return FeedSnapshot(False, f"pad unhealthy: {describe_faults(status.faults, status.health)}",
                            age_s=age, frame_seq=frame.frame_seq)
    if pad_position is None:
        return FeedSnapshot(False, "pad position not known yet", age_s=age, frame_seq=frame.frame_seq)
    persons = tuple(Person(p.north + pad_position[0], p.east + pad_position[1], p.track_id, p.confidence)
                    for p in frame.persons)
    return FeedSnapshot(True, "fresh", persons, age_s=age, frame_seq=frame.frame_seq)


def describe_faults(faults: int, health: int) -> str:
    names = [name[len("PANODOCK_PAD_FAULT_"):].lower().replace("_", " ")
             for value, name in sorted(_FAULT_NAMES.items()) if faults & value]
    if names:
        return ", ".join(names)
    return {0: "health unknown", 2: "degraded", 3: "unhealthy"}.get(health, f"health {health}")


_FAULT_NAMES = {value: entry.name for value, entry in mavlink.enums["PANODOCK_PAD_FAULT"].items()
                if not entry.name.endswith("ENUM_END")}


class PadFeed:
    """Receives the pad's messages on ``link`` in its own thread; :meth:`snapshot` judges them."""

    def __init__(self, link: MavLink, *, feed_timeout_s: float, pad_id: int = 0, pad_sysid: int = 200,
                 clock: Clock | None = None, poll_period_s: float = 0.005) -> None:
        self.link = link
        self.clock = clock or RealClock()
        self.pad_id = pad_id
        self.pad_sysid = pad_sysid  # 0 = any sender
        self.feed_timeout_s = feed_timeout_s
        self.pad_position: tuple[float, float, float] | None = None
        self.assembler = FrameAssembler(timeout_s=min(0.5, feed_timeout_s))
        self.frames_received = 0
        self.foreign_pad = 0
        self.foreign_system = 0
        self.fixes_received = 0
        self.fixes_malformed = 0
        self.fixes_foreign = 0  # fixes among foreign_pad / foreign_system
        self._fixes: deque[ReceivedFix] = deque(maxlen=DRONE_FIXES_KEPT)
        self._frame: PersonsFrame | None = None
        self._frame_at: float | None = None
        self._frame_transit_s = 0.0
        self._status: PadStatus | None = None
        self.pad_clock = PadClock()
        self._next_timesync: float | None = None
        self._lock = threading.Lock()
        self._poller = PeriodicTask(self._poll_once, poll_period_s, clock=self.clock, name="pad-feed")

    def start(self) -> PadFeed:
        self._poller.start()
        return self

    def stop(self) -> None:
        self._poller.stop()

    def snapshot(self, now: float | None = None) -> FeedSnapshot:
        now = self.clock.now() if now is None else now
        with self._lock:
            return judge_feed(now, self._frame, self._frame_at, self._status, feed_timeout_s=self.feed_timeout_s,
                              transit_s=self._frame_transit_s, pad_position=self.pad_position)

    def handle(self, msg, now: float) -> None:
        kind = msg.get_type()
        if kind == "TIMESYNC":
            if msg.tc1 != 0 and (not self.pad_sysid or msg.get_srcSystem() == self.pad_sysid):
                with self._lock:
                    self.pad_clock.answer(msg.ts1, msg.tc1, now)
            return
        if kind not in ("PANODOCK_PERSONS", "PANODOCK_PAD_STATUS", "PANODOCK_DRONE_FIX"):
            return
        if self.pad_id and msg.pad_id != self.pad_id:
            self.foreign_pad += 1
            self.fixes_foreign += kind == "PANODOCK_DRONE_FIX"
            return
        if self.pad_sysid and msg.get_srcSystem() != self.pad_sysid:
            self.foreign_system += 1  # signed with the key, but not by our pad's system
            self.fixes_foreign += kind == "PANODOCK_DRONE_FIX"
            return
        if kind == "PANODOCK_DRONE_FIX":
            self._add_fix(msg, now)
            return
        if kind == "PANODOCK_PAD_STATUS":
            status = PadStatus(now, msg.health, msg.faults, msg.detector_rate_chz / 100.0, msg.latency_ms)
            with self._lock:
                self._status = status
            return
        frame = self.assembler.add(msg, now)
        if frame is None:
            return
        with self._lock:
            if self._frame is not None and _seq_older(frame.frame_seq, self._frame.frame_seq) \
                    and now - (self._frame_at or now) < self.feed_timeout_s:
                return  # reordered: an older frame than the one we have
            self._frame, self._frame_at = frame, now
            self._frame_transit_s = self.pad_clock.transit_s(frame.time_boot_ms / 1000.0, now) or 0.0
            self.frames_received += 1

    def _add_fix(self, msg, now: float) -> None:
        try:
            fix = decode_fix(msg)
        except ValueError:
            self.fixes_malformed += 1
            return
        with self._lock:
            offset = self.pad_clock.offset_s
            capture = None if offset is None else fix.time_boot_ms / 1000.0 - offset
            self._fixes.append(ReceivedFix(fix, now, capture))
            self.fixes_received += 1

    def take_drone_fixes(self) -> list[ReceivedFix]:
        """The drone fixes received since the last call, oldest first (at most the newest 32)."""
        with self._lock:
            fixes = list(self._fixes)
            self._fixes.clear()
        return fixes

    def ask_pad_time(self, now: float) -> None:
        """Send a TIMESYNC request to the pad (``now`` on this feed's clock)."""
        ts1 = PadClock.request_ts1(now)
        with self._lock:
            self.pad_clock.sent(ts1)
        self.link.send(mavlink.MAVLink_timesync_message(0, ts1))

    def _poll_once(self) -> None:
        now = self.clock.now()
        if self._next_timesync is None or now >= self._next_timesync:
            self._next_timesync = now + TIMESYNC_PERIOD_S
            self.ask_pad_time(now)
        messages = self.link.poll()
        received = self.clock.now()
        for msg in messages:
            self.handle(msg, received)


def _seq_older(a: int, b: int) -> bool:
    """True if 16-bit sequence ``a`` comes before ``b`` (wrap-aware)."""
    return a != b and ((b - a) & 0xFFFF) < 0x8000
