"""One closed-loop run in a single thread, no sockets: the same mission FSM and optimizer, the same
simulated PX4 model and pad world, wired directly on simulated time (for Monte Carlo).

What the socket shell does is done here in the same order: PX4 telemetry becomes a
VehicleSnapshot, pad frames (quantized like the dialect does) become a FeedSnapshot through the
same ``judge_feed``, the FSM's setpoint is streamed at the setpoint rate and its commands are
answered by the model.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from air.companion import MAV_COMMANDS
from air.mission_config import MissionConfig
from air.mission_types import VehicleSnapshot
from air.pad_feed import PadStatus, judge_feed
from air.parameters import AIR_PARAMS
from air.vehicle import setpoint_fields
from panodock.dialect import mavlink
from panodock.px4 import MAIN_OFFBOARD, battery_low
from panodock.persons_codec import PadPerson, PersonsFrame, quantize_position
from panodock.harness.sim.pad_world import PadWorld
from panodock.harness.px4.model import Px4Model
from panodock.harness.sim.result import SimResult, Track
from panodock.harness.sim.safety import SafetyMonitor, SafetyRules
from panodock.harness.sim.scenario import Scenario, px4_options

PHYSICS_DT = 0.01
TICK_DT = 0.05  # the companion's FSM rate (20 Hz), also the setpoint rate
PAD_DT = 1.0 / 30.0
SAMPLE_DT = 0.1
PAD = (0.0, 0.0, 0.0)


def _quantized(persons: tuple[PadPerson, ...]) -> tuple[PadPerson, ...]:
    out = []
    for p in persons:
        n, e = quantize_position(p.north, p.east)
        out.append(PadPerson(n / 10.0, e / 10.0, round(p.confidence * 100) / 100.0, p.track_id & 0xFF))
    return tuple(out)


def run_lockstep(scenario: Scenario, *, seed: int, mission_factory: Callable, record: bool = False) -> SimResult:
    values = AIR_PARAMS.defaults() | scenario.params
    config = MissionConfig.from_params(values, pad_position=PAD, waypoints=scenario.waypoints)
    mission = mission_factory(config)
    model = Px4Model(seed=seed, physics_dt=PHYSICS_DT, **px4_options(scenario.vehicle))
    model.set_battery(scenario.battery)
    world = PadWorld(scenario, seed=seed)
    monitor = SafetyMonitor(SafetyRules.from_params(values), PAD)
    track = Track()
    healthy = PadStatus(0.0, mavlink.PANODOCK_PAD_HEALTH_HEALTHY, 0, 30.0, 0)
    sick = PadStatus(0.0, mavlink.PANODOCK_PAD_HEALTH_UNHEALTHY, mavlink.PANODOCK_PAD_FAULT_CAMERA_STALLED, 0.0, 0)
    frame, frame_at, status = None, None, None
    frame_seq = 0
    states = ["INIT"]
    setpoint = None
    t = 0.0

    def sample(t: float) -> None:
        people = world.truth(t)
        true_pos = model.true_position_ned
        world.note_vehicle(t, true_pos, mission.target_spot)  # the pad hears the reported spot
        monitor.sample(t, true_pos, model.true_velocity_ned, model.armed,
                       [(n, e) for _, n, e in people], not world.pad_sends(t) or not world.pad_healthy(t),
                       offboard=model.main_mode == MAIN_OFFBOARD)
        if record:
            track.t.append(t)
            track.vehicle.append(true_pos)
            track.people.append(people)
            track.state.append(mission.state.value)

    next_tick = next_pad = next_sample = next_status = 0.0
    steps = int(round(scenario.duration_s / PHYSICS_DT))
    for step in range(steps + 1):
        t = step * PHYSICS_DT
        model.step(t)
        for event in world.due_events(t):
            if event.action == "battery":
                model.set_battery(float(event.value))
            elif event.action == "pilot_mode":
                model.pilot_set_mode(t, int(event.value), 0)
        if t + 1e-9 >= next_pad:
            next_pad += PAD_DT
            persons = world.perceive(t)
            if world.pad_sends(t):
                latency = int(world.perception.latency_s * 1000)
                frame = PersonsFrame(1, frame_seq, int(t * 1000), latency, _quantized(persons))
                frame_seq = (frame_seq + 1) & 0xFFFF
                frame_at = t
                if t + 1e-9 >= next_status:
                    next_status = t + 1.0
                    base = healthy if world.pad_healthy(t) else sick
                    status = PadStatus(t, base.health, base.faults, base.rate_hz, latency)
        if t + 1e-9 >= next_tick:
            next_tick += TICK_DT
            pos = model.position_ned
            vehicle = VehicleSnapshot(t=t, connected=True, armed=model.armed, main_mode=model.main_mode,
                                      sub_mode=model.sub_mode, landed_state=model.landed_state,
                                      position=pos, velocity=model.velocity_ned,
                                      battery_remaining=min(max(model.battery_remaining, 0.0), 1.0),
                                      battery_low=battery_low(model.battery_charge_state))
            feed = judge_feed(t, frame, frame_at, status, feed_timeout_s=values["PDA_FEED_TMO"], pad_position=PAD)
            decision = mission.step(vehicle, feed)
            for request in decision.commands:
                command, params = MAV_COMMANDS[request.kind]
                params7 = tuple(params) + (0.0,) * (7 - len(params))
                result, _ = model.command_long(t, command, params7, source_component=191)
                mission.command_result(request.kind, result == mavlink.MAV_RESULT_ACCEPTED, t, f"result {result}")
            setpoint = decision.setpoint
            if setpoint is not None:
                mask, sp_pos, sp_vel, yaw = setpoint_fields(setpoint)
                model.set_position_target(t, mask, sp_pos, sp_vel, yaw)
            state = mission.state.value
            world.note_state(state, t)
            if state != states[-1]:
                states.append(state)
            if mission.outcome in ("landed", "pilot", "aborted") and monitor.settled(t):
                break
        if t + 1e-9 >= next_sample:
            next_sample += SAMPLE_DT
            sample(t)
    sample(t)  # the last instant too (a touchdown just before the mission ended)
    outcome = mission.outcome
    violations = list(monitor.violations)
    if outcome is None:
        violations.append(f"run ended in {mission.state.value} without a decision")
        outcome = "aborted"
    elif outcome == "aborted" and (monitor.airborne or model.armed):
        violations.append("mission aborted in the air")  # a refusal on the ground before take-off is safe
    return SimResult(scenario=scenario.name, outcome=outcome, touchdown=monitor.touchdown,
                     min_person_distance_at_touchdown=monitor.min_person_distance_at_touchdown,
                     states=states, violations=violations, sim_s=t, wall_s=0.0, pad=PAD,
                     target_spot=mission.target_spot, alpha=values["PDA_ALPHA"], r_scan=values["PDA_R_SCAN"],
                     r_search=values["PDA_R_SEARCH"], r_danger=values["PDA_R_DANGER"],
                     events=[e.to_json_dict() for e in mission.events], track=track)
