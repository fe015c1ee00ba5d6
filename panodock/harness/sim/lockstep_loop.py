"""One closed-loop run in a single thread, no sockets: the air unit's own tick
(:class:`air.shell.MissionShell`, the same one the deployed companion runs) flies the simulated
PX4 model through a pad world, wired directly on simulated time (for Monte Carlo).

Only the carriers differ from the socket closed loop: the vehicle port reads PX4's telemetry
values off the model (made a VehicleSnapshot by :func:`air.px4_protocol.vehicle_snapshot`) and
has the model answer each command at once; the feed port holds the pad's newest frame (quantized
like the dialect does) and status, judged by the same ``judge_feed``; the setpoint port sends each
tick's setpoint to the model after the tick (the tick rate is the setpoint rate).

The world (``world_factory``, today's :class:`PadWorld` by default) and what the pad perceives of
it (``perception``, the world's own error model by default) are parameters; the clock is the
physics step.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from air.mission_config import MissionConfig
from air.mission_types import Setpoint
from air.pad_feed import PadStatus, judge_feed
from air.pad_fix import ReceivedFix
from air.pad_frame import pad_frame_from_params
from air.parameters import AIR_PARAMS
from air.preflight import REQUIRED_PX4
from air.px4_protocol import (AIR_COMPONENT_ID, FINAL_OUTCOMES, CommandResult, command_long_params, command_result,
                              vehicle_snapshot)
from air.shell import MissionShell
from air.vehicle import setpoint_fields
from panodock.dialect import mavlink
from panodock.px4 import MAIN_OFFBOARD, battery_low
from panodock.persons_codec import PadPerson, PersonsFrame, quantize_position
from panodock.harness.sim.drone_fix_model import DroneFixModel, FixStream
from panodock.harness.sim.pad_world import PadWorld
from panodock.harness.px4.model import Px4Model
from panodock.harness.px4.telemetry import position_accuracy
from panodock.harness.sim.result import SimResult, Track
from panodock.harness.sim.safety import SafetyMonitor, SafetyRules
from panodock.harness.sim.scenario import Scenario, px4_options

PHYSICS_DT = 0.01
TICK_DT = 0.05  # the companion's FSM rate (20 Hz), also the setpoint rate
PAD_DT = 1.0 / 30.0
SAMPLE_DT = 0.1
PAD = (0.0, 0.0, 0.0)

Perceive = Callable[[float], tuple[PadPerson, ...]]
WorldFactory = Callable[..., PadWorld]  # (scenario, *, seed) -> world
Perception = Callable[[PadWorld], Perceive]  # world -> what the pad reports at t


def _quantized(persons: tuple[PadPerson, ...]) -> tuple[PadPerson, ...]:
    out = []
    for p in persons:
        n, e = quantize_position(p.north, p.east)
        out.append(PadPerson(n / 10.0, e / 10.0, round(p.confidence * 100) / 100.0, p.track_id & 0xFF))
    return tuple(out)


class _Answered:
    """A command the model answered at once."""

    __slots__ = ("result",)

    def __init__(self, result: CommandResult) -> None:
        self.result = result


class ModelPorts:
    """The simulated PX4 model as the shell's vehicle and setpoint ports, at time ``t``: commands
    are answered at once; the tick's setpoint is sent by :meth:`stream` after the tick (as the
    companion's setpoint thread sends it after the tick thread has set it)."""

    def __init__(self, model: Px4Model) -> None:
        self.model = model
        self.t = 0.0
        self.setpoint: Setpoint | None = None

    def snapshot(self, now: float):
        m = self.model
        horizontal, vertical = position_accuracy(m)  # what ESTIMATOR_STATUS carries
        return vehicle_snapshot(now, connected=True, armed=m.armed, main_mode=m.main_mode, sub_mode=m.sub_mode,
                                landed_state=m.landed_state, position=m.position_ned, velocity=m.velocity_ned,
                                battery_remaining=m.battery_remaining,
                                battery_low=battery_low(m.battery_charge_state),
                                battery_charge_state=m.battery_charge_state,
                                horizontal_accuracy=horizontal, vertical_accuracy=vertical)

    def submit_command(self, command: int, params: tuple[float, ...], *, timeout_s: float) -> _Answered:
        result, _ = self.model.command_long(self.t, command, command_long_params(params),
                                            source_component=AIR_COMPONENT_ID)
        return _Answered(command_result(command, result))

    def stream(self) -> None:
        if self.setpoint is not None:
            self.model.set_position_target(self.t, *setpoint_fields(self.setpoint))


