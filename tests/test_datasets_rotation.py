"""Rotational augmentation: quarter turns and any angle keep boxes tight; positions turn along."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from ground.datasets.outlines import mask_outline
from ground.datasets.records import Box, ImageRecord, ObjectLabel
from ground.datasets.rotation import rotate_points, rotate_record, rotate_sample
from ground.synth.generate import SynthConfig, frame_record
from ground.synth.renderer import RecordingRenderer
from ground.synth.scene import plan_recording

W = H = 200
CENTRE = (100.0, 100.0)


def _blob() -> np.ndarray:
    """An irregular, non-convex mask near the rim of a 200 x 200 circle."""
    mask = np.zeros((H, W), np.uint8)
    pts = np.array([[150, 40], [175, 70], [160, 75], [185, 120], [140, 95], [150, 70]], np.int32)
    cv2.fillPoly(mask, [pts], 1)
    cv2.circle(mask, (130, 52), 9, 1, -1)
    return mask.astype(bool)


def _box_of_mask(mask: np.ndarray) -> tuple[float, float, float, float]:
    rows, cols = np.nonzero(mask)
    return (cols.min(), rows.min(), cols.max() + 1.0, rows.max() + 1.0)


def _record(mask: np.ndarray, with_outline: bool = True) -> ImageRecord:
    x0, y0, x1, y1 = _box_of_mask(mask)
    obj = ObjectLabel(box=Box.from_pixels_xyxy(x0, y0, x1, y1, W, H), north=2.0, east=0.5,
                      outline=mask_outline(mask) if with_outline else ())
    return ImageRecord("images/train/a.png", W, H, (obj,))


@pytest.mark.parametrize("k", [1, 2, 3])
def test_quarter_turns_give_exactly_the_box_of_the_turned_mask(k: int) -> None:
    mask = _blob()
    image = np.dstack([mask * 255] * 3).astype(np.uint8)
    turned_image, turned = rotate_sample(image, _record(mask), 90.0 * k)
    turned_mask = np.rot90(mask, k)
    assert np.array_equal(turned_image[..., 0] > 0, turned_mask)
    want = Box.from_pixels_xyxy(*_box_of_mask(turned_mask), W, H)
    assert turned.objects[0].box.as_tuple() == pytest.approx(want.as_tuple(), abs=1e-12)
    assert turned.file_name == f"images/train/a_rot{90 * k}.png"


@pytest.mark.parametrize("angle", [17.0, 45.0, 133.3, -61.0, 90.0])
def test_any_angle_gives_the_tight_box_of_the_turned_pixels(angle: float) -> None:
    mask = _blob()
    turned = rotate_record(_record(mask), angle, centre=CENTRE).objects[0].box
    # the exact answer: the bounds of every turned corner of every mask pixel
    rows, cols = np.nonzero(mask)
    corners = np.concatenate([np.stack([cols + dx, rows + dy], axis=1) for dx in (0, 1) for dy in (0, 1)])
    pts = rotate_points(corners.astype(float), angle, CENTRE)
    exact = Box.from_pixels_xyxy(pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max(), W, H)
    assert turned.as_tuple() == pytest.approx(exact.as_tuple(), abs=1e-9)
    # and it agrees with rasterising the turned image, within a pixel
    m = cv2.getRotationMatrix2D((CENTRE[0] - 0.5, CENTRE[1] - 0.5), angle, 1.0)
    raster = cv2.warpAffine(mask.astype(np.uint8), m, (W, H), flags=cv2.INTER_NEAREST) > 0
    rx0, ry0, rx1, ry1 = _box_of_mask(raster)
    tx0, ty0, tx1, ty1 = turned.to_pixels_xyxy(W, H)
    assert max(abs(rx0 - tx0), abs(ry0 - ty0), abs(rx1 - tx1), abs(ry1 - ty1)) <= 2.0  # corner reach + sampling


def test_turning_the_old_box_corners_would_inflate_it() -> None:
    mask = _blob()
    rec = _record(mask)
    tight = rotate_record(rec, 45.0, centre=CENTRE).objects[0].box
    x0, y0, x1, y1 = rec.objects[0].box.to_pixels_xyxy(W, H)
    pts = rotate_points(np.array([[x0, y0], [x1, y0], [x0, y1], [x1, y1]]), 45.0, CENTRE)
    naive_area = np.ptp(pts[:, 0]) * np.ptp(pts[:, 1]) / (W * H)
    assert tight.area < 0.8 * naive_area


def test_without_an_outline_the_inscribed_ellipse_is_used() -> None:
    rec = _record(_blob(), with_outline=False)
    box = rec.objects[0].box
    quarter = rotate_record(rec, 90.0, centre=CENTRE).objects[0].box
    assert (quarter.w, quarter.h) == pytest.approx((box.h, box.w))
    assert (quarter.cx, quarter.cy) == pytest.approx((box.cy, 1.0 - box.cx))
    tilted = rotate_record(rec, 45.0, centre=CENTRE).objects[0].box
    a, b = box.w * W / 2, box.h * H / 2
    assert tilted.w * W == pytest.approx(2 * math.sqrt((a * a + b * b) / 2))


def test_positions_turn_with_the_image_so_localisation_still_agrees() -> None:
    plan = plan_recording("rot", 8, 1, size=(320, 320), kind="indoor", people=(4, 4), distractors=False)
    frame = RecordingRenderer(plan).render(0)
    record = frame_record(frame, "images/train/x.jpg", "train", SynthConfig(frames=1, recordings=1, test_recordings=0))
    cam = plan.camera
    assert record.objects
    for angle in (90.0, 37.0, 250.0):
        _, turned = rotate_sample(frame.image, record, angle, centre=(cam.cx, cam.cy))
        for obj in turned.objects:
            if obj.visibility < 0.9:
                continue
            bearing = cam.bearing([[obj.box.cx * cam.width, obj.box.cy * cam.height]], frame="pad")[0]
            err = math.remainder(bearing - math.atan2(obj.east, obj.north), 2 * math.pi)
            assert abs(err) < math.radians(5.0)
            assert math.hypot(obj.north, obj.east) == pytest.approx(obj.distance)


def test_image_and_label_sizes_must_agree() -> None:
    with pytest.raises(ValueError, match="labels are for 200x200 but the image is 100x100"):
        rotate_sample(np.zeros((100, 100, 3), np.uint8), _record(_blob()), 90.0)
