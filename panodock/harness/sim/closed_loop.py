"""One closed-loop run over real sockets: the air unit, unchanged, flies a simulated PX4 while a
simulated pad broadcasts the people it sees as signed MAVLink over UDP.

With ``lockstep=True`` every thread sleeps on one :class:`LockstepClock`, so a two-minute flight
takes seconds; with ``lockstep=False`` it runs in real time (the demo). ``fcu_url`` points the air
unit at another MAVLink vehicle (a real PX4 SITL) instead of the simulated one: then the clock is
real, ground truth comes from the vehicle's own telemetry, and the sim-only hooks (pilot, battery)
are not available.

``RunOptions.faults`` puts a :class:`~panodock.harness.sim.fault_proxy.FaultProxy` on the pad link and/or
the FCU link (loss, delay, duplication, reordering, corruption, outages); ``RunOptions.restarts``
kills a unit mid-flight (no shutdown: a crash) and starts a fresh one later, the pad (the ground
unit) or the air unit. The safety monitor counts the pad feed as truly unknown while the pad is
down or nothing intact has come through its proxy for longer than the feed timeout.
"""

from __future__ import annotations

import math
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
from panodock.harness.sim.fault_proxy import FaultPlan, FaultProxy
from panodock.harness.sim.pad_sim import PadSimulator
from panodock.harness.sim.pad_world import PadWorld
from panodock.harness.sim.result import SimResult, Track
from panodock.harness.sim.safety import SafetyMonitor, SafetyRules
from panodock.px4 import MAIN_OFFBOARD
from panodock.harness.sim.scenario import Scenario
from panodock.px4 import LANDED_STATE_ON_GROUND
from panodock.signing import SigningConfig