class PadFrames:
    """The pad's frames and status as the air unit holds them: the newest of each, judged at ``snapshot``;
    with ``fixes``, the pad camera's fixes of the vehicle (captured with each frame, from the truth)."""

    _HEALTHY = PadStatus(0.0, mavlink.PANODOCK_PAD_HEALTH_HEALTHY, 0, 30.0, 0)
    _SICK = PadStatus(0.0, mavlink.PANODOCK_PAD_HEALTH_UNHEALTHY, mavlink.PANODOCK_PAD_FAULT_CAMERA_STALLED, 0.0, 0)

    def __init__(self, world: PadWorld, perceive: Perceive, feed_timeout_s: float,
                 fixes: FixStream | None = None) -> None:
        self.world, self.perceive, self.feed_timeout_s = world, perceive, feed_timeout_s
        self.fixes = fixes
        self.now = 0.0  # the air unit's tick time (the fixes it has received by then)
        self.frame: PersonsFrame | None = None
        self.frame_at: float | None = None
        self.status: PadStatus | None = None
        self._seq = 0
        self._next_status = 0.0

    def pad_cycle(self, t: float, model: Px4Model | None = None) -> None:
        """The pad captures (always) and, unless silenced, sends a frame (and a fix of ``model``'s
        vehicle), and a status once a second."""
        persons = self.perceive(t)
        world = self.world
        if not world.pad_sends(t):
            return
        if self.fixes is not None and model is not None and world.pad_healthy(t):
            self.fixes.capture(t, model.true_position_ned, model.position_ned)
        latency = int(world.perception.latency_s * 1000)
        self.frame = PersonsFrame(1, self._seq, int(t * 1000), latency, _quantized(persons))
        self._seq = (self._seq + 1) & 0xFFFF
        self.frame_at = t
        if t + 1e-9 >= self._next_status:
            self._next_status = t + 1.0
            base = self._HEALTHY if world.pad_healthy(t) else self._SICK
            self.status = PadStatus(t, base.health, base.faults, base.rate_hz, latency)

    def take_drone_fixes(self) -> list[ReceivedFix]:
        return [] if self.fixes is None else self.fixes.take(self.now)

    def snapshot(self, now: float):
        return judge_feed(now, self.frame, self.frame_at, self.status, feed_timeout_s=self.feed_timeout_s,
                          pad_position=PAD)


