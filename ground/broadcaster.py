"""The pad's sender: every processed frame's persons, and the pad status, over a (signed) link.

Used unchanged by the real ground pipeline and by the simulated pad. It keeps within a byte budget
(a token bucket over the link's bytes per second): when the persons messages would exceed it, it
skips frames (the next frame carries the newest state anyway), sets LINK_SATURATED in the status
and reports the rate it actually sends at. The status carries the calibration in use (its circle,
yaw and CRC). :meth:`PadBroadcaster.apply` takes new ``PDG_*`` values while running. Imports no
torch and no OpenCV.

Drone fixes (:meth:`PadBroadcaster.publish_fix`) have their own rate cap and share the byte budget
with the persons, which come first: a fix goes out only if the bucket keeps enough for the next
persons frame (the cost of the last one) after it; otherwise it is skipped and counted.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

from ground.calibration import Calibration
from panodock.dialect import mavlink
from panodock.drone_fix_codec import DroneFix, encode_fix
from panodock.link import MavLink
from panodock.persons_codec import PadPerson, PersonsFrame, encode_frame
from panodock.timesync import timesync_answer

if TYPE_CHECKING:
    from ground.pipeline.settings import PipelineSettings

_SIGNATURE = 13
_BURST_S = 0.25  # both caps let this much through back to back (a backlog after a stall)
_MIN_FRAME_BURST = 5.0  # at least the pipeline's result hand-off (4) plus the frame in hand
_UNKNOWN_E7 = 2**31 - 1  # the pad's latitude / longitude when not known
# What the status says of the circle and the yaw while no calibration is known (with CRC 0).
_NO_CALIBRATION = (320.0, 320.0, 320.0, 0.0)


@dataclass(frozen=True)
class PadHealth:
    health: int = mavlink.PANODOCK_PAD_HEALTH_HEALTHY
    faults: int = 0
    detector_rate_hz: float = 0.0
    latency_ms: int = 0


class PadBroadcaster:
    def __init__(self, link: MavLink, *, pad_id: int, budget_bytes_per_s: float,
                 max_rate_hz: float = 30.0, calibration: Calibration | None = None, range_m: float = 6.0,
                 lat_e7: int = _UNKNOWN_E7, lon_e7: int = _UNKNOWN_E7) -> None:
        self.link = link
        self.pad_id = pad_id
        self.max_rate_hz = max_rate_hz
        self.calibration = calibration
        self.range_m = range_m
        self.lat_e7, self.lon_e7 = lat_e7, lon_e7
        self._tokens = math.inf
        self._set_budget(budget_bytes_per_s)  # a full bucket
        self._last_refill: float | None = None
        self._frame_tokens = self._frame_burst()
        self._sent_times: deque[float] = deque(maxlen=64)
        self._seq = 0
        self._lock = threading.Lock()
        self._sizer = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.frames_sent = 0
        self.bytes_sent = 0  # persons messages on the wire (signature included), what the budget counts
        self.frames_skipped = 0
        self.saturated = False
        self.fix_rate_hz = max_rate_hz
        self._fix_tokens = 1.0
        self._fix_refill: float | None = None
        self._persons_cost = 0
        self.fixes_sent = 0
        self.fix_bytes_sent = 0  # drone fixes on the wire: they share the budget, after the persons
        self.fixes_skipped = 0

    @property
    def budget(self) -> float:
        """The byte budget (bytes per second), the bucket's refill rate."""
        return self._budget

    @property
    def bucket_size(self) -> float:
        """The most bytes the bucket holds: what may go out back to back after a quiet spell."""
        return self._bucket_size

    def _set_budget(self, budget_bytes_per_s: float) -> None:
        self._budget = budget_bytes_per_s
        self._bucket_size = budget_bytes_per_s * _BURST_S
        self._tokens = min(self._tokens, self._bucket_size)

    def apply(self, settings: PipelineSettings, *, calibration: Calibration | None = None) -> None:
        """Take the ``PDG_*`` values the sender uses (pad id, rate cap, byte budget, range) and, when
        given, the calibration now in use. The bucket is sized from the new budget as at construction."""
        with self._lock:
            self.pad_id = settings.pad_id
            self.max_rate_hz = settings.pub_rate_hz
            self._set_budget(settings.link_budget)
            self.range_m = settings.range_m
            self.fix_rate_hz = settings.fix_rate_hz
            if calibration is not None:
                self.calibration = calibration

    def _frame_burst(self) -> float:
        return max(_MIN_FRAME_BURST, self.max_rate_hz * _BURST_S)

    def _frame_bytes(self, messages) -> int:
        """Bytes these messages take on the wire (packed unsigned here, plus the signature)."""
        signed = self.link.signing is not None and self.link.signing.sign_outgoing
        return sum(len(m.pack(self._sizer)) + (_SIGNATURE if signed else 0) for m in messages)

    def _refill(self, now: float) -> None:
        if self._last_refill is not None:
            dt = max(0.0, now - self._last_refill)
            self._tokens = min(self._bucket_size, self._tokens + dt * self._budget)
            self._frame_tokens = min(self._frame_burst(), self._frame_tokens + dt * self.max_rate_hz)
        self._last_refill = now

    def publish(self, persons: tuple[PadPerson, ...], *, now: float, capture_time: float,
                time_boot_ms: int) -> bool:
        """Send one processed frame (``now`` and ``capture_time`` on the pad's clock); False if skipped."""
        with self._lock:
            self._refill(now)
            if self._frame_tokens < 1.0:  # over max_rate_hz on average (jitter alone never skips)
                self.frames_skipped += 1
                return False
            frame = PersonsFrame(self.pad_id, self._seq, time_boot_ms,
                                 int(max(0.0, now - capture_time) * 1000), persons)
            messages = encode_frame(frame)
            cost = self._frame_bytes(messages)
            if cost > self._tokens:
                self.frames_skipped += 1
                self.saturated = True
                return False
            self._tokens -= cost
            self._persons_cost = cost
            self.bytes_sent += cost
            self._frame_tokens -= 1.0
            self._seq = (self._seq + 1) & 0xFFFF
            self._sent_times.append(now)
            self.frames_sent += 1
        for m in messages:
            self.link.send(m)
        return True

    def publish_fix(self, fix: DroneFix, *, now: float, capture_time: float) -> bool:
        """Send one drone fix (``now`` and ``capture_time`` on the pad's clock); False if skipped
        (over the fix rate, or the persons' share of the budget would suffer)."""
        with self._lock:
            self._refill(now)
            if self._fix_refill is not None:
                dt = max(0.0, now - self._fix_refill)
                self._fix_tokens = min(max(1.0, self.fix_rate_hz * _BURST_S), self._fix_tokens + dt * self.fix_rate_hz)
            self._fix_refill = now
            msg = encode_fix(fix)
            msg.latency_ms = min(max(int(round((now - capture_time) * 1000)), 0), 0xFFFF)
            cost = self._frame_bytes([msg])
            if self._fix_tokens < 1.0 or self._tokens - cost < self._persons_cost:
                self.fixes_skipped += 1
                return False
            self._fix_tokens -= 1.0
            self._tokens -= cost
            self.fix_bytes_sent += cost
            self.fixes_sent += 1
        self.link.send(msg)
        return True

    def answer_timesync(self, msg, *, pad_time_s: float) -> bool:
        """Answer a TIMESYNC request with the pad's time since boot (the clock of ``time_boot_ms``),
        so that the drone can tell how long frames spend on the radio; False if it was not a request."""
        answer = timesync_answer(msg.tc1, msg.ts1, pad_time_s)
        if answer is None:
            return False
        self.link.send(mavlink.MAVLink_timesync_message(*answer))
        return True

    def sent_rate_hz(self, now: float) -> float:
        recent = [t for t in self._sent_times if now - t < 1.0]  # the last second, half-open
        return float(len(recent))

    def send_status(self, health: PadHealth, *, now: float, time_boot_ms: int) -> None:
        cal = self.calibration
        if cal is None:
            (cx, cy, radius, yaw_deg), crc = _NO_CALIBRATION, 0
        else:
            cam = cal.camera
            (cx, cy, radius, yaw_deg), crc = (cam.cx, cam.cy, cam.radius, math.degrees(cam.yaw_rad)), cal.crc
        faults = health.faults | (mavlink.PANODOCK_PAD_FAULT_LINK_SATURATED if self.saturated else 0)
        self.saturated = False
        self.link.send(mavlink.MAVLink_panodock_pad_status_message(
            time_boot_ms=time_boot_ms & 0xFFFFFFFF, calibration_crc=crc & 0xFFFFFFFF,
            lat=self.lat_e7, lon=self.lon_e7, faults=faults & 0xFFFF,
            detector_rate_chz=min(int(health.detector_rate_hz * 100), 0xFFFF),
            latency_ms=min(max(int(health.latency_ms), 0), 0xFFFF),
            fisheye_cx=int(round(cx)), fisheye_cy=int(round(cy)), fisheye_radius=int(round(radius)),
            yaw_offset_cdeg=int(round(yaw_deg * 100)), range_dm=int(round(self.range_m * 10)),
            pad_id=self.pad_id, health=health.health,
            persons_rate_hz=min(int(round(self.sent_rate_hz(now))), 255)))