SAMPLE_PERIOD_S = 0.1
SIM_HOOKS = ("battery", "pilot_mode")
RESTART_UNITS = ("pad", "air")
RESTART_POLL_S = 0.005


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass(frozen=True)
class Restart:
    """A unit killed (no shutdown: a crash) ``t`` s after the air unit first enters ``start_on``
    (``"start"``: the run's start), and a fresh one started ``down_s`` later."""

    unit: str  # "pad" (the ground unit) or "air" (the companion)
    start_on: str = "start"
    t: float = 0.0
    down_s: float = 2.0

    def __post_init__(self) -> None:
        if self.unit not in RESTART_UNITS:
            raise ValueError(f"restart unit must be one of {', '.join(RESTART_UNITS)}, got {self.unit!r}")
        for name in ("t", "down_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"restart {name} must be a finite number >= 0, got {value!r}")

    @classmethod
    def parse(cls, text: str) -> Restart:
        """``UNIT[:STATE][+T][/DOWN]``, e.g. ``pad:LANDING+0.5/3`` (kill the pad 0.5 s into LANDING,
        start it again 3 s later) or ``air:HOVER+2/1``."""
        rest, _, down = text.partition("/")
        rest, _, after = rest.partition("+")
        unit, _, state = rest.partition(":")
        try:
            return cls(unit.strip(), state.strip() or "start", float(after) if after else 0.0,
                       float(down) if down else 2.0)
        except ValueError as exc:
            raise ValueError(f"restart {text!r}: {exc} (format UNIT[:STATE][+T][/DOWN], "
                             "e.g. pad:LANDING+0.5/3)") from None


@dataclass(frozen=True)
class RunOptions:
    seed: int = 0
    lockstep: bool = True
    alpha: float | None = None
    fcu_url: str | None = None  # another vehicle (e.g. PX4 SITL: udpin:0.0.0.0:14540)
    event_log: Path | None = None
    noise: bool = False
    faults: FaultPlan | None = None  # proxies on the pad and/or FCU link
    restarts: tuple[Restart, ...] = ()  # units killed and started again mid-flight
    px4_params: tuple[tuple[str, float], ...] = ()  # simulated PX4 parameter overrides
    perception: str = "truth"  # "truth" (error model) or "camera" (rendered frames + ground pipeline)
    detector: str = "oracle"  # with camera perception: "oracle" (the renderer's labels) or "yolo" (shipped network)


def _key_file(directory: Path) -> bytes:
    key = os.urandom(32)
    path = directory / "pad.key"
    path.write_bytes(key)
    os.chmod(path, stat.S_IRUSR | stat.S_IWUSR)
    return key


def run_scenario(scenario: Scenario, options: RunOptions = RunOptions()) -> SimResult:
    external = options.fcu_url is not None
    faults = options.faults or FaultPlan()
    if external and (faults.fcu is not None or options.px4_params or options.restarts):
        raise ValueError("FCU-link faults, PX4 parameters and restarts need the simulated vehicle (no fcu_url)")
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
    perceive = _perception(options, world)
    with tempfile.TemporaryDirectory(prefix="panodock-sim-") as tmp:
        key = _key_file(Path(tmp))
        pad_port = free_udp_port()
        proxies: dict[str, FaultProxy] = {}
        if faults.pad is not None:
            proxies["pad"] = FaultProxy(("127.0.0.1", pad_port), faults.pad, clock=clock, seed=options.seed,
                                        name="pad")
        vehicle_sim = None
        if external:
            fcu_url = options.fcu_url
        else:
            from panodock.harness.px4.vehicle import SimulatedPx4

            fcu_port = free_udp_port()
            fcu_url = f"udpin:127.0.0.1:{fcu_port}"
            vehicle_port = fcu_port
            if faults.fcu is not None:
                proxies["fcu"] = FaultProxy(("127.0.0.1", fcu_port), faults.fcu, clock=clock, seed=options.seed,
                                            name="fcu")
                vehicle_port = proxies["fcu"].port
            vehicle_sim = SimulatedPx4(f"udpout:127.0.0.1:{vehicle_port}", clock=clock, seed=options.seed,
                                       noise=options.noise)
            vehicle_sim.set_battery(scenario.battery)
            for name, value in options.px4_params:
                if not vehicle_sim.model.set_param(name, value):
                    raise ValueError(f"simulated PX4 refused {name}={value}")
        log = JsonLinesLog(options.event_log, fsync=False)
        pad_url = f"udpout:127.0.0.1:{proxies['pad'].port if 'pad' in proxies else pad_port}"
        rig = _Rig(clock=clock, world=world, values=values, scenario=scenario, fcu_url=fcu_url,
                   pad_port=pad_port, pad_url=pad_url, key=key, log=log, perceive=perceive)
        rig.new_air_unit(store)
        t0 = clock.now()
        rig.t0 = t0
        rig.deadline = t0 + scenario.duration_s
        rig.pad = PadSimulator(world, url=pad_url, key=key, clock=clock, t0=t0, perceive=perceive)
        rules = SafetyRules.from_params(values)
        recorder = _Recorder(rig, vehicle_sim, rules, options.restarts, proxies.get("pad"))
        try:
            clock.register()  # simulated time waits until every unit has started
            try:
                for proxy in proxies.values():
                    proxy.start()
                if vehicle_sim is not None:
                    vehicle_sim.start()
                rig.start_air_unit()
                rig.pad.start()
                recorder.start()
            finally:
                clock.unregister()
            rig.wait_for_flights()
        finally:
            recorder.stop()
            rig.companion.shutdown()
            rig.pad.stop()
            if vehicle_sim is not None:
                vehicle_sim.stop()
            for proxy in proxies.values():
                proxy.stop()
            if isinstance(clock, LockstepClock):
                clock.stop()
            rig.close_links()
    companion = rig.companion
    report = rig.report
    mission = companion.mission
    outcome = (mission.outcome if mission is not None else None) or "aborted"
    violations = list(recorder.monitor.violations)
    abort = next((e for e in reversed(log.records) if e.get("to") == "ABORTED"), {})
    if report is not None and report.problems:
        violations.append("air unit refused to start: " + "; ".join(report.problems))
    elif mission is not None and mission.outcome is None:
        violations.append(f"run ended in {mission.state.value} without a decision")
    elif outcome == "aborted" and recorder.monitor.airborne \
            and not (rig.air_boots > 1 and abort.get("cause") == "airborne_start_not_offboard"):
        violations.append("air unit aborted: " + abort.get("reason", "?"))
    states = _states(log.records)
    link_stats: dict = {"pad": rig.link_totals("pad"), "fcu": rig.link_totals("fcu"),
                        "frames_received": rig.frames_received()}
    if proxies:
        link_stats["faults"] = {name: proxy.stats() for name, proxy in proxies.items()}
    if options.restarts:
        link_stats["restarts"] = recorder.restart_log
    return SimResult(
        scenario=scenario.name, outcome=outcome, touchdown=recorder.monitor.touchdown,
        min_person_distance_at_touchdown=recorder.monitor.min_person_distance_at_touchdown,
        states=states, violations=violations, sim_s=clock.now() - rig.t0, wall_s=time.monotonic() - wall0,
        pad=companion.feed.pad_position or (0.0, 0.0, 0.0),
        target_spot=mission.target_spot if mission is not None else None,
        alpha=values["PDA_ALPHA"], r_scan=values["PDA_R_SCAN"], r_search=values["PDA_R_SEARCH"],
        r_danger=values["PDA_R_DANGER"], events=log.records, track=recorder.track, link_stats=link_stats)


def _states(records: list[dict]) -> list[str]:
    states = ["INIT"]
    for record in records:
        if record.get("event") == "transition" and record.get("to") != states[-1]:
            states.append(record["to"])
    return states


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


def _perception(options: RunOptions, world: PadWorld):
    """What the simulated pad reports: the world's error model, or the camera pipeline on rendered frames."""
    if options.perception == "truth":
        return world.perceive
    if options.perception == "camera":
        from panodock.harness.sim.camera import CameraPerception

        return CameraPerception(world, seed=options.seed, size=(320, 320), rate_hz=15.0,
                                detector=options.detector).perceive
    raise ValueError(f"perception must be 'truth' or 'camera', not {options.perception!r}")


class _Rig:
    """The units of one run that can be killed and started again: the air unit and the pad."""

    def __init__(self, *, clock: Clock, world: PadWorld, values: dict, scenario: Scenario, fcu_url: str,
                 pad_port: int, pad_url: str, key: bytes, log: JsonLinesLog, perceive=None) -> None:
        self.clock, self.world, self.values, self.scenario = clock, world, values, scenario
        self.perceive = perceive
        self.fcu_url, self.pad_port, self.pad_url, self.key, self.log = fcu_url, pad_port, pad_url, key, log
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
        self.pad = PadSimulator(self.world, url=self.pad_url, key=self.key, clock=self.clock, t0=self.t0,
                                perceive=self.perceive)
        self.pad.start()

    # -- totals ----------------------------------------------------------------------------------
    def link_totals(self, which: str) -> dict[str, int]:
        fcu, pad_link = self._links[-1]
        rows = [s[0] if which == "fcu" else s[1] for s in self._closed_stats]
        rows.append((fcu if which == "fcu" else pad_link).stats.as_dict())
        return {k: sum(r[k] for r in rows) for k in rows[0]}

    def frames_received(self) -> int:
        return sum(s[2] for s in self._closed_stats) + self.companion.feed.frames_received

    def close_links(self) -> None:
        for fcu, pad_link in self._links:
            fcu.close()
            pad_link.close()


class _Recorder:
    """Samples ground truth at 10 Hz: the safety monitor, the plot's tracks, the sim hooks, and
    the restarts (timed from the air unit's transitions in its event log)."""

    def __init__(self, rig: _Rig, vehicle_sim, rules: SafetyRules, restarts: tuple[Restart, ...],
                 pad_proxy: FaultProxy | None) -> None:
        self.rig, self.world, self.vehicle_sim, self.clock = rig, rig.world, vehicle_sim, rig.clock
        self.rules, self.t0 = rules, rig.t0
        self.feed_timeout_s = float(rig.values["PDA_FEED_TMO"])
        self.pad_proxy = pad_proxy
        self.monitor: SafetyMonitor | None = None
        self.track = Track()
        self.restart_log: list[dict] = []
        self._restarts = [{"spec": r, "killed_at": None, "done": False} for r in restarts]
        self._entered: dict[str, float] = {"start": 0.0}
        self._records_seen = 0
        self._pad_down = False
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
            return tuple(pos), tuple(vel), model.armed, model.main_mode == MAIN_OFFBOARD
        snap = self.rig.companion.vehicle.snapshot()
        if snap.position is None:
            return None
        return snap.position, snap.velocity or (0.0, 0.0, 0.0), snap.armed, snap.main_mode == MAIN_OFFBOARD

    def _run(self) -> None:
        clock = self.clock
        clock.register()
        try:
            while not self._stop.is_set() and not getattr(clock, "stopped", False):
                self._sample(clock.now() - self.t0)
                clock.sleep(SAMPLE_PERIOD_S)
        finally:
            clock.unregister()

    def _note_states(self) -> None:
        """When the air unit first entered each state, from its event log (also states it left
        again within one sample)."""
        records = self.rig.log.records
        while self._records_seen < len(records):
            record = records[self._records_seen]
            self._records_seen += 1
            if record.get("event") == "transition" and isinstance(record.get("t"), (int, float)):
                self._entered.setdefault(str(record.get("to")), float(record["t"]) - self.t0)

    def _restart_due(self, t: float) -> None:
        for entry in self._restarts:
            spec: Restart = entry["spec"]
            if entry["done"]:
                continue
            if entry["killed_at"] is None:
                since = self._entered.get(spec.start_on)
                if since is None or t < since + spec.t:
                    continue
                entry["killed_at"] = t
                if spec.unit == "pad":
                    self._pad_down = True
                    self.rig.kill_pad()
                else:
                    self.rig.kill_air_unit()
                self.restart_log.append({"unit": spec.unit, "event": "killed", "t": round(t, 3)})
            elif t >= entry["killed_at"] + spec.down_s:
                entry["done"] = True
                if spec.unit == "pad":
                    self.rig.restart_pad()
                    self._pad_down = False
                else:
                    self.rig.restart_air_unit()
                self.restart_log.append({"unit": spec.unit, "event": "started", "t": round(t, 3)})

    def _sample(self, t: float) -> None:
        for event in self.world.due_events(t):
            if self.vehicle_sim is None:
                continue
            if event.action == "battery":
                self.vehicle_sim.set_battery(float(event.value))
            elif event.action == "pilot_mode":
                self.vehicle_sim.pilot_set_mode(int(event.value))
        companion = self.rig.companion
        mission = companion.mission if not self.rig.restarting.is_set() else None
        self._note_states()
        self._restart_due(t)
        truth = self._truth()
        pad = companion.feed.pad_position if self.monitor is None else self.monitor.pad
        if truth is None or pad is None or (mission is None and self.monitor is None):
            return
        if self.monitor is None:
            self.monitor = SafetyMonitor(self.rules, pad)
        pos, vel, armed, offboard = truth
        people = [(pid, n + pad[0], e + pad[1]) for pid, n, e in self.world.truth(t)]
        unknown = not self.world.pad_sends(t) or not self.world.pad_healthy(t) or self._pad_down or (
            self.pad_proxy is not None and self.pad_proxy.silent_for(t + self.t0) > self.feed_timeout_s)
        self.world.note_vehicle(t, (pos[0] - pad[0], pos[1] - pad[1], pos[2]), mission.target_spot if mission else None)
        self.monitor.sample(t, pos, vel, armed, [(n, e) for _, n, e in people], unknown, offboard=offboard)
        self.track.t.append(t)
        self.track.vehicle.append(pos)
        self.track.people.append(people)
        self.track.state.append(mission.state.value if mission is not None else "DOWN")