class _Run:
    """One lockstep run's parts: the mission in its shell, the model, the world, the safety monitor."""

    def __init__(self, scenario: Scenario, seed: int, mission_factory: Callable, record: bool,
                 world: PadWorld, perceive: Perceive) -> None:
        self.scenario, self.record, self.world = scenario, record, world
        self.values = values = AIR_PARAMS.defaults() | scenario.params
        self.mission = mission_factory(MissionConfig.from_params(values, pad_position=PAD,
                                                                  waypoints=scenario.waypoints))
        required = {name: value for name, (value, _) in REQUIRED_PX4.items()}  # as the companion's preflight sets
        self.model = Px4Model(required, seed=seed, physics_dt=PHYSICS_DT, **px4_options(scenario.vehicle))
        self.model.set_battery(scenario.battery)
        self.ports = ModelPorts(self.model)
        frame = pad_frame_from_params(values, PAD)
        fixes = None if frame is None else FixStream(DroneFixModel(), seed=seed ^ 0x5F1C, pad=PAD)
        self.pad = PadFrames(world, perceive, values["PDA_FEED_TMO"], fixes)
        self.shell = MissionShell(self.mission, vehicle=self.ports, feed=self.pad, setpoints=self.ports,
                                  command_timeout_s=values["PDA_CMD_TMO"], pad_frame=frame)
        self.monitor = SafetyMonitor(SafetyRules.from_params(values), PAD)
        self.track = Track()
        self.states = ["INIT"]
        self.believed_at_touchdown: tuple[float, float] | None = None  # the mission's frame, pad at PAD

    def fly(self) -> float:
        """Physics at PHYSICS_DT, the pad at PAD_DT, the air unit at TICK_DT, truth at SAMPLE_DT:
        until the mission ends or the scenario's time is up; the last instant."""
        model, world, pad = self.model, self.world, self.pad
        next_tick = next_pad = next_sample = 0.0
        t = 0.0
        for step in range(int(round(self.scenario.duration_s / PHYSICS_DT)) + 1):
            t = step * PHYSICS_DT
            model.step(t)
            for event in world.due_events(t):
                if event.action == "battery":
                    model.set_battery(float(event.value))
                elif event.action == "pilot_mode":
                    model.pilot_set_mode(t, int(event.value), 0)
            if t + 1e-9 >= next_pad:
                next_pad += PAD_DT
                pad.pad_cycle(t, model)
            if t + 1e-9 >= next_tick:
                next_tick += TICK_DT
                if self.tick(t):
                    break
            if t + 1e-9 >= next_sample:
                next_sample += SAMPLE_DT
                self.sample(t)
        self.sample(t)  # the last instant too (a touchdown just before the mission ended)
        return t

    def tick(self, t: float) -> bool:
        """One tick of the air unit; True once the mission has ended and the safety monitor has settled."""
        self.ports.t = self.pad.now = t
        self.shell.tick(t)
        self.ports.stream()  # the tick rate is the setpoint rate
        state = self.mission.state.value
        self.world.note_state(state, t)
        if state != self.states[-1]:
            self.states.append(state)
        return self.mission.outcome in FINAL_OUTCOMES and self.monitor.settled(t)

    def sample(self, t: float) -> None:
        world, model = self.world, self.model
        people = world.truth(t)
        true_pos = model.true_position_ned
        world.note_vehicle(t, true_pos, self.mission.target_spot)  # the pad hears the reported spot
        self.monitor.sample(t, true_pos, model.true_velocity_ned, model.armed,
                            [(n, e) for _, n, e in people], not world.pad_sends(t) or not world.pad_healthy(t),
                            offboard=model.main_mode == MAIN_OFFBOARD)
        seen = self.shell.last_vehicle
        if self.believed_at_touchdown is None and self.monitor.touchdown is not None \
                and seen is not None and seen.position is not None:
            self.believed_at_touchdown = (seen.position[0] - PAD[0], seen.position[1] - PAD[1])
        if self.record:
            self.track.t.append(t)
            self.track.vehicle.append(true_pos)
            self.track.people.append(people)
            self.track.state.append(self.mission.state.value)
            self.track.believed.append(None if seen is None else seen.position)

    def result(self, t: float) -> SimResult:
        mission, monitor, values = self.mission, self.monitor, self.values
        outcome = mission.outcome
        violations = list(monitor.violations)
        if outcome is None:
            violations.append(f"run ended in {mission.state.value} without a decision")
            outcome = "aborted"
        elif outcome == "aborted" and (monitor.airborne or self.model.armed):
            violations.append("mission aborted in the air")  # a refusal on the ground before take-off is safe
        truth_touchdown = truth_error = estimate_error = None
        if monitor.touchdown is not None:
            truth_touchdown = (monitor.touchdown[0] - PAD[0], monitor.touchdown[1] - PAD[1])
            aimed = getattr(mission, "descent_target", None)  # the mission's frame: the pad at PAD
            if aimed is not None:
                truth_error = math.hypot(truth_touchdown[0] - (aimed[0] - PAD[0]), truth_touchdown[1] - (aimed[1] - PAD[1]))
            if self.believed_at_touchdown is not None:
                estimate_error = math.dist(truth_touchdown, self.believed_at_touchdown)
        return SimResult(scenario=self.scenario.name, outcome=outcome, touchdown=monitor.touchdown,
                         truth_touchdown=truth_touchdown, truth_touchdown_error_m=truth_error,
                         touchdown_estimate_error_m=estimate_error,
                         min_person_distance_at_touchdown=monitor.min_person_distance_at_touchdown,
                         states=self.states, violations=violations, sim_s=t, wall_s=0.0, pad=PAD,
                         target_spot=mission.target_spot, alpha=values["PDA_ALPHA"], r_scan=values["PDA_R_SCAN"],
                         r_search=values["PDA_R_SEARCH"], r_danger=values["PDA_R_DANGER"],
                         events=[e.to_json_dict() for e in mission.events], track=self.track,
                         advisories=list(monitor.advisories))


def run_lockstep(scenario: Scenario, *, seed: int, mission_factory: Callable, record: bool = False,
                 world_factory: WorldFactory = PadWorld, perception: Perception | None = None) -> SimResult:
    """Fly ``scenario`` once on simulated time. ``world_factory(scenario, seed=seed)`` makes the world;
    ``perception(world)`` (default: ``world.perceive``) says what the pad reports at each instant."""
    world = world_factory(scenario, seed=seed)
    perceive = world.perceive if perception is None else perception(world)
    run = _Run(scenario, seed, mission_factory, record, world, perceive)
    return run.result(run.fly())
