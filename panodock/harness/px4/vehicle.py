"""The simulated PX4 on real MAVLink 2 links: the API/onboard link and, optionally, a GCS link.

The shell around :class:`~panodock.harness.px4.model.Px4Model`: one background thread polls every
link's UDP socket without blocking, feeds the model, steps it and streams each link's telemetry on
simulated time, then sleeps on the :class:`~panodock.clock.Clock` (never on anything else), so that
with a ``LockstepClock`` a closed loop runs far faster than real time.

As PX4 SITL: the API link (``url``, Onboard stream profile) sends to 14540+i; the GCS link
(``gcs_url``, Normal profile) sends to 14550 from ``gcs_local_port`` (18570+i) and replies to
whoever last sent to it. ``udpin:HOST:PORT`` binds there and replies to the last sender;
``udpout:HOST:PORT`` sends to that address. With a ``LockstepClock``, register the calling thread
on the clock before :meth:`start`.
"""

from __future__ import annotations

import math
import threading
import time

from panodock.clock import Clock, RealClock
from panodock.harness.px4 import link_services as services
from panodock.harness.px4 import streams
from panodock.harness.px4 import telemetry as tm
from panodock.harness.px4.estimator import EstimatorNoise
from panodock.harness.px4.link import COMPID, SYSID, LinkStats, MavLink
from panodock.harness.px4.mission_protocol import MissionTransfer
from panodock.harness.px4.model import Px4Model

__all__ = ["COMPID", "SYSID", "LinkStats", "SimulatedPx4"]
PARAMS_PER_TICK = 10  # a parameter list goes out at ~1000/s (100 Hz loop), not in one burst


