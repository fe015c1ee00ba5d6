"""The fisheye camera model: round trips, frames, known pixels, OpenCV interop, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from panodock.fisheye import KANNALA_BRANDT, FisheyeCamera

KB = (0.03, -0.004, 0.0005, -0.0001)


def _cameras() -> list[FisheyeCamera]:
    return [
        FisheyeCamera.centred(640, 640),
        FisheyeCamera.centred(640, 480, fov_deg=195.0, yaw_rad=0.7, cx=322.5, cy=238.0, radius=236.0),
        FisheyeCamera.centred(640, 640, model=KANNALA_BRANDT, k=KB),
        FisheyeCamera.centred(800, 800, model=KANNALA_BRANDT, k=(-0.02, 0.001, 0.0, 0.0), fov_deg=235.0, yaw_rad=-2.0),
    ]


@pytest.mark.parametrize("camera", _cameras(), ids=lambda c: f"{c.model}-{c.fov_deg}")
def test_pixel_ray_pixel_round_trip(camera: FisheyeCamera) -> None:
    rng = np.random.default_rng(1)
    r = camera.radius * np.sqrt(rng.uniform(0, 1, 500))
    a = rng.uniform(-math.pi, math.pi, 500)
    pixels = np.stack([camera.cx + r * np.cos(a), camera.cy + r * np.sin(a)], axis=1)
    pixels = np.vstack([pixels, [[camera.cx, camera.cy]]])
    for frame in ("camera", "pad"):
        rays = camera.unproject(pixels, frame=frame)
        np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0, atol=1e-12)
        np.testing.assert_allclose(camera.project(rays, frame=frame), pixels, atol=1e-7)


@pytest.mark.parametrize("camera", _cameras(), ids=lambda c: f"{c.model}-{c.fov_deg}")
def test_ray_pixel_ray_round_trip_including_beyond_the_field_of_view(camera: FisheyeCamera) -> None:
    rng = np.random.default_rng(2)
    rays = rng.normal(size=(500, 3))
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    back = camera.unproject(camera.project(rays * 3.7))
    np.testing.assert_allclose(back, rays, atol=1e-7)
    inside = camera.in_fov(rays)
    assert np.array_equal(camera.inside_circle(camera.project(rays)), inside)


def test_equidistant_radius_is_linear_in_the_angle() -> None:
    cam = FisheyeCamera.centred(640, 640, fov_deg=220.0)
    f = 320.0 / math.radians(110.0)
    assert cam.focal == pytest.approx(f)
    # straight up lands on the centre; the horizon 90 degrees out
    np.testing.assert_allclose(cam.project([0.0, 0.0, -1.0]), [320.0, 320.0])
    np.testing.assert_allclose(cam.radial(math.pi / 2), f * math.pi / 2)
    np.testing.assert_allclose(cam.radial(cam.theta_max), 320.0)


def test_axes_follow_the_paper_eq1() -> None:
    cam = FisheyeCamera.centred(640, 640)
    horizon = cam.radial(math.pi / 2)
    # +x_cam (image up), +y_cam (image left), on the horizon
    np.testing.assert_allclose(cam.project([1.0, 0.0, 0.0]), [320.0, 320.0 - horizon])
    np.testing.assert_allclose(cam.project([0.0, 1.0, 0.0]), [320.0 - horizon, 320.0])
    # x_cam = -(v - cy), y_cam = -(u - cx): the bearing of a pixel is atan2(y_cam, x_cam)
    assert cam.bearing([[320.0, 100.0]], frame="camera")[0] == pytest.approx(0.0)
    assert cam.bearing([[100.0, 320.0]], frame="camera")[0] == pytest.approx(math.pi / 2)


def test_yaw_rotates_camera_axes_clockwise_seen_from_above() -> None:
    cam = FisheyeCamera.centred(640, 640, yaw_rad=math.pi / 2)
    # camera x points east: north = cos(yaw) x - sin(yaw) y = -y, east = x
    np.testing.assert_allclose(cam.camera_to_pad([1.0, 0.0, 0.5]), [0.0, 1.0, 0.5], atol=1e-12)
    np.testing.assert_allclose(cam.camera_to_pad([0.0, 1.0, 0.0]), [-1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(cam.pad_to_camera(cam.camera_to_pad([0.3, -2.0, 1.0])), [0.3, -2.0, 1.0])
    # something due east is in front of the camera's x axis: image up
    u, v = cam.project([0.0, 3.0, -1.0], frame="pad")
    assert u == pytest.approx(320.0) and v < 320.0
    assert cam.bearing([[u, v]], frame="pad")[0] == pytest.approx(math.pi / 2)


def test_person_at_a_known_position_lands_at_the_expected_pixel() -> None:
    cam = FisheyeCamera.centred(640, 640, fov_deg=220.0)
    # feet 2 m north of a camera 0.1 m above the ground, head 1.7 m up
    feet = np.array([2.0, 0.0, 0.1])
    head = np.array([2.0, 0.0, -1.6])
    f = 320.0 / math.radians(110.0)
    (fu, fv), (hu, hv) = cam.project(np.stack([feet, head]), frame="pad")
    assert fu == pytest.approx(320.0) and hu == pytest.approx(320.0)
    assert fv == pytest.approx(320.0 - f * (math.pi / 2 + math.atan2(0.1, 2.0)))
    assert hv == pytest.approx(320.0 - f * math.atan2(2.0, 1.6))
    assert cam.in_fov(feet) and cam.in_fov(head)


def test_kannala_brandt_matches_the_polynomial_and_opencv_parameters() -> None:
    cam = FisheyeCamera.centred(640, 640, model=KANNALA_BRANDT, k=KB, fov_deg=200.0)
    theta = 0.8
    k1, k2, k3, k4 = KB
    expect = cam.focal * theta * (1 + k1 * theta**2 + k2 * theta**4 + k3 * theta**6 + k4 * theta**8)
    assert cam.radial(theta) == pytest.approx(expect)
    kmat, dist = cam.to_opencv()
    again = FisheyeCamera.from_opencv(kmat, dist, 640, 640, fov_deg=200.0)
    assert again.radius == pytest.approx(cam.radius)
    assert (again.cx, again.cy) == pytest.approx((cam.cx, cam.cy))


def test_kannala_brandt_agrees_with_cv2_fisheye_within_90_degrees() -> None:
    cv2 = pytest.importorskip("cv2")
    cam = FisheyeCamera.centred(640, 640, model=KANNALA_BRANDT, k=KB, fov_deg=200.0)
    kmat, dist = cam.to_opencv()
    rng = np.random.default_rng(3)
    pts = np.column_stack([rng.uniform(-1, 1, (50, 2)), np.ones(50)])  # in front of an OpenCV camera
    ours_cam = np.column_stack([-pts[:, 1], -pts[:, 0], -pts[:, 2]])  # OpenCV (x right, y down, z fwd)
    theirs, _ = cv2.fisheye.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), kmat, dist)
    np.testing.assert_allclose(cam.project(ours_cam), theirs.reshape(-1, 2) + 0.5, atol=1e-6)


def test_dict_round_trip() -> None:
    for cam in _cameras():
        assert FisheyeCamera.from_dict(cam.to_dict()) == cam


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"radius": -1.0}, "radius"),
        ({"fov_deg": 400.0}, "field of view"),
        ({"model": "pinhole"}, "unknown fisheye model"),
        ({"model": KANNALA_BRANDT, "k": (-0.5, 0.0, 0.0, 0.0)}, "does not grow"),
        ({"k": (0.0, 0.0)}, "four finite"),
    ],
)
def test_bad_calibration_is_refused(kwargs: dict[str, object], message: str) -> None:
    base: dict[str, object] = {"width": 640, "height": 640, "cx": 320.0, "cy": 320.0, "radius": 320.0}
    base.update(kwargs)
    with pytest.raises(ValueError, match=message):
        FisheyeCamera(**base)  # type: ignore[arg-type]


def test_bad_point_shapes_are_refused() -> None:
    cam = FisheyeCamera.centred()
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        cam.project([1.0, 2.0])
    with pytest.raises(ValueError, match=r"\(\.\.\., 2\)"):
        cam.unproject([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="frame"):
        cam.project([1.0, 2.0, 3.0], frame="world")  # type: ignore[arg-type]


def test_circle_mask_counts_pixels_inside() -> None:
    cam = FisheyeCamera.centred(64, 64)
    mask = cam.circle_mask()
    assert mask.shape == (64, 64)
    assert not mask[0, 0] and mask[32, 32]
    assert abs(int(mask.sum()) - math.pi * 32**2) < 64


def test_agrees_with_the_2d_frames_of_the_ground_unit() -> None:
    from panodock import frames

    cam = FisheyeCamera.centred(640, 480, yaw_rad=0.9, cx=318.0, cy=244.5, radius=230.0)
    rng = np.random.default_rng(4)
    pixels = rng.uniform(100, 380, size=(40, 2))
    ours = cam.unproject(pixels, frame="pad")[:, :2]
    ours /= np.linalg.norm(ours, axis=1, keepdims=True)
    north, east = frames.bearing_unit(pixels[:, 0], pixels[:, 1], cam.cx, cam.cy, cam.yaw_rad)
    np.testing.assert_allclose(ours, np.stack([north, east], axis=1), atol=1e-12)
