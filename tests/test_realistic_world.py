"""The realistic world's knobs (people at the spot and under the vehicle, occlusion bursts,
per-person bias, id churn, persistent phantoms, estimate drift, wind), the easy world kept exactly,
and the Monte Carlo report's keys and held-out seeds."""

from __future__ import annotations

import hashlib
import math
import random

import pytest

from panodock.harness.px4.dynamics import (ControlGains, MotionLimits, MotionSetpoint, PointMassBody,
                                           WindConfig, WindModel, acceleration_command, velocity_command)
from panodock.harness.px4.estimator import EstimatorNoise, PositionEstimator
from panodock.harness.sim.monte_carlo import EVAL_BASE, base_seed, run_monte_carlo, upper95
from panodock.harness.sim.pad_world import PadWorld
from panodock.harness.sim.random_scenarios import (ENTRY_M, WALK_IN_MPS, _arriving, persistent_scenario, random_scenario,
                                                   realistic_scenario)
from panodock.harness.sim.scenario import (REALISTIC_PERCEPTION, REALISTIC_VEHICLE, PersonPath, Scenario,
                                           ScenarioError, px4_options, scenario_from_dict)


def world(people, **perception):
    body = {"name": "w", "people": people, "perception": {"latency_s": 0.0, **perception}}
    return PadWorld(scenario_from_dict(body), seed=3)


def test_the_easy_world_is_what_it_was():
    # a fingerprint of 40 easy scenarios and 2 s of what the pad reports in each, taken before the
    # realistic world existed: the same scenarios and the same frames for the same seeds
    h = hashlib.sha256()
    for i in range(40):
        rs = (3 * 1_000_003 + i) & 0x7FFFFFFF
        s = random_scenario(random.Random(rs), i)
        h.update(repr((s.name, s.duration_s, sorted(s.params.items()), [(p.id, p.path, p.start_on) for p in s.people],
                       [tuple(vars(e).values()) for e in s.events],
                       [getattr(s.perception, k) for k in ("miss_rate", "miss_rate_far", "range_m", "distance_noise",
                                                           "bearing_noise_deg", "false_positive_rate", "latency_s",
                                                           "track_hold_s", "rate_hz")])).encode())
        w = PadWorld(s, seed=rs)
        for k in range(60):
            w.note_state("PRELANDING", 1.0)
            h.update(repr(w.perceive(k / 30.0)).encode())
    assert h.hexdigest() == "7d340f2080e71115c750a342e8222946c7b2a3d7290081028f2e3f21e9f89170"


def test_people_walk_to_the_reported_spot_and_under_the_vehicle():
    w = world([{"id": 1, "path": [[0, 4.0, 0.0]], "seek": "spot", "speed": 1.0, "start_on": "LANDING"},
               {"id": 2, "path": [[0, 0.0, 3.0]], "seek": "vehicle", "speed": 2.0, "seek_after_s": 1.0}])
    for k in range(31):  # 3 s at 10 Hz: the vehicle hovers at (1, 1), the air unit reports the spot (0.5, 0)
        t = 0.1 * k
        if k == 5:
            w.note_state("LANDING", t)
        w.note_vehicle(t, (1.0, 1.0, -2.0), (0.5, 0.0))
    (_, n1, e1), (_, n2, e2) = w.truth(3.0)
    assert (n1, e1) == pytest.approx((4.0 - 2.5, 0.0))  # 2.5 s at 1 m/s toward the spot
    assert (n2, e2) == pytest.approx((1.0, 1.0))  # reached the point under the vehicle and stays
    w.note_vehicle(5.5, (1.0, 1.0, -2.0), None)  # no spot reported: the pad is where it lands
    assert w.truth(5.5)[0][1:] == pytest.approx((0.0, 0.0))


def test_an_occlusion_burst_outlasts_the_track_hold():
    w = world([{"id": 1, "path": [[0, 2.0, 0.0]]}], occlusion_rate_hz=30.0, occlusion_min_s=2.0,
              occlusion_max_s=2.0, track_hold_s=0.5)
    frames = [w.perceive(k / 30.0) for k in range(60)]
    assert all(f == () for f in frames[1:])  # occluded from the first frame on, no track to hold


def test_a_persons_bias_persists_frame_after_frame():
    w = world([{"id": 1, "path": [[0, 3.0, 0.0]]}], distance_bias_std=0.3, bearing_bias_std_deg=15.0)
    seen = [w.perceive(k / 30.0)[0] for k in range(30)]
    assert len({(p.north, p.east) for p in seen}) == 1  # no white noise: the same wrong place each frame
    assert math.hypot(seen[0].north - 3.0, seen[0].east) > 0.01


def test_track_id_churn_leaves_the_old_track_held():
    w = world([{"id": 1, "path": [[0, 2.0, 0.0]]}], id_churn_rate_hz=30.0, track_hold_s=0.5)
    w.perceive(0.0)
    frame = w.perceive(1 / 30.0)
    assert len(frame) == 2 and {p.track_id for p in frame} >= {100}  # the new id and the held old one