class SimulatedPx4:
    """A PX4 multicopter (sysid 1, compid 1) on one or two UDP MAVLink links.

    Parameters
    ----------
    url
        The API link: ``udpin:HOST:PORT`` or ``udpout:HOST:PORT``.
    gcs_url, gcs_local_port
        The GCS link (None: none), e.g. ``udpout:127.0.0.1:14550`` from port 18570.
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
        gcs_url: str | None = None,
        gcs_local_port: int | None = None,
        clock: Clock | None = None,
        model: Px4Model | None = None,
        seed: int = 0,
        noise: bool | EstimatorNoise = True,
        step_dt: float = 0.01,
    ) -> None:
        if not 0.0 < step_dt <= 0.1:
            raise ValueError(f"step_dt must be in (0, 0.1] s, got {step_dt}")
        self.url = url
        self.clock: Clock = clock if clock is not None else RealClock()
        self.model = model if model is not None else Px4Model(seed=seed, noise=noise, boot_time=self.clock.now())
        self.step_dt = float(step_dt)
        self.now = self.clock.now()
        self.api = MavLink(url, streams.ONBOARD_RATES_HZ, name="api", now=self.now)
        self.links = [self.api]
        if gcs_url is not None:
            try:
                self.gcs: MavLink | None = MavLink(gcs_url, streams.GCS_RATES_HZ, name="gcs", now=self.now,
                                                   local_port=gcs_local_port, follow_sender=True)
            except OSError:
                self.api.close()
                raise
            self.links.append(self.gcs)
        else:
            self.gcs = None
        self._bind_missions()
        self.lock = threading.RLock()
        self._stop = threading.Event()
        self._registered = threading.Event()
        self._thread: threading.Thread | None = None
        self.reboots = 0

    def _bind_missions(self) -> None:
        for link in self.links:
            link.mission = MissionTransfer(self.model.mission, link.mav, link.send)
            link.sent_origin = None  # type: ignore[attr-defined]

    # ------------------------------------------------------------------ lifecycle
    @property
    def address(self) -> str:
        """Where the vehicle listens or sends, in words."""
        return "; ".join(f"{link.name} link {link.address}" for link in self.links)

    @property
    def local_port(self) -> int:
        return self.api.local_port

    def start(self) -> None:
        """Run the vehicle in a background thread (returns once the thread is on the clock)."""
        if self._thread is not None:
            raise RuntimeError("vehicle already started")
        self._thread = threading.Thread(target=self._run, name="simulated-px4", daemon=True)
        self._thread.start()
        self._registered.wait(timeout=5.0)

    def stop(self, timeout: float = 5.0) -> bool:
        """Stop the loop and close the sockets; False if the thread is still running after ``timeout``.

        Safe to call from a thread that takes part in a LockstepClock (it keeps sleeping on the
        clock so that simulated time moves on) and from one that does not.
        """
        self._stop.set()
        thread = self._thread
        if thread is None:
            self._close()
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

    def _close(self) -> None:
        for link in self.links:
            link.close()

    def reboot(self) -> None:
        """The autopilot restarts: boot state (disarmed, pre-arm, Hold), parameters and plans kept,
        every link back to its stream profile."""
        self.model = self.model.rebooted(self.now)
        self.reboots += 1
        for link in self.links:
            link.reset_streams(self.now)
            link.param_queue.clear()
        self._bind_missions()

    # ------------------------------------------------------------------ test hooks
    def pilot_set_mode(self, main: int, sub: int = 0) -> bool:
        """A pilot switching mode on the RC (refusals come as STATUSTEXT)."""
        with self.lock:
            return self.model.pilot_set_mode(self.clock.now(), main, sub)

    def pilot_move_sticks(self) -> bool:
        """A pilot moving the sticks (takes over where COM_RC_OVERRIDE allows it)."""
        with self.lock:
            return self.model.pilot_move_sticks(self.clock.now())

    def set_battery(self, fraction: float) -> None:
        with self.lock:
            self.model.set_battery(fraction)

    def set_link(self, drop: bool = False, delay_s: float = 0.0, *, link: str | None = None) -> None:
        """Drop, or delay by ``delay_s``, everything a link carries in both directions (every link,
        or only ``"api"`` / ``"gcs"``)."""
        if not (math.isfinite(delay_s) and delay_s >= 0.0):
            raise ValueError(f"link delay must be a finite number >= 0, got {delay_s}")
        with self.lock:
            for each in self.links:
                if link is None or each.name == link:
                    each.drop, each.delay = bool(drop), float(delay_s)

    @property
    def stats(self) -> LinkStats:
        """The API link's counters."""
        with self.lock:
            return self.api.stats

    def link_stats(self, name: str) -> LinkStats:
        with self.lock:
            return next(link for link in self.links if link.name == name).stats

    # ------------------------------------------------------------------ loop
    def _run(self) -> None:
        clock = self.clock
        clock.register()
        self._registered.set()
        try:
            next_tick = clock.now()
            while not self._stop.is_set() and not getattr(clock, "stopped", False):
                with self.lock:
                    self._tick(clock.now())
                next_tick += self.step_dt
                now = clock.now()
                if next_tick < now:  # fell behind real time: do not try to catch up in a burst
                    next_tick = now + self.step_dt
                clock.sleep_until(next_tick)
        finally:
            clock.unregister()
            self._close()

    def _tick(self, now: float) -> None:
        self.now = now
        for link in self.links:
            link.poll(now)
            for msg in link.due_messages(now):
                try:
                    services.handle_message(self, link, msg)
                except (ValueError, TypeError, OverflowError):
                    link.malformed += 1
        self.model.step(now)
        for text in self.model.pop_statustexts():
            self.broadcast(tm.statustext, text)
        runner = self.model._nav.mission
        for seq in runner.reached:
            self.broadcast(lambda mav, s: mav.mission_item_reached_encode(s), seq)
        runner.reached.clear()
        for link in self.links:
            for _ in range(min(PARAMS_PER_TICK, len(link.param_queue))):
                index = link.param_queue.popleft()
                services.send_param(self, link, index) if index >= 0 else services.send_hash_check(self, link)
            if link.mission is not None:
                link.mission.update(now)
            link.stream(now, lambda msg_id, link=link: self._encode(link, msg_id))
            link.flush(now)

    def _encode(self, link: MavLink, msg_id: int) -> object:
        if msg_id == streams.tx.MSG_GPS_GLOBAL_ORIGIN:  # PX4 sends the origin when it is new to the link
            if link.sent_origin == self.model.home_global:  # type: ignore[attr-defined]
                return None
            link.sent_origin = self.model.home_global  # type: ignore[attr-defined]
        return streams.ENCODERS[msg_id](link.mav, self.model, self.now)

    def broadcast(self, encode, *args) -> None:  # type: ignore[no-untyped-def]
        """Send one message on every link (STATUSTEXT, MISSION_ITEM_REACHED)."""
        for link in self.links:
            link.send(encode(link.mav, *args))
