"""The pad's sender: every processed frame's persons, and the pad status, over a (signed) link.

Used unchanged by the real ground pipeline and by the simulated pad. It keeps within a byte budget
(a token bucket over the link's bytes per second): when the persons messages would exceed it, it
skips frames (the next frame carries the newest state anyway), sets LINK_SATURATED in the status
and reports the rate it actually sends at. Imports no torch and no OpenCV.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass

from panodock.dialect import mavlink
from panodock.link import MavLink
from panodock.persons_codec import PadPerson, PersonsFrame, encode_frame
from panodock.timesync import timesync_answer

_SIGNATURE = 13
_BURST_S = 0.25  # both caps let this much through back to back (a backlog after a stall)
_MIN_FRAME_BURST = 5.0  # at least the pipeline's result hand-off (4) plus the frame in hand


@dataclass(frozen=True)
class PadHealth:
    health: int = mavlink.PANODOCK_PAD_HEALTH_HEALTHY
    faults: int = 0
    detector_rate_hz: float = 0.0
    latency_ms: int = 0


@dataclass(frozen=True)
class PadCalibration:
    cx: float = 320.0
    cy: float = 320.0
    radius: float = 320.0
    yaw_offset_deg: float = 0.0
    crc: int = 0
    range_m: float = 6.0
    lat_e7: int = 2**31 - 1
    lon_e7: int = 2**31 - 1


class PadBroadcaster:
    def __init__(self, link: MavLink, *, pad_id: int, budget_bytes_per_s: float,
                 max_rate_hz: float = 30.0, calibration: PadCalibration | None = None) -> None:
        self.link = link
        self.pad_id = pad_id
        self.budget = budget_bytes_per_s
        self.max_rate_hz = max_rate_hz
        self.calibration = calibration or PadCalibration()
        self._tokens = budget_bytes_per_s * _BURST_S
        self._bucket_size = budget_bytes_per_s * _BURST_S
        self._last_refill: float | None = None
        self._frame_tokens = self._frame_burst()
        self._sent_times: deque[float] = deque(maxlen=64)
        self._seq = 0
        self._lock = threading.Lock()
        self._sizer = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.frames_sent = 0
        self.frames_skipped = 0
        self.saturated = False

    def _frame_burst(self) -> float:
        return max(_MIN_FRAME_BURST, self.max_rate_hz * _BURST_S)

    def _frame_bytes(self, messages) -> int:
        """Bytes these messages take on the wire (packed unsigned here, plus the signature)."""
        signed = self.link.signing is not None and self.link.signing.sign_outgoing
        return sum(len(m.pack(self._sizer)) + (_SIGNATURE if signed else 0) for m in messages)

    def publish(self, persons: tuple[PadPerson, ...], *, now: float, capture_time: float,
                time_boot_ms: int) -> bool:
        """Send one processed frame (``now`` and ``capture_time`` on the pad's clock); False if skipped."""
        with self._lock:
            if self._last_refill is not None:
                dt = max(0.0, now - self._last_refill)
                self._tokens = min(self._bucket_size, self._tokens + dt * self.budget)
                self._frame_tokens = min(self._frame_burst(), self._frame_tokens + dt * self.max_rate_hz)
            self._last_refill = now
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
            self._frame_tokens -= 1.0
            self._seq = (self._seq + 1) & 0xFFFF
            self._sent_times.append(now)
            self.frames_sent += 1
        for m in messages:
            self.link.send(m)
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
        faults = health.faults | (mavlink.PANODOCK_PAD_FAULT_LINK_SATURATED if self.saturated else 0)
        self.saturated = False
        self.link.send(mavlink.MAVLink_panodock_pad_status_message(
            time_boot_ms=time_boot_ms & 0xFFFFFFFF, calibration_crc=cal.crc & 0xFFFFFFFF,
            lat=cal.lat_e7, lon=cal.lon_e7, faults=faults & 0xFFFF,
            detector_rate_chz=min(int(health.detector_rate_hz * 100), 0xFFFF),
            latency_ms=min(max(int(health.latency_ms), 0), 0xFFFF),
            fisheye_cx=int(round(cal.cx)), fisheye_cy=int(round(cal.cy)), fisheye_radius=int(round(cal.radius)),
            yaw_offset_cdeg=int(round(cal.yaw_offset_deg * 100)), range_dm=int(round(cal.range_m * 10)),
            pad_id=self.pad_id, health=health.health,
            persons_rate_hz=min(int(round(self.sent_rate_hz(now))), 255)))