def test_a_persistent_phantom_stays_put():
    w = world([], phantom_rate_hz=30.0, phantom_min_s=1.0, phantom_max_s=1.0)
    first = w.perceive(0.0)
    assert len(first) == 1 and first[0] in w.perceive(0.5)


def test_realism_knobs_parse_and_bad_ones_are_refused():
    s = scenario_from_dict({"name": "x", "vehicle": {"xy_bias_std": 0.8, "wind_speed": 5},
                            "perception": {"occlusion_rate_hz": 0.1}})
    assert s.vehicle.drifts and s.vehicle.windy and s.perception.occlusion_rate_hz == 0.1
    assert set(px4_options(s.vehicle)) == {"noise", "wind"} and px4_options(Scenario("y").vehicle) == {}
    with pytest.raises(ScenarioError, match="unknown vehicle keys"):
        scenario_from_dict({"name": "x", "vehicle": {"gps": 1}})
    with pytest.raises(ScenarioError, match="seek"):
        scenario_from_dict({"name": "x", "people": [{"path": [[0, 1, 1]], "seek": "pad"}]})


def test_realistic_presets_are_the_stated_magnitudes():
    # bearing: the paper's cosine similarity 0.92-0.96 means a total bearing sigma of about 20 deg
    total = math.hypot(REALISTIC_PERCEPTION.bearing_bias_std_deg, REALISTIC_PERCEPTION.bearing_noise_deg)
    assert 0.92 < math.exp(-math.radians(total) ** 2 / 2) < 0.96
    # horizontal estimate error 0.5-2 m (median to 95 %), vertical +-1 m (95 %)
    sigma = REALISTIC_VEHICLE.xy_bias_std
    assert 0.5 < sigma * math.sqrt(2 * math.log(2)) < 1.0 < sigma * math.sqrt(-2 * math.log(0.05)) < 2.0
    assert 1.96 * REALISTIC_VEHICLE.z_bias_std == pytest.approx(1.0, abs=0.05)


def test_realistic_scenarios_draw_crowds_runners_and_seekers():
    drawn = [realistic_scenario(random.Random(s), s) for s in range(200)]
    assert max(len(s.people) for s in drawn) == 20
    assert any(p.seek == "spot" for s in drawn for p in s.people)
    assert any(p.seek == "vehicle" for s in drawn for p in s.people)
    assert all(s.vehicle.drifts for s in drawn) and any(s.vehicle.wind_speed > 6 for s in drawn)
    assert realistic_scenario(random.Random(5), 5) == realistic_scenario(random.Random(5), 5)


def test_in_most_runs_the_people_arrive_after_take_off():
    drawn = [realistic_scenario(random.Random(s), s) for s in range(400)]
    crowded = [s for s in drawn if s.people]
    arriving = [s for s in crowded if all(p.absent_until_trigger for p in s.people)]
    about = [s for s in crowded if not any(p.absent_until_trigger for p in s.people)]
    assert len(arriving) + len(about) == len(crowded)  # a run is one or the other
    assert 0.6 < len(arriving) / len(crowded) < 0.8
    assert all(p.start_on != "start" for s in arriving for p in s.people)


def test_an_absent_person_steps_into_the_world_at_the_trigger_once_the_vehicle_is_up():
    person = PersonPath(1, ((0.0, 2.0, 0.0),), "PRELANDING", absent_until_trigger=True)
    world = PadWorld(Scenario(name="arrives", duration_s=30.0, people=(person, PersonPath(2, ((0.0, 4.0, 0.0),)))))
    assert world.truth(1.0) == [(2, 4.0, 0.0)]
    world.note_vehicle(2.0, (0.0, 0.0, -1.0), None)
    world.note_state("PRELANDING", 2.5)  # fired on the ground (a low battery during the take-off)
    assert world.truth(3.0) == [(2, 4.0, 0.0)]  # not beside the spinning props
    world.note_vehicle(4.0, (0.0, 0.0, -1.6), None)  # above 1.5 m
    assert world.truth(3.9) == [(2, 4.0, 0.0)] and world.truth(4.0) == [(1, 2.0, 0.0), (2, 4.0, 0.0)]
    later = PadWorld(Scenario(name="arrives", duration_s=30.0, people=(person,)))
    later.note_vehicle(1.0, (0.0, 0.0, -2.5), None)
    later.note_state("PRELANDING", 5.0)
    assert later.truth(4.9) == [] and later.truth(5.0) == [(1, 2.0, 0.0)]


