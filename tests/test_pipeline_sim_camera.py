"""The closed loop's camera perception: rendered frames through the pipeline's stages, with the
interface of PadWorld.perceive, and a lockstep closed-loop run that lands away from a person."""

from __future__ import annotations

import dataclasses
import math

import pytest

from panodock.harness.sim.camera import CameraPerception
from panodock.harness.sim.pad_world import PadWorld
from panodock.harness.sim.scenario import PersonPath, load_scenario


def test_perceive_reports_the_worlds_people_where_they_are():
    # the paper's two-people setting with both people already where they stand (the scenario lets
    # them arrive after the take-off)
    people = (PersonPath(1, ((0.0, 0.9, 0.0),)), PersonPath(2, ((0.0, 0.0, 2.5),)))
    world = PadWorld(dataclasses.replace(load_scenario("two_people_alpha"), people=people), seed=1)
    camera = CameraPerception(world, seed=1, size=(320, 320))
    for k in range(6):
        persons = camera.perceive(k / 30)
    truth = {pid: (n, e) for pid, n, e in world.truth(5 / 30 - world.perception.latency_s)}
    assert len(persons) == len(truth) == 2
    assert sorted(p.track_id for p in persons) == [1, 2]
    for p in persons:  # each reported person is near one true person (the pipeline's own errors)
        assert min(math.hypot(p.north - n, p.east - e) for n, e in truth.values()) < 0.6
    assert camera.last is not None and len(camera.last.boxes) == 2


def test_a_slower_pipeline_repeats_its_newest_result():
    world = PadWorld(load_scenario("person_stays"), seed=0)
    camera = CameraPerception(world, size=(256, 256), rate_hz=10.0)
    first = camera.perceive(0.0)
    assert camera.perceive(0.05) is first and camera.last.seq == 0
    camera.perceive(0.1)
    assert camera.last.seq == 1
    with pytest.raises(ValueError):
        CameraPerception(world, rate_hz=0.0)
    with pytest.raises(ValueError, match="'oracle', 'yolo' or a FrameDetector"):
        CameraPerception(world, detector="ssd")


def test_the_shipped_network_sees_the_person_in_a_rendered_frame():
    world = PadWorld(load_scenario("person_stays"), seed=0)
    camera = CameraPerception(world, seed=2, size=(320, 320), detector="yolo")
    assert camera.processor.detector.name == "yolo/onnx"
    frame = camera.render(20.0)
    (label,) = frame.truth
    cx, cy, w, h = (v * 320 for v in label.box)  # normalised centre and size
    ref = (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
    boxes = camera.processor.detect(frame)
    best = max(boxes, key=lambda b: _iou(b, ref))
    assert _iou(best, ref) > 0.5 and best.score >= 0.4


def _iou(box, ref) -> float:
    x1, y1, x2, y2 = max(box.x1, ref[0]), max(box.y1, ref[1]), min(box.x2, ref[2]), min(box.y2, ref[3])
    inter = max(0.0, x2 - x1) * max(0.0, y2 - y1)
    union = (box.x2 - box.x1) * (box.y2 - box.y1) + (ref[2] - ref[0]) * (ref[3] - ref[1]) - inter
    return inter / union if union > 0 else 0.0


def test_closed_loop_with_camera_perception_lands_away_from_the_person():
    from air.mission import Mission
    from panodock.harness.sim.lockstep_loop import run_lockstep

    def camera(world: PadWorld):
        return CameraPerception(world, seed=0, size=(256, 256), rate_hz=10.0).perceive

    result = run_lockstep(load_scenario("person_stays"), seed=0, mission_factory=Mission, perception=camera)
    assert result.outcome == "landed" and result.violations == []
    assert "EMERGENCY_LANDING" in result.states
    assert result.min_person_distance_at_touchdown >= 0.5  # r_d
