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

The world, what the pad perceives of it and the clock are parameters of :func:`run_scenario`
(defaults: :class:`PadWorld`, ``RunOptions.perception``, a clock chosen by the options). The units'
threads and their lifecycle (start, crash, restart, stop) are :class:`~panodock.harness.sim.rig.Rig`'s;
this module decides what to run, samples ground truth and assembles the result.
"""

from __future__ import annotations

import math
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from air.parameters import AIR_PARAMS
from panodock.clock import Clock, LockstepClock, RealClock
from panodock.eventlog import JsonLinesLog
from panodock.params import ParamStore
from panodock.px4 import MAIN_OFFBOARD
from panodock.harness.sim.fault_proxy import FaultPlan, FaultProxy
from panodock.harness.sim.pad_world import PadWorld
from panodock.harness.sim.result import SimResult, Track
from panodock.harness.sim.rig import Rig, free_udp_port
from panodock.harness.sim.safety import SafetyMonitor, SafetyRules
from panodock.harness.sim.scenario import Scenario

__all__ = ["RESTART_UNITS", "SIM_HOOKS", "Restart", "RunOptions", "free_udp_port", "run_scenario"]

SAMPLE_PERIOD_S = 0.1
CAMERA_RATE_HZ = 15.0  # frames the camera perception processes per second of world time
# In real time the shipped network shares this CPU with PX4 and the air unit (55 ms a frame on an
# idle core, rendering and localization included): at 15 Hz it needed most of a core and, on a
# loaded machine, its frames reached the air unit older than PDA_FEED_TMO. A ground unit that
# slow processes fewer frames (it always takes the newest), so in real time it runs at 5 Hz.
NETWORK_REALTIME_RATE_HZ = 5.0
SIM_HOOKS = ("battery", "pilot_mode")
RESTART_UNITS = ("pad", "air")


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
    px4_sitl_instance: int | None = None  # a fresh real PX4 SITL on this instance (11..19), judged from SIH's truth


Perceive = Callable[[float], tuple]
Perception = Callable[[PadWorld], Perceive]  # world -> what the pad reports at t


def run_scenario(scenario: Scenario, options: RunOptions = RunOptions(), *,
                 world_factory: Callable[..., PadWorld] = PadWorld, perception: Perception | None = None,
                 clock: Clock | None = None) -> SimResult:
    """Fly ``scenario`` once over sockets. ``world_factory(scenario, seed=options.seed)`` makes the
    world; ``perception(world)`` says what the pad reports (default: ``options.perception``); the
    clock defaults to a lockstep clock (``options.lockstep``) or the real one."""
    if options.px4_sitl_instance is not None:
        return _run_on_real_px4(scenario, options, world_factory=world_factory, perception=perception)
    return _run(scenario, options, world_factory=world_factory, perception=perception, clock=clock)


def _run_on_real_px4(scenario: Scenario, options: RunOptions, *, world_factory, perception) -> SimResult:
    """A fresh PX4 SITL started for this flight and stopped after it (see :mod:`.real_px4`)."""
    from panodock.harness.sim import real_px4

    if options.fcu_url is not None:
        raise ValueError("px4_sitl_instance starts its own PX4: leave fcu_url out")
    real = real_px4.start(options.px4_sitl_instance)
    try:
        return _run(scenario, replace(options, fcu_url=real.sitl.fcu_url), world_factory=world_factory,
                    perception=perception, clock=None, real=real)
    finally:
        real_px4.stop(real)


def _run(scenario: Scenario, options: RunOptions, *, world_factory, perception, clock, real=None) -> SimResult:
    external = options.fcu_url is not None
    faults = options.faults or FaultPlan()
    if external and (faults.fcu is not None or options.px4_params or options.restarts):
        raise ValueError("FCU-link faults, PX4 parameters and restarts need the simulated vehicle (no fcu_url)")
    if clock is None:
        clock = RealClock() if (external or not options.lockstep) else \
            LockstepClock(max_time=scenario.duration_s + 30.0)
    wall0 = time.monotonic()
    values = AIR_PARAMS.defaults() | scenario.params
    if options.alpha is not None:
        values["PDA_ALPHA"] = options.alpha
    if real is not None:
        values["PDA_SYSID"] = real.sitl.sys_id
    store = ParamStore(AIR_PARAMS, None, dict(values))
    for name, value in list(values.items()):
        store.set(name, value, persist=False)  # validate overrides
    world = world_factory(scenario, seed=options.seed)
    perceive = (perception or _perception(options))(world)
    with tempfile.TemporaryDirectory(prefix="panodock-sim-") as tmp:
        log = JsonLinesLog(options.event_log, fsync=False)
        rig = Rig(clock=clock, world=world, values=values, scenario=scenario, key_dir=Path(tmp), faults=faults,
                  seed=options.seed, fcu_url=options.fcu_url, noise=options.noise, px4_params=options.px4_params,
                  log=log, perceive=perceive)
        rig.vehicle_truth = _true_position(rig, real)
        rig.prepare(store)
        rules = SafetyRules.from_params(values)
        recorder = _Recorder(rig, rules, options.restarts, real=real)
        try:
            rig.start(recorder)
            rig.wait_for_flights()
        finally:
            rig.stop(recorder)
    return _result(scenario, rig, recorder, values, sim_s=clock.now() - rig.t0, wall_s=time.monotonic() - wall0,
                   real=real)


def _result(scenario: Scenario, rig: Rig, recorder: _Recorder, values: dict, *, sim_s: float,
            wall_s: float, real=None) -> SimResult:
    companion, records = rig.companion, rig.log.records
    mission = companion.mission
    if real is not None:
        records = records + real.log
    link_stats: dict = {"pad": rig.link_totals("pad"), "fcu": rig.link_totals("fcu"),
                        "frames_received": rig.frames_received()}
    if rig.proxies:
        link_stats["faults"] = {name: proxy.stats() for name, proxy in rig.proxies.items()}
    if recorder.restarts_asked:
        link_stats["restarts"] = recorder.restart_log
    monitor = recorder.monitor
    estimate_pad = companion.feed.pad_position or (0.0, 0.0, 0.0)
    target_spot = mission.target_spot if mission is not None else None
    truth_touchdown = truth_error = touchdown_t = None
    if monitor.touchdown is not None:
        truth_touchdown = (monitor.touchdown[0] - monitor.pad[0], monitor.touchdown[1] - monitor.pad[1])
        touchdown_t = monitor.touchdowns[0][0]
        aimed = getattr(mission, "descent_target", None)
        if aimed is not None:  # the intended spot in the pad frame (the estimate's frame minus its pad)
            intended = (aimed[0] - estimate_pad[0], aimed[1] - estimate_pad[1])
            truth_error = math.hypot(truth_touchdown[0] - intended[0], truth_touchdown[1] - intended[1])
    if real is not None and target_spot is not None:  # the judge's frame: the true pad at the origin
        target_spot = (target_spot[0] - estimate_pad[0], target_spot[1] - estimate_pad[1])
    return SimResult(
        scenario=scenario.name, outcome=(mission.outcome if mission is not None else None) or "aborted",
        touchdown=monitor.touchdown, min_person_distance_at_touchdown=monitor.min_person_distance_at_touchdown,
        states=_states(records), violations=_violations(rig, monitor), sim_s=sim_s, wall_s=wall_s,
        pad=monitor.pad if real is not None else estimate_pad,
        target_spot=target_spot, truth_touchdown=truth_touchdown, truth_touchdown_error_m=truth_error,
        touchdown_t=touchdown_t, fcu="px4-sitl" if real is not None else ("external" if rig.vehicle_sim is None
                                                                        else "simulated"),
        advisories=list(monitor.advisories),
        alpha=values["PDA_ALPHA"], r_scan=values["PDA_R_SCAN"], r_search=values["PDA_R_SEARCH"],
        r_danger=values["PDA_R_DANGER"], events=records, track=recorder.track, link_stats=link_stats)


def _violations(rig: Rig, monitor: SafetyMonitor) -> list[str]:
    """The safety monitor's, and the run's own: a refusal to start, no decision, an abort in the air
    (except a restarted air unit refusing to take over a vehicle it does not fly in OFFBOARD)."""
    mission, report = rig.companion.mission, rig.report
    outcome = (mission.outcome if mission is not None else None) or "aborted"
    violations = list(monitor.violations)
    abort = next((e for e in reversed(rig.log.records) if e.get("to") == "ABORTED"), {})
    if report is not None and report.problems:
        violations.append("air unit refused to start: " + "; ".join(report.problems))
    elif mission is not None and mission.outcome is None:
        violations.append(f"run ended in {mission.state.value} without a decision")
    elif outcome == "aborted" and monitor.airborne \
            and not (rig.air_boots > 1 and abort.get("cause") == "airborne_start_not_offboard"):
        violations.append("air unit aborted: " + abort.get("reason", "?"))
    return violations


def _states(records: list[dict]) -> list[str]:
    states = ["INIT"]
    for record in records:
        if record.get("event") == "transition" and record.get("to") != states[-1]:
            states.append(record["to"])
    return states


def _true_position(rig: Rig, real):
    """The vehicle's true position in the pad frame for the pad camera's fixes: SIH's on a real PX4
    (its origin is the boot point, the pad), the simulated PX4's own; None for another vehicle."""
    if real is not None:
        return lambda: (lambda truth: None if truth is None else tuple(truth[0]))(real.truth())
    if rig.vehicle_sim is not None:
        model = rig.vehicle_sim.model
        return lambda: tuple(model.true_position_ned)
    return None