def test_an_arriving_person_walks_in_from_the_cameras_edge():
    # found on a development seed: an arrival's path began 1.1 m from the pad, so at the trigger a
    # person stood 0.36 m from a vehicle 0.7 m up, out of nothing
    drawn = [realistic_scenario(random.Random(s), s) for s in range(300)]
    arrivals = [p for s in drawn for p in s.people if p.absent_until_trigger]
    assert arrivals and all(math.hypot(p.path[0][1], p.path[0][2]) >= ENTRY_M - 1e-9 for p in arrivals)
    near = _arriving(PersonPath(1, ((1.0, 0.6, -0.8), (5.0, 3.0, 0.0)), "RETREAT"))
    walk = (ENTRY_M - 1.0) / WALK_IN_MPS
    assert near.path == ((1.0, 0.6 * ENTRY_M, -0.8 * ENTRY_M), (1.0 + walk, 0.6, -0.8), (5.0 + walk, 3.0, 0.0))
    far = _arriving(PersonPath(2, ((0.0, 9.0, 0.0),), "start"))
    assert far.path == ((0.0, 9.0, 0.0),) and far.start_on == "PRELANDING" and far.absent_until_trigger


def test_a_seeker_gives_up_after_its_time_and_stands_there():
    seeker = PersonPath(1, ((0.0, 4.0, 0.0),), "start", "vehicle", 1.0, 0.0, seek_for_s=2.0)
    world = PadWorld(Scenario(name="follows", duration_s=30.0, people=(seeker,)))
    world.note_state("start", 0.0)
    for k in range(41):  # the vehicle hovers at (0, 0) for 4 s; 10 Hz
        world.note_vehicle(k / 10, (0.0, 0.0, -2.5), None)
    assert world.truth(4.0) == [(1, pytest.approx(2.1), 0.0)]  # walked 1.9 m (steps up to t=1.9 s), then stopped
    realistic = [realistic_scenario(random.Random(s), s) for s in range(60)]
    seekers = [p for s in realistic for p in s.people if p.seek]
    assert seekers and all(5.0 <= p.seek_for_s <= 60.0 for p in seekers)
    persistent = [persistent_scenario(random.Random(s), s) for s in range(60)]
    assert all(p.seek_for_s == math.inf for s in persistent for p in s.people)
    assert [len(s.people) for s in persistent] == [len(s.people) for s in realistic]


def test_gusts_push_and_the_integrator_takes_up_a_steady_wind():
    steady = WindModel(WindConfig(speed=5.0), random.Random(1))
    pushes = [steady.disturbance(0.01, (0.0, 0.0, 0.0), False) for _ in range(2000)]
    assert pushes[0][0] == pytest.approx(-0.35 * 5.0, rel=0.01) and abs(pushes[-1][0]) < 0.01
    gusty = WindModel(WindConfig(speed=5.0, gust_std=1.5), random.Random(1))
    late = [gusty.disturbance(0.01, (0.0, 0.0, 0.0), False)[1] for _ in range(3000)][1000:]
    assert max(abs(a) for a in late) > 0.1


def test_a_vehicle_holds_near_its_setpoint_in_gusty_wind():
    body = PointMassBody((0.0, 0.0, -3.0), wind=WindModel(WindConfig(speed=6.0, from_deg=90.0, gust_std=1.5),
                                                          random.Random(2)))
    gains, limits = ControlGains(), MotionLimits(5.0, 3.0, 1.0, 5.0, 4.0, 3.0)
    hold = MotionSetpoint(position=(0.0, 0.0, -3.0))
    offsets = []
    for _ in range(3000):
        accel = acceleration_command(body.velocity, velocity_command(body.position, hold, gains, limits),
                                     hold.acceleration, gains, limits)
        body.step(0.01, accel)
        offsets.append(math.hypot(body.position[0], body.position[1]))
    assert 0.05 < max(offsets[500:]) < 1.5  # gusts move it, the loop and the integrator hold it


def test_the_estimator_reports_its_accuracy_and_drifts_slowly():
    est = PositionEstimator(random.Random(4), EstimatorNoise(0.8, 60.0, 0.5, 30.0, 0.0, 0.0))
    assert est.horizontal_accuracy == pytest.approx(0.8 * math.sqrt(2))
    biases = []
    for _ in range(3000):
        est.update(0.01, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        biases.append(est.bias[0])
    assert max(abs(b1 - b0) for b0, b1 in zip(biases, biases[100:])) < 0.5  # < 0.5 m per second
    assert PositionEstimator(None).horizontal_accuracy == 0.0


def test_held_out_seeds_and_the_upper_bound():
    assert base_seed(3, "dev") == 3 and base_seed(3, "eval") == EVAL_BASE + 3
    with pytest.raises(ValueError):
        base_seed(EVAL_BASE + 3, "dev")
    assert upper95(0, 1000) == pytest.approx(0.002991, abs=1e-6)  # about 3/n
    assert upper95(6, 200) == pytest.approx(0.05835, abs=1e-5)  # exact binomial


def test_monte_carlo_report_keys():
    report = run_monte_carlo(2, seed=1, algorithm="both", workers=1, world="realistic", seeds="eval")
    for key in ("runs", "safety_violations", "safety_rate_upper95", "liveness_failures", "landed", "holding",
                "pilot", "by_rule", "wall_s", "violations", "violation_kinds"):
        assert key in report and key in report["paper"]
    assert report["world"] == "realistic" and report["base_seed"] == EVAL_BASE + 1 and report["runs"] == 2
