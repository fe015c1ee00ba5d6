"""The units of one socket closed-loop run, as threads on one clock, and their lifecycle.

The simulated PX4 (or a link to another vehicle), the fault proxies on the pad and FCU links, the
air unit (an unchanged :class:`~air.companion.Companion` over real UDP) and the simulated pad:
built, started together on the clock, stopped in order; the air unit and the pad can be killed
(a crash: no shutdown) and started afresh mid-flight. :mod:`panodock.harness.sim.closed_loop`
decides what to run and assembles the result.
"""

from __future__ import annotations

import math
import os
import socket
import stat
import threading
import time
from collections.abc import Callable
from pathlib import Path

from air.companion import Companion
from air.parameters import AIR_COMPONENT_ID, AIR_PARAMS
from panodock.clock import Clock, LockstepClock
from panodock.eventlog import JsonLinesLog
from panodock.link import MavLink
from panodock.params import ParamStore
from panodock.harness.sim.drone_fix_model import DroneFixModel, DroneFixSender
from panodock.harness.sim.fault_proxy import FaultPlan, FaultProxy
from panodock.harness.sim.pad_sim import PadSimulator
from panodock.harness.sim.pad_world import PadWorld
from panodock.harness.sim.scenario import Scenario
from panodock.signing import SigningConfig

RESTART_POLL_S = 0.005


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _key_file(directory: Path) -> bytes:
    key = os.urandom(32)
    path = directory / "pad.key"
    path.write_bytes(key)
    os.chmod(path, stat.S_IRUSR | stat.S_IWUSR)
    return key


def _on_clock(clock: Clock, work) -> None:
    """Run ``work`` (which joins threads that sleep on ``clock``) on a helper thread while the
    calling clock participant keeps sleeping on the clock, so that simulated time can move on."""
    helper = threading.Thread(target=work, name="restart-helper", daemon=True)
    helper.start()
    while helper.is_alive():
        if getattr(clock, "stopped", False):
            helper.join(timeout=5.0)
            return
        clock.sleep(RESTART_POLL_S)


