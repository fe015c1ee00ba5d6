"""One closed-loop run over real sockets: the air unit, unchanged, flies a simulated PX4 while a
simulated pad broadcasts the people it sees as signed MAVLink over UDP.

With ``lockstep=True`` every thread sleeps on one :class:`LockstepClock`, so a two-minute flight
takes seconds; with ``lockstep=False`` it runs in real time (the demo). ``fcu_url`` points the air
unit at another MAVLink vehicle (a real PX4 SITL) instead of the simulated one: then the clock is
real, ground truth comes from the vehicle's own telemetry, and the sim-only hooks (pilot, battery)
are not available.
"""

from __future__ import annotations

import os
import socket
import stat
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from air.companion import Companion
from air.parameters import AIR_COMPONENT_ID, AIR_PARAMS
from panodock.clock import Clock, LockstepClock, RealClock
from panodock.eventlog import JsonLinesLog
from panodock.link import MavLink
from panodock.params import ParamStore
from panodock.sim.pad_sim import PadSimulator
from panodock.sim.pad_world import PadWorld
from panodock.sim.result import SimResult, Track
from panodock.sim.safety import SafetyMonitor, SafetyRules
from panodock.sim.scenario import Scenario
from panodock.signing import SigningConfig

SAMPLE_PERIOD_S = 0.1
SIM_HOOKS = ("battery", "pilot_mode")


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass(frozen=True)
class RunOptions:
    seed: int = 0
    lockstep: bool = True
    alpha: float | None = None
    fcu_url: str | None = None  # another vehicle (e.g. PX4 SITL: udpin:0.0.0.0:14540)
    event_log: Path | None = None
    noise: bool = False


def _key_file(directory: Path) -> bytes:
    key = os.urandom(32)
    path = directory / "pad.key"
    path.write_bytes(key)
    os.chmod(path, stat.S_IRUSR | stat.S_IWUSR)
    return key


def run_scenario(scenario: Scenario, options: RunOptions = RunOptions()) -> SimResult:
    external = options.fcu_url is not None
    clock: Clock = RealClock() if (external or not options.lockstep) else \
        LockstepClock(max_time=scenario.duration_s + 30.0)
    wall0 = time.monotonic()
    values = AIR_PARAMS.defaults() | scenario.params
    if options.alpha is not None:
        values["PDA_ALPHA"] = options.alpha
    store = ParamStore(AIR_PARAMS, None, dict(values))
    for name, value in list(values.items()):
        store.set(name, value, persist=False)  # validate overrides
    world = PadWorld(scenario, seed=options.seed)
    with tempfile.TemporaryDirectory(prefix="panodock-sim-") as tmp:
        key = _key_file(Path(tmp))
        pad_port = free_udp_port()
        vehicle_sim = None
        if external:
            fcu_url = options.fcu_url
        else:
            from panodock.sim.px4_vehicle import SimulatedPx4

            fcu_port = free_udp_port()
            fcu_url = f"udpin:127.0.0.1:{fcu_port}"
            vehicle_sim = SimulatedPx4(f"udpout:127.0.0.1:{fcu_port}", clock=clock, seed=options.seed,
                                       noise=options.noise)
            vehicle_sim.set_battery(scenario.battery)
        fcu = MavLink(fcu_url, source_system=1, source_component=AIR_COMPONENT_ID)
        pad_link = MavLink(f"udpin:127.0.0.1:{pad_port}", source_system=1, source_component=AIR_COMPONENT_ID,
                           signing=SigningConfig(key))
        log = JsonLinesLog(options.event_log, fsync=False)
        companion = Companion(fcu=fcu, pad=pad_link, store=store, clock=clock, event_log=log,
                              waypoints=scenario.waypoints)
        t0 = clock.now()
        pad = PadSimulator(world, url=f"udpout:127.0.0.1:{pad_port}", key=key, clock=clock, t0=t0)
        rules = SafetyRules(r_scan=values["PDA_R_SCAN"], r_danger=values["PDA_R_DANGER"],
                            prelanding_alt=values["PDA_PRELAND_ALT"])
        recorder = _Recorder(world, companion, vehicle_sim, clock, rules, t0)
        result_box: dict = {}

        def fly() -> None:
            result_box["report"] = companion.run(max_s=scenario.duration_s)

        try:
            if vehicle_sim is not None:
                vehicle_sim.start()
            companion.start_links()
            pad.start()
            recorder.start()
            flight = threading.Thread(target=fly, name="companion", daemon=True)
            flight.start()
            flight.join()
        finally:
            recorder.stop()
            companion.shutdown()
            pad.stop()
            if vehicle_sim is not None:
                vehicle_sim.stop()
            if isinstance(clock, LockstepClock):
                clock.stop()
            fcu.close()
            pad_link.close()
    report = result_box.get("report")
    mission = companion.mission
    outcome = (mission.outcome if mission is not None else None) or "aborted"
    violations = list(recorder.monitor.violations)
    if report is not None and report.problems:
        violations.append("air unit refused to start: " + "; ".join(report.problems))
    elif mission is not None and mission.outcome is None:
        violations.append(f"run ended in {mission.state.value} without a decision")
    elif outcome == "aborted":
        violations.append("air unit aborted: " + next((e["reason"] for e in reversed(log.records)
                                                       if e.get("to") == "ABORTED"), "?"))
    states = _states(log.records)
    return SimResult(
        scenario=scenario.name, outcome=outcome, touchdown=recorder.monitor.touchdown,
        min_person_distance_at_touchdown=recorder.monitor.min_person_distance_at_touchdown,
        states=states, violations=violations, sim_s=clock.now() - t0, wall_s=time.monotonic() - wall0,
        pad=companion.feed.pad_position or (0.0, 0.0, 0.0),
        target_spot=mission.target_spot if mission is not None else None,
        alpha=values["PDA_ALPHA"], r_scan=values["PDA_R_SCAN"], r_search=values["PDA_R_SEARCH"],
        r_danger=values["PDA_R_DANGER"], events=log.records, track=recorder.track,
        link_stats={"pad": pad_link.stats.as_dict(), "fcu": fcu.stats.as_dict(),
                    "frames_received": companion.feed.frames_received})


