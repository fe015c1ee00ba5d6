"""People models and their paths: sizes, poses, where they may walk."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ground.synth.mesh import quad_corners, quad_normals, tessellate
from ground.synth.paths import WalkArea, random_track
from ground.synth.people import POSES, body_parts, random_person


def test_standing_person_is_as_tall_as_specified_and_stands_on_the_ground() -> None:
    spec = random_person(np.random.default_rng(0), 1)
    parts = body_parts(spec, 2.0, -1.0, 0.3, "standing", ground_down=0.1)
    vertices = tessellate(parts).reshape(-1, 3)
    top = 0.1 - vertices[:, 2].min()
    assert top == pytest.approx(spec.height_m, rel=0.03)
    assert vertices[:, 2].max() == pytest.approx(0.1, abs=0.01)  # soles on the floor
    centre = vertices[:, :2].mean(axis=0)
    assert np.hypot(*(centre - [2.0, -1.0])) < 0.15


@pytest.mark.parametrize("pose", POSES)
def test_every_pose_keeps_the_body_above_the_ground(pose: str) -> None:
    spec = random_person(np.random.default_rng(1), 1)
    for phase in np.linspace(0, 2 * math.pi, 7):
        parts = body_parts(spec, 0.0, 3.0, 1.0, pose, phase, ground_down=0.0)
        assert parts.b[parts.person][:, 2].max() <= 0.05  # down is positive: nothing sinks in
    head = tessellate(parts)[0].reshape(-1, 3)[:, 2].min()
    standing = tessellate(body_parts(spec, 0.0, 3.0, 1.0, "standing"))[0].reshape(-1, 3)[:, 2].min()
    if pose in ("crouching", "sitting"):
        assert -head < 0.85 * -standing


def test_quad_normals_point_out_of_the_surface() -> None:
    spec = random_person(np.random.default_rng(2), 1)
    parts = body_parts(spec, 1.0, 1.0, 0.0, "sitting")
    corners = quad_corners(tessellate(parts))
    centres, normals = quad_normals(corners)
    # outward: away from the part's axis segment
    a, b = parts.a[:, None, None, :], parts.b[:, None, None, :]
    d = b - a
    s = np.clip(np.einsum("...k,...k", centres - a, d) / np.maximum(np.einsum("...k,...k", d, d), 1e-12), 0, 1)
    outward = centres - (a + s[..., None] * d)
    dots = np.einsum("...k,...k", normals, outward)
    real = np.linalg.norm(normals, axis=-1) > 0
    assert np.mean(dots[real] > -1e-9) > 0.99


def test_tracks_stay_in_the_area_and_off_the_pad() -> None:
    area = WalkArea(-4.0, 3.0, -5.0, 4.0, r_min=0.6, r_max=4.5)
    times = np.arange(300) / 10.0
    poses = set()
    for seed in range(6):
        track = random_track(np.random.default_rng(seed), seed, times, area, 1.75, behaviour="wander")
        r = np.hypot(track.north, track.east)
        assert r.min() >= 0.6 * 0.98 and r.max() <= 4.5
        assert track.north.min() >= -4.0 and track.east.max() <= 4.0
        step = np.hypot(np.diff(track.north), np.diff(track.east))
        assert step.max() <= 1.6 * 0.1 + 1e-9  # never faster than a brisk walk
        poses |= set(track.pose)
    assert "walking" in poses and len(poses) >= 3
    still = random_track(np.random.default_rng(9), 1, times, area, 1.6, behaviour="stay")
    assert np.ptp(still.north) == 0 and set(still.speed) == {0.0}


def test_bad_track_and_area_arguments() -> None:
    with pytest.raises(ValueError, match="surround the camera"):
        WalkArea(1.0, 3.0, -1.0, 1.0)
    area = WalkArea(-3.0, 3.0, -3.0, 3.0)
    with pytest.raises(ValueError, match="increasing"):
        random_track(np.random.default_rng(0), 1, np.array([0.0, 0.0]), area, 1.7)
    with pytest.raises(ValueError, match="behaviour"):
        random_track(np.random.default_rng(0), 1, np.array([0.0]), area, 1.7, behaviour="fly")
    with pytest.raises(ValueError, match="pose"):
        body_parts(random_person(np.random.default_rng(0), 1), 0, 0, 0, "lying")
