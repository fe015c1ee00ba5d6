"""The scene renderer: where people land, what their labels say, occlusion, determinism."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from ground.synth.paths import Track
from ground.synth.people import PersonSpec, random_person
from ground.synth.renderer import RecordingRenderer, render_frames
from ground.synth.scene import RecordingPlan, plan_recording


def _person(track_id: int, height: float = 1.75) -> PersonSpec:
    spec = random_person(np.random.default_rng(track_id), track_id)
    return replace(spec, height_m=height, build=1.0)


def _still(track_id: int, north: float, east: float, pose: str = "standing", heading: float = 0.0,
           frames: int = 1) -> Track:
    t = np.arange(frames) / 10.0
    ones = np.ones(frames)
    return Track(track_id, t, north * ones, east * ones, heading * ones, (pose,) * frames, 0 * ones, 0 * ones)


def _plan(people: list[PersonSpec], tracks: list[Track], *, kind: str = "indoor", yaw: float = 0.0,
          size: int = 320) -> RecordingPlan:
    base = plan_recording("t", 5, tracks[0].t.size, size=(size, size), kind=kind, people=(0, 0),
                          distractors=False, jitter_calibration=False)
    look = replace(base.look, noise_sigma=0.0)
    return replace(base, people=tuple(people), tracks=tuple(tracks), props=(),
                   camera=base.camera.with_yaw(yaw), look=look, times=tracks[0].t)


def test_person_at_known_position_lands_at_expected_pixel_and_distance() -> None:
    plan = _plan([_person(1)], [_still(1, 2.0, 0.0)])
    cam = plan.camera
    (label,) = RecordingRenderer(plan).render(0).people
    assert label.distance == pytest.approx(2.0)
    assert (label.north, label.east) == pytest.approx((2.0, 0.0))
    assert label.visibility == 1.0 and label.pose == "standing" and label.height_m == 1.75
    cx, cy, w, h = label.box
    # due north with zero yaw: straight above the centre in the image, symmetric about u = cx
    assert cx * cam.width == pytest.approx(cam.cx, abs=1.0)
    assert cy * cam.height < cam.cy
    # the feet are the outer end of the box, the head the inner end
    feet_v = cam.project([2.0, 0.0, plan.camera_height], frame="pad")[1]
    head_v = cam.project([2.0, 0.0, plan.camera_height - 1.75], frame="pad")[1]
    top, bottom = (cy - h / 2) * cam.height, (cy + h / 2) * cam.height
    assert abs(top - feet_v) < 4.0
    assert abs(bottom - head_v) < 4.0


def test_box_centre_bearing_gives_the_pad_frame_direction_with_yaw() -> None:
    yaw = 1.1
    spots = [(1.5, 1.0), (-2.0, 2.5), (-1.0, -3.5), (3.0, -0.5)]
    people = [_person(i + 1) for i in range(len(spots))]
    tracks = [_still(i + 1, n, e) for i, (n, e) in enumerate(spots)]
    plan = _plan(people, tracks, yaw=yaw)
    frame = RecordingRenderer(plan).render(0)
    cam = plan.camera
    from panodock.frames import localize

    for label in frame.people:
        u, v = label.box[0] * cam.width, label.box[1] * cam.height
        bearing = cam.bearing([[u, v]], frame="pad")[0]
        err = math.remainder(bearing - math.atan2(label.east, label.north), 2 * math.pi)
        assert abs(err) < math.radians(4.0)
        # paper eq. 2 with the true distance puts the person back where they stand
        north, east = localize(u, v, label.distance, cam.cx, cam.cy, cam.yaw_rad)
        assert math.hypot(north - label.north, east - label.east) < 0.07 * label.distance


def test_nearer_person_hides_the_one_behind() -> None:
    people = [_person(1), _person(2)]
    tracks = [_still(1, 1.2, 0.0), _still(2, 3.0, 0.0)]
    frame = RecordingRenderer(_plan(people, tracks)).render(0)
    near, far = frame.people
    assert near.visibility == 1.0
    assert 0.0 <= far.visibility < 0.8
    assert near.visible_pixels > far.visible_pixels


def test_every_pose_renders_and_crouching_or_sitting_is_lower() -> None:
    areas = {}
    for pose in ("standing", "walking", "crouching", "sitting"):
        (label,) = RecordingRenderer(_plan([_person(1)], [_still(1, 2.5, 1.0, pose)])).render(0).people
        assert label.visible_pixels > 100 and label.pose == pose
        areas[pose] = label.box_full[3] * label.box_full[2]
    assert areas["crouching"] < areas["standing"]
    assert areas["sitting"] < areas["standing"]


@pytest.mark.parametrize("model, size", [("equidistant", (256, 256)), ("kannala_brandt", (288, 224))])
def test_labels_stay_inside_the_fisheye_circle(model: str, size: tuple[int, int]) -> None:
    plan = plan_recording("c", 11, 12, size=size, kind="outdoor", people=(4, 4), model=model)
    cam = plan.camera
    for frame in render_frames(plan):
        outside = ~cam.circle_mask()
        assert not frame.image[outside].any()
        for label in frame.people:
            if label.box is None:
                continue
            cx, cy, w, h = label.box
            assert cam.inside_circle([[cx * cam.width, cy * cam.height]])[0]
            assert 0.0 <= cx - w / 2 and cx + w / 2 <= 1.0 and 0.0 <= cy - h / 2 and cy + h / 2 <= 1.0
            pts = np.array([p for poly in label.outline for p in poly])
            r = np.hypot(pts[:, 0] - cam.cx, pts[:, 1] - cam.cy)
            assert r.max() <= cam.radius + 0.75  # outline runs along pixel edges
            # the box is the outline's bounds: outlines and boxes agree
            assert pts[:, 0].min() == pytest.approx((cx - w / 2) * cam.width)
            assert pts[:, 1].max() == pytest.approx((cy + h / 2) * cam.height)


def test_closer_people_get_larger_boxes_on_a_generated_set() -> None:
    dist, area = [], []
    for seed, kind in ((21, "indoor"), (22, "outdoor")):
        plan = plan_recording(f"d{seed}", seed, 25, size=(320, 320), kind=kind, people=(4, 4), distractors=False)
        for frame in render_frames(plan):
            for p in frame.people:
                if p.box is not None and p.visibility > 0.9 and p.pose in ("standing", "walking"):
                    dist.append(p.distance)
                    area.append(p.box[2] * p.box[3])
    dist_a, area_a = np.array(dist), np.array(area)
    assert dist_a.size > 80
    rank_d = np.argsort(np.argsort(dist_a))
    rank_a = np.argsort(np.argsort(area_a))
    spearman = np.corrcoef(rank_d, rank_a)[0, 1]
    assert spearman < -0.8
    near = np.median(area_a[dist_a < 2.0])
    far = np.median(area_a[dist_a > 4.0])
    assert near > 3 * far


def test_rendering_is_deterministic() -> None:
    plan = plan_recording("x", 3, 4, size=(160, 160), people=(3, 3))
    a = render_frames(plan)
    b = render_frames(plan_recording("x", 3, 4, size=(160, 160), people=(3, 3)))
    for fa, fb in zip(a, b):
        assert np.array_equal(fa.image, fb.image)
        assert fa.people == fb.people


def test_frames_outside_the_recording_are_refused() -> None:
    renderer = RecordingRenderer(plan_recording("x", 3, 2, size=(64, 64), people=(1, 1)))
    with pytest.raises(IndexError, match="outside"):
        renderer.render(2)


def test_bad_plan_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="scene kind"):
        plan_recording("x", 0, 2, kind="moon")
    with pytest.raises(ValueError, match="people"):
        plan_recording("x", 0, 2, people=(3, 1))
    with pytest.raises(ValueError, match="at least one frame"):
        plan_recording("x", 0, 0)


def test_sensor_noise_changes_from_frame_to_frame_only_when_enabled() -> None:
    still = _plan([_person(1)], [_still(1, 2.0, 1.0, frames=2)])
    a, b = render_frames(still)
    assert np.array_equal(a.image, b.image)  # noise off in _plan
    noisy = replace(still, look=replace(still.look, noise_sigma=4.0))
    c, d = render_frames(noisy)
    diff = c.image.astype(int) - d.image.astype(int)
    inside = still.camera.circle_mask()
    assert 3.0 < diff[inside].std() < 8.0  # two independent draws of sigma 4
    assert c.people == a.people  # noise never moves a label