def _states(records: list[dict]) -> list[str]:
    states = ["INIT"]
    for record in records:
        if record.get("event") == "transition" and record.get("to") != states[-1]:
            states.append(record["to"])
    return states


class _Recorder:
    """Samples ground truth at 10 Hz: the safety monitor, the plot's tracks, and the sim hooks."""

    def __init__(self, world: PadWorld, companion: Companion, vehicle_sim, clock: Clock,
                 rules: SafetyRules, t0: float) -> None:
        self.world, self.companion, self.vehicle_sim, self.clock = world, companion, vehicle_sim, clock
        self.rules, self.t0 = rules, t0
        self.monitor: SafetyMonitor | None = None
        self.track = Track()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="recorder", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        if self.monitor is None:
            self.monitor = SafetyMonitor(self.rules, (0.0, 0.0, 0.0))

    def _truth(self):
        sim = self.vehicle_sim
        if sim is not None:
            model = sim.model
            pos = getattr(model, "true_position_ned", model.position_ned)
            vel = getattr(model, "true_velocity_ned", model.velocity_ned)
            return tuple(pos), tuple(vel), model.landed_state == 1
        snap = self.companion.vehicle.snapshot()
        if snap.position is None:
            return None
        return snap.position, snap.velocity or (0.0, 0.0, 0.0), snap.landed_state == 1

    def _run(self) -> None:
        clock = self.clock
        clock.register()
        try:
            while not self._stop.is_set() and not getattr(clock, "stopped", False):
                self._sample(clock.now() - self.t0)
                clock.sleep(SAMPLE_PERIOD_S)
        finally:
            clock.unregister()

    def _sample(self, t: float) -> None:
        for event in self.world.due_events(t):
            if self.vehicle_sim is None:
                continue
            if event.action == "battery":
                self.vehicle_sim.set_battery(float(event.value))
            elif event.action == "pilot_mode":
                self.vehicle_sim.pilot_set_mode(int(event.value))
        truth = self._truth()
        pad = self.companion.feed.pad_position
        mission = self.companion.mission
        if truth is None or pad is None or mission is None:
            return
        if self.monitor is None:
            self.monitor = SafetyMonitor(self.rules, pad)
        pos, vel, landed = truth
        people = [(pid, n + pad[0], e + pad[1]) for pid, n, e in self.world.truth(t)]
        unknown = not self.world.pad_sends(t) or not self.world.pad_healthy(t)
        self.monitor.sample(t, pos, vel[2], landed, [(n, e) for _, n, e in people], unknown, mission.target_spot)
        self.track.t.append(t)
        self.track.vehicle.append(pos)
        self.track.people.append(people)
        self.track.state.append(mission.state.value)
