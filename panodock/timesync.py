"""The pad's clock as seen from the air unit, over MAVLink TIMESYNC (pure; no I/O).

A frame's age on the drone is its age on the pad (capture to publish, ``latency_ms``) plus the time
it spent on the radio. The radio's part is only knowable with the pad's clock: the air unit asks
TIMESYNC (``tc1 = 0``, ``ts1`` = its own time), the pad answers with its time since boot in ``tc1``
and the request's ``ts1``, and the round trip bounds the offset between the clocks.

Offset theta = pad clock - air clock. One exchange sent at a1 and answered at a2 (air clock) with
pad time p gives theta in [p - a2, p - a1]: the midpoint p - (a1 + a2) / 2 is off by at most half the
round trip. The estimator keeps the exchange with the shortest round trip over the last
``window_s`` seconds (queueing only lengthens a trip), and starts over when an answer's offset
disagrees with the estimate by more than both round trips allow (the pad restarted: its clock
began again from zero).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

NS = 1_000_000_000


@dataclass(frozen=True)
class SyncSample:
    at: float  # air clock, s, when the answer came
    rtt_s: float
    offset_s: float  # pad - air, s (midpoint estimate)


class PadClock:
    """Offset of the pad's clock from ours, estimated from TIMESYNC exchanges."""

    def __init__(self, *, window_s: float = 30.0, max_rtt_s: float = 2.0, tolerance_s: float = 0.05) -> None:
        self.window_s = window_s
        self.max_rtt_s = max_rtt_s  # longer exchanges say nothing useful and are ignored
        self.tolerance_s = tolerance_s  # slack for drift and the pad's time to answer
        self._outstanding: deque[int] = deque(maxlen=8)
        self._samples: deque[SyncSample] = deque()
        self.restarts = 0
        self.ignored = 0

    @staticmethod
    def request_ts1(now: float) -> int:
        """The ``ts1`` of a request sent at ``now`` (air clock, s); never 0."""
        return max(1, int(round(now * NS)))

    def sent(self, ts1: int) -> None:
        self._outstanding.append(ts1)

    def answer(self, ts1: int, tc1: int, now: float) -> bool:
        """One answer (the pad's ``tc1`` in ns for our ``ts1``) received at ``now``; False if unusable."""
        if ts1 not in self._outstanding or tc1 <= 0:
            self.ignored += 1  # not ours, a duplicate, or a pad that does not know its time
            return False
        self._outstanding.remove(ts1)
        sent_at = ts1 / NS
        rtt = now - sent_at
        if rtt < 0 or rtt > self.max_rtt_s:
            self.ignored += 1
            return False
        sample = SyncSample(now, rtt, tc1 / NS - (sent_at + now) / 2)
        best = self.best
        if best is not None and abs(sample.offset_s - best.offset_s) > (sample.rtt_s + best.rtt_s) / 2 + self.tolerance_s:
            self._samples.clear()
            self.restarts += 1
        self._samples.append(sample)
        while self._samples and now - self._samples[0].at > self.window_s:
            self._samples.popleft()
        return True

    @property
    def best(self) -> SyncSample | None:
        return min(self._samples, key=lambda s: s.rtt_s, default=None)

    @property
    def offset_s(self) -> float | None:
        best = self.best
        return None if best is None else best.offset_s

    def transit_s(self, pad_time_s: float, received_at: float) -> float | None:
        """How long a message stamped ``pad_time_s`` on the pad took to arrive at ``received_at``
        (air clock); None without an estimate. Never negative (clock error can make it look so)."""
        offset = self.offset_s
        if offset is None:
            return None
        return max(0.0, received_at - (pad_time_s - offset))


def timesync_answer(tc1: int, ts1: int, pad_time_s: float) -> tuple[int, int] | None:
    """The pad's side: (tc1, ts1) of the answer to a request, or None if it is not a request."""
    if tc1 != 0 or ts1 <= 0:
        return None
    return max(1, int(round(pad_time_s * NS))), ts1