class Rig:
    """The units of one run; the air unit and the pad can be killed and started again."""

    def __init__(self, *, clock: Clock, world: PadWorld, values: dict, scenario: Scenario, key_dir: Path,
                 faults: FaultPlan, seed: int, fcu_url: str | None = None, noise: bool = False,
                 px4_params: tuple[tuple[str, float], ...] = (), log: JsonLinesLog, perceive=None) -> None:
        self.clock, self.world, self.values, self.scenario = clock, world, values, scenario
        self.perceive, self.log = perceive, log
        self.key = _key_file(key_dir)
        self.pad_port = free_udp_port()
        self.proxies: dict[str, FaultProxy] = {}
        if faults.pad is not None:
            self.proxies["pad"] = FaultProxy(("127.0.0.1", self.pad_port), faults.pad, clock=clock, seed=seed,
                                             name="pad")
        self.vehicle_sim = None
        self.seed = seed
        # the vehicle's true position (pad frame) for the pad camera's fixes, set by the harness
        self.vehicle_truth: Callable[[], tuple[float, float, float] | None] | None = None
        self.fcu_url = fcu_url if fcu_url is not None else self._simulated_vehicle(faults, seed, noise, px4_params)
        self.pad_url = f"udpout:127.0.0.1:{self.proxies['pad'].port if 'pad' in self.proxies else self.pad_port}"
        self.t0 = 0.0
        self.deadline = math.inf
        self.companion: Companion | None = None
        self.pad: PadSimulator | None = None
        self.flight: threading.Thread | None = None
        self.report = None
        self.air_boots = 0
        self.restarting = threading.Event()
        self._links: list[tuple[MavLink, MavLink]] = []
        self._closed_stats: list[tuple[dict, dict, int]] = []

    def _simulated_vehicle(self, faults: FaultPlan, seed: int, noise: bool,
                           px4_params: tuple[tuple[str, float], ...]) -> str:
        """Start-ready simulated PX4 (behind an FCU proxy if asked): the air unit's FCU url."""
        from panodock.harness.px4.vehicle import SimulatedPx4

        fcu_port = free_udp_port()
        vehicle_port = fcu_port
        if faults.fcu is not None:
            self.proxies["fcu"] = FaultProxy(("127.0.0.1", fcu_port), faults.fcu, clock=self.clock, seed=seed,
                                             name="fcu")
            vehicle_port = self.proxies["fcu"].port
        self.vehicle_sim = SimulatedPx4(f"udpout:127.0.0.1:{vehicle_port}", clock=self.clock, seed=seed, noise=noise)
        self.vehicle_sim.set_battery(self.scenario.battery)
        for name, value in px4_params:
            if not self.vehicle_sim.model.set_param(name, value):
                raise ValueError(f"simulated PX4 refused {name}={value}")
        return f"udpin:127.0.0.1:{fcu_port}"

    # -- the whole run ---------------------------------------------------------------------------
    def prepare(self, store: ParamStore) -> None:
        """The first air unit (with the run's parameter store) and the pad; the run's time starts."""
        self.new_air_unit(store)
        self.t0 = self.clock.now()
        self.deadline = self.t0 + self.scenario.duration_s
        self.pad = self._pad_simulator()

    def _pad_simulator(self) -> PadSimulator:
        fixes = None
        if self.vehicle_truth is not None and int(self.values.get("PDA_FIX_EN", 0)):
            fixes = DroneFixSender(DroneFixModel(), self.vehicle_truth, seed=self.seed)
        return PadSimulator(self.world, url=self.pad_url, key=self.key, clock=self.clock, t0=self.t0,
                            perceive=self.perceive, drone_fixes=fixes)

    def start(self, recorder) -> None:
        """Every unit and the ``recorder`` started before simulated time may move."""
        self.clock.register()  # simulated time waits until every unit has started
        try:
            for proxy in self.proxies.values():
                proxy.start()
            if self.vehicle_sim is not None:
                self.vehicle_sim.start()
            self.start_air_unit()
            self.pad.start()
            recorder.start()
        finally:
            self.clock.unregister()

    def stop(self, recorder) -> None:
        recorder.stop()
        self.companion.shutdown()
        self.pad.stop()
        if self.vehicle_sim is not None:
            self.vehicle_sim.stop()
        for proxy in self.proxies.values():
            proxy.stop()
        if isinstance(self.clock, LockstepClock):
            self.clock.stop()
        for fcu, pad_link in self._links:
            fcu.close()
            pad_link.close()

    # -- the air unit ----------------------------------------------------------------------------
    def new_air_unit(self, store: ParamStore | None = None) -> None:
        fcu = MavLink(self.fcu_url, source_system=1, source_component=AIR_COMPONENT_ID)
        pad_link = MavLink(f"udpin:127.0.0.1:{self.pad_port}", source_system=1, source_component=AIR_COMPONENT_ID,
                           signing=SigningConfig(self.key))
        self._links.append((fcu, pad_link))
        if store is None:
            store = ParamStore(AIR_PARAMS, None, dict(self.values))
        self.companion = Companion(fcu=fcu, pad=pad_link, store=store, clock=self.clock, event_log=self.log,
                                   waypoints=self.scenario.waypoints)
        self.air_boots += 1

    def start_air_unit(self) -> None:
        companion = self.companion
        companion.start_links()
        max_s = self.scenario.duration_s if self.air_boots == 1 else max(0.0, self.deadline - self.clock.now())

        def fly() -> None:
            self.report = companion.run(max_s=max_s)

        self.flight = threading.Thread(target=fly, name="companion", daemon=True)
        self.flight.start()

    def kill_air_unit(self) -> None:
        """A crash: every thread of the air unit stops, no Hold is asked, its sockets close."""
        self.restarting.set()
        companion, flight = self.companion, self.flight
        companion.request_stop()

        def stop_threads() -> None:
            companion.streamer.stop()
            companion.feed.stop()
            companion.vehicle.stop()
            if flight is not None:
                flight.join(timeout=5.0)

        _on_clock(self.clock, stop_threads)
        fcu, pad_link = self._links[-1]
        self._closed_stats.append((fcu.stats.as_dict(), pad_link.stats.as_dict(), companion.feed.frames_received))
        fcu.close()
        pad_link.close()

    def restart_air_unit(self) -> None:
        self.new_air_unit()
        self.start_air_unit()
        self.restarting.clear()

    def wait_for_flights(self) -> None:
        """Until the air unit's (last) flight ends; a restart in progress is waited for."""
        while True:
            flight = self.flight
            flight.join()
            while self.restarting.is_set() and not getattr(self.clock, "stopped", False):
                time.sleep(0.005)
            if self.flight is flight and not self.restarting.is_set():
                return
            if getattr(self.clock, "stopped", False) and self.flight is flight:
                return

    # -- the pad ---------------------------------------------------------------------------------
    def kill_pad(self) -> None:
        _on_clock(self.clock, self.pad.stop)

    def restart_pad(self) -> None:
        # the world is physical truth and stays; the pad's frame counter and links start afresh
        self.pad = self._pad_simulator()
        self.pad.start()

    # -- totals ----------------------------------------------------------------------------------
    def link_totals(self, which: str) -> dict[str, int]:
        fcu, pad_link = self._links[-1]
        rows = [s[0] if which == "fcu" else s[1] for s in self._closed_stats]
        rows.append((fcu if which == "fcu" else pad_link).stats.as_dict())
        return {k: sum(r[k] for r in rows) for k in rows[0]}

    def frames_received(self) -> int:
        return sum(s[2] for s in self._closed_stats) + self.companion.feed.frames_received