def _perception(options: RunOptions) -> Perception:
    """What the simulated pad reports: the world's error model, or the camera pipeline on rendered frames."""
    if options.perception == "truth":
        return lambda world: world.perceive
    if options.perception == "camera":
        from panodock.harness.sim.camera import CameraPerception

        rate = CAMERA_RATE_HZ if options.lockstep or options.detector == "oracle" else NETWORK_REALTIME_RATE_HZ
        return lambda world: CameraPerception(world, seed=options.seed, size=(320, 320), rate_hz=rate,
                                              detector=options.detector).perceive
    raise ValueError(f"perception must be 'truth' or 'camera', not {options.perception!r}")


class _Recorder:
    """Samples ground truth at 10 Hz: the safety monitor, the plot's tracks, the sim hooks, and
    the restarts (timed from the air unit's transitions in its event log)."""

    def __init__(self, rig: Rig, rules: SafetyRules, restarts: tuple[Restart, ...], *, real=None) -> None:
        self.rig, self.world, self.vehicle_sim, self.clock = rig, rig.world, rig.vehicle_sim, rig.clock
        self.real = real  # a real PX4 (:mod:`.real_px4`): truth from SIH, the hooks on its GCS link
        self.rules, self.t0 = rules, rig.t0
        self.feed_timeout_s = float(rig.values["PDA_FEED_TMO"])
        self.pad_proxy: FaultProxy | None = rig.proxies.get("pad")
        self.restarts_asked = bool(restarts)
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
        if self.real is not None:
            return self.real.truth()
        sim = self.vehicle_sim
        if sim is not None:
            model = sim.model
            return tuple(model.true_position_ned), tuple(model.true_velocity_ned), model.armed, \
                model.main_mode == MAIN_OFFBOARD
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
        for event in self.world.due_events(t, self.real.event_lead_s if self.real is not None else None):
            if self.real is not None:
                if event.action == "battery":
                    self.real.set_battery(float(event.value))
                elif event.action == "pilot_mode":
                    self.real.pilot_set_mode(int(event.value))
                continue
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
        if self.real is not None and self.monitor is None and pad is not None:
            pad = (0.0, 0.0, 0.0)  # SIH's truth is metres from the boot position: the pad
        if truth is None or pad is None or (mission is None and self.monitor is None):
            return
        if self.monitor is None:
            self.monitor = SafetyMonitor(self.rules, pad)
        pos, vel, armed, offboard = truth
        people = [(pid, n + pad[0], e + pad[1]) for pid, n, e in self.world.truth(t)]
        unknown = not self.world.pad_sends(t) or not self.world.pad_healthy(t) or self._pad_down or (
            self.pad_proxy is not None and self.pad_proxy.silent_for(t + self.t0) > self.feed_timeout_s)
        self.world.note_vehicle(t, (pos[0] - pad[0], pos[1] - pad[1], pos[2] - pad[2]),
                                mission.target_spot if mission else None)
        self.monitor.sample(t, pos, vel, armed, [(n, e) for _, n, e in people], unknown, offboard=offboard)
        self.track.t.append(t)
        self.track.vehicle.append(pos)
        self.track.people.append(people)
        self.track.state.append(mission.state.value if mission is not None else "DOWN")
