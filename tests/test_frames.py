"""Frames: image -> camera (paper eq. 1) -> pad (yaw) -> local NED and back, on known points."""

from __future__ import annotations

import math

import numpy as np
import pytest

from panodock.frames import (bearing_unit, camera_to_image, camera_to_pad, image_to_camera, local_to_pad,
                             localize, pad_to_camera, pad_to_local)


def test_eq1_uses_the_calibrated_centre():
    assert image_to_camera(300.0, 100.0, 310.0, 320.0) == (220.0, 10.0)
    assert camera_to_image(220.0, 10.0, 310.0, 320.0) == (300.0, 100.0)


def test_yaw_rotates_camera_axes_into_north_east():
    assert camera_to_pad(1.0, 0.0, 0.0) == (1.0, 0.0)
    n, e = camera_to_pad(1.0, 0.0, math.pi / 2)  # camera x axis points east
    assert n == pytest.approx(0.0, abs=1e-12) and e == pytest.approx(1.0)
    n, e = camera_to_pad(0.0, 1.0, math.pi / 2)
    assert n == pytest.approx(-1.0) and e == pytest.approx(0.0, abs=1e-12)


def test_round_trips_on_arrays():
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 640, 50), rng.uniform(0, 640, 50)
    for yaw in (0.0, 0.3, -2.0):
        xc, yc = image_to_camera(x, y, 321.5, 318.0)
        n, e = camera_to_pad(xc, yc, yaw)
        xc2, yc2 = pad_to_camera(n, e, yaw)
        x2, y2 = camera_to_image(xc2, yc2, 321.5, 318.0)
        np.testing.assert_allclose(x2, x)
        np.testing.assert_allclose(y2, y)
    ln, le = pad_to_local(1.0, 2.0, (10.0, -5.0, 0.3))
    assert (ln, le) == (11.0, -3.0) and local_to_pad(ln, le, (10.0, -5.0, 0.3)) == (1.0, 2.0)


def test_eq2_localizes_along_the_box_bearing():
    # a box straight above the centre in the image = camera +x = north with yaw 0
    assert localize(320.0, 20.0, 2.5, 320.0, 320.0, 0.0) == pytest.approx((2.5, 0.0))
    # a box to the left of the centre = camera +y; with yaw 90 deg that is south
    assert localize(20.0, 320.0, 3.0, 320.0, 320.0, math.pi / 2) == pytest.approx((-3.0, 0.0), abs=1e-12)
    assert bearing_unit(320.0, 320.0, 320.0, 320.0, 0.0) == (0.0, 0.0)  # no bearing at the centre
