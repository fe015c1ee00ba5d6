"""The renderer draws the drone only in scenes that have one, at its true pose, with true labels."""

from __future__ import annotations

import hashlib
from dataclasses import replace

import numpy as np
import pytest

from ground.synth.drone_scene import plan_drone_recording
from ground.synth.renderer import RecordingRenderer, render_frames
from ground.synth.scene import plan_recording


def test_scenes_without_a_drone_render_the_bytes_they_rendered_before_the_drone_existed():
    h = hashlib.sha256()
    for seed, kind in ((3, "outdoor"), (4, "indoor")):
        frames = render_frames(plan_recording("r", seed, 3, size=(96, 96), kind=kind, people=(2, 3)))
        assert all(f.drone is None for f in frames)
        for f in frames:
            h.update(f.image.tobytes())
            h.update(repr(f.people).encode())
    # the digest of the renderer before drones were added (same numpy and OpenCV as constraints.txt)
    assert h.hexdigest() == "6f43ae322d6cd0f0725fc5ec54dc242b7bb2e2a565b7eca005445fdc2c19548e"


def test_adding_a_drone_changes_only_the_pixels_around_it():
    plan = plan_drone_recording("d", 11, 2, heights=(3.0, 3.5), kind="outdoor", people=(0, 0), size=(320, 320))
    with_drone = RecordingRenderer(plan).render(1)
    without = RecordingRenderer(replace(plan, drone=None)).render(1)
    d = with_drone.drone
    assert d is not None and without.drone is None
    changed = np.any(with_drone.image != without.image, axis=2)
    rows, cols = np.nonzero(changed)
    assert changed.any()
    cx, cy, w, h = d.box_full
    assert cols.min() >= (cx - w) * 320 - 4 and cols.max() <= (cx + w) * 320 + 4
    assert rows.min() >= (cy - h) * 320 - 4 and rows.max() <= (cy + h) * 320 + 4


def test_drone_label_is_the_true_pose_and_its_box_holds_the_beacon():
    plan = plan_drone_recording("d", 12, 3, heights=(2.0, 2.5), kind="indoor", people=(0, 0))
    frame = RecordingRenderer(plan).render(2)
    d = frame.drone
    track = plan.drone.track
    assert (d.north, d.east, d.down) == (track.north[2], track.east[2], track.down[2])
    assert d.height_m == pytest.approx(plan.camera_height - track.down[2]) and 2.0 <= d.height_m <= 2.5
    u, v = plan.camera.project(np.array([d.north, d.east, d.down]), frame="pad")
    assert d.beacon_pixel == pytest.approx((u, v))
    cx, cy, w, h = d.box
    assert abs(u / 640 - cx) <= w / 2 and abs(v / 640 - cy) <= h / 2
    assert d.visibility == 1.0 and d.beacon_visibility == 1.0
    # the beacon is a bright green spot at its pixel
    b, g, r = (int(x) for x in frame.image[int(v), int(u)])
    assert g >= 230 and g - max(r, b) >= 45


def test_glare_brightens_the_frame_around_the_sun_only_when_asked():
    base = plan_drone_recording("s", 13, 1, kind="outdoor", sun_near_drone=True, people=(0, 0), size=(320, 320))
    glare = replace(base, drone=replace(base.drone, glare=1.0))
    a = RecordingRenderer(base).render(0).image.astype(int)
    b = RecordingRenderer(glare).render(0).image.astype(int)
    assert (b - a).min() >= 0 and (b - a).max() > 50
