"""Clocks that every loop in PanoDock reads time from and sleeps on.

``RealClock`` is wall time (monotonic). ``LockstepClock`` is simulated time shared by the threads
of one process: simulated time advances only when every registered participant is asleep, jumping
straight to the earliest wake-up, so a closed loop runs as fast as the CPU allows and gives the same
answers as in real time. A participant must never block on anything but the clock (poll sockets,
then sleep on the clock).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable
from typing import Protocol


class Clock(Protocol):
    def now(self) -> float:
        """Seconds since an arbitrary origin."""

    def sleep_until(self, t: float) -> None:
        """Return once ``now() >= t``."""

    def sleep(self, dt: float) -> None:
        """Return once ``dt`` seconds have passed."""


class RealClock:
    """Monotonic wall-clock time."""

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, t: float) -> None:
        remaining = t - time.monotonic()
        if remaining > 0:
            time.sleep(remaining)

    def sleep(self, dt: float) -> None:
        if dt > 0:
            time.sleep(dt)

    def register(self) -> None:  # same surface as LockstepClock
        return None

    def unregister(self) -> None:
        return None


class LockstepClock:
    """Simulated time that advances when all registered threads are asleep.

    Threads call :meth:`register` before their loop and :meth:`unregister` when they leave it.
    A thread that is not registered may read :meth:`now` but must not sleep on the clock.
    ``max_time`` bounds a run: sleeping past it raises :class:`SimulationTimeout`.
    """

    def __init__(self, start: float = 0.0, *, max_time: float | None = None) -> None:
        self._now = float(start)
        self._cond = threading.Condition()
        self._participants: set[int] = set()
        self._wake_at: dict[int, float] = {}
        self._max_time = max_time
        self._stopped = False

    def now(self) -> float:
        return self._now

    def register(self) -> None:
        with self._cond:
            self._participants.add(threading.get_ident())

    def unregister(self) -> None:
        with self._cond:
            ident = threading.get_ident()
            self._participants.discard(ident)
            self._wake_at.pop(ident, None)
            self._advance_if_all_asleep()

    def stop(self) -> None:
        """Release every sleeper (they return at once) so that their threads can exit."""
        with self._cond:
            self._stopped = True
            self._cond.notify_all()

    @property
    def stopped(self) -> bool:
        return self._stopped

    def sleep(self, dt: float) -> None:
        self.sleep_until(self._now + max(dt, 0.0))

    def sleep_until(self, t: float) -> None:
        ident = threading.get_ident()
        with self._cond:
            if ident not in self._participants:
                raise RuntimeError("thread sleeps on a LockstepClock without register()")
            if self._stopped or t <= self._now:
                return
            self._wake_at[ident] = t
            self._advance_if_all_asleep()
            while not self._stopped and self._now < t:
                self._cond.wait(timeout=1.0)
            self._wake_at.pop(ident, None)

    def _advance_if_all_asleep(self) -> None:
        if not self._participants or len(self._wake_at) < len(self._participants):
            return
        if not self._participants.issubset(self._wake_at):
            return
        earliest = min(self._wake_at[i] for i in self._participants)
        if earliest > self._now:
            if self._max_time is not None and earliest > self._max_time:
                self._stopped = True
            else:
                self._now = earliest
        self._cond.notify_all()


class SimulationTimeout(RuntimeError):
    """A lockstep run reached its ``max_time``."""


class PeriodicTask:
    """Calls ``body()`` every ``period_s`` on its own thread, on the given clock, until stopped.

    The schedule is fixed (a late call does not shift the ones after it). The thread is a
    registered participant of a :class:`LockstepClock`, so ``body`` must not block.
    """

    def __init__(self, body: Callable[[], None], period_s: float, *, clock: Clock | None = None,
                 name: str = "periodic-task", realtime_priority: int = 0) -> None:
        if period_s <= 0:
            raise ValueError(f"period must be > 0 s, got {period_s}")
        if not 0 <= realtime_priority <= 99:
            raise ValueError(f"real-time priority must be 0 (off) to 99, got {realtime_priority}")
        self._body = body
        self._period = period_s
        self._clock = clock or RealClock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self.realtime_priority = realtime_priority
        self.realtime_result: str | None = None  # once started with a priority: "SCHED_FIFO n" or why not
        self._realtime_known = threading.Event()

    def start(self) -> PeriodicTask:
        self._thread.start()
        return self

    def wait_realtime_result(self, timeout_s: float = 1.0) -> str | None:
        """What asking for the real-time priority gave (None when none was asked)."""
        self._realtime_known.wait(timeout_s)
        return self.realtime_result

    def _make_realtime(self) -> None:
        """SCHED_FIFO for this thread only (Linux: needs CAP_SYS_NICE or RLIMIT_RTPRIO)."""
        if self.realtime_priority:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.realtime_priority))
                self.realtime_result = f"SCHED_FIFO {self.realtime_priority}"
            except (AttributeError, OSError) as exc:  # not Linux, or not permitted: run as before
                self.realtime_result = f"not real-time ({type(exc).__name__}: {exc})"
        self._realtime_known.set()

    def _run(self) -> None:
        clock = self._clock
        clock.register()
        try:
            self._make_realtime()
            next_t = clock.now()
            while not self._stop.is_set() and not getattr(clock, "stopped", False):
                self._body()
                next_t += self._period
                clock.sleep_until(next_t)
        finally:
            clock.unregister()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
