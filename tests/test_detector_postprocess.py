"""NMS, letterbox and decoding to original-image pixels (numpy only, no torch needed)."""

from __future__ import annotations

import numpy as np
import pytest

from ground.detector.inference.backends import BackendDetector
from ground.detector.inference.letterbox import fit, letterbox, to_tensor_layout
from ground.detector.inference.nms import batched_nms, iou_matrix, nms, xywh_to_xyxy, xyxy_to_xywh
from ground.detector.inference.postprocess import Detection, filter_predictions


def test_iou_matrix_exact():
    a = np.array([[0, 0, 10, 10], [0, 0, 0, 0]])
    b = np.array([[5, 0, 15, 10], [0, 0, 10, 10], [20, 20, 30, 30]])
    m = iou_matrix(a, b)
    assert m.shape == (2, 3)
    assert m[0].tolist() == [50 / 150, 1.0, 0.0]
    assert m[1].tolist() == [0.0, 0.0, 0.0]  # an empty box overlaps nothing


def test_nms_exact_on_hand_made_boxes():
    boxes = np.array([
        [0, 0, 10, 10],     # 0: score .9
        [1, 1, 11, 11],     # 1: IoU with 0 = 81/119 = .68 -> suppressed by 0
        [20, 20, 30, 30],   # 2: alone
        [21, 20, 31, 30],   # 3: IoU with 2 = 90/110 = .82 but a higher score -> suppresses 2
        [0, 0, 3, 1],       # 4: IoU with 5 exactly 0.5
        [1, 0, 4, 1],       # 5
    ], dtype=float)
    scores = np.array([0.9, 0.8, 0.6, 0.7, 0.5, 0.4])
    assert nms(boxes, scores, 0.45).tolist() == [0, 3, 4]
    assert nms(boxes, scores, 0.5).tolist() == [0, 3, 4, 5]   # IoU equal to the threshold is kept
    assert nms(boxes, scores, 0.7).tolist() == [0, 1, 3, 4, 5]  # by score; 2 still goes (.82)
    assert nms(np.zeros((0, 4)), np.zeros(0), 0.5).tolist() == []


def test_batched_nms_keeps_classes_apart():
    boxes = np.array([[0, 0, 10, 10], [0, 0, 10, 10], [1, 1, 11, 11], [100, 100, 110, 110]], dtype=float)
    scores = np.array([0.9, 0.95, 0.8, 0.3])
    classes = np.array([0, 1, 0, 1])
    assert batched_nms(boxes, scores, classes, 0.45).tolist() == [1, 0, 3]
    assert nms(boxes, scores, 0.45).tolist() == [1, 3]


def test_nms_rejects_bad_input():
    with pytest.raises(ValueError, match="boxes must be"):
        nms(np.zeros((3, 5)), np.zeros(3), 0.5)
    with pytest.raises(ValueError, match="scores must be"):
        nms(np.zeros((3, 4)), np.zeros(2), 0.5)
    with pytest.raises(ValueError, match="iou_threshold"):
        nms(np.zeros((3, 4)), np.zeros(3), 1.5)


def test_box_conversions_round_trip():
    b = np.array([[10.0, 20.0, 4.0, 6.0]])
    assert xywh_to_xyxy(b).tolist() == [[8.0, 17.0, 12.0, 23.0]]
    assert xyxy_to_xywh(xywh_to_xyxy(b)).tolist() == b.tolist()


def test_letterbox_round_trip_of_box_coordinates():
    lb = fit((300, 200), (128, 128))
    assert lb.scale == pytest.approx(128 / 300)
    assert (lb.pad_x, lb.pad_y) == (0.0, float((128 - round(200 * 128 / 300)) // 2))
    boxes = np.array([[0, 0, 300, 200], [12.5, 40.25, 100.0, 199.0]])
    assert np.allclose(lb.to_original(lb.to_input(boxes)), boxes, atol=1e-9)


def test_letterbox_pixels_land_where_the_boxes_say():
    img = np.zeros((200, 300, 3), dtype=np.uint8)
    img[50:150, 60:120] = 255  # x 60..120, y 50..150
    out, lb = letterbox(img, (160, 160))
    assert out.shape == (160, 160, 3)
    assert out[0, 0].tolist() == [114, 114, 114]  # padding
    ys, xs = np.where(out[:, :, 0] > 200)
    expected = lb.to_input(np.array([[60, 50, 120, 150]]))[0]
    assert abs(xs.min() - expected[0]) <= 1 and abs(xs.max() + 1 - expected[2]) <= 1
    assert abs(ys.min() - expected[1]) <= 1 and abs(ys.max() + 1 - expected[3]) <= 1
    batch = to_tensor_layout([out])
    assert batch.shape == (1, 3, 160, 160) and batch.dtype == np.float32
    with pytest.raises(ValueError, match="H, W, 3"):
        letterbox(np.zeros((10, 10), np.uint8), (32, 32))


def _pred(rows):
    """Decoded rows: cx, cy, w, h, objectness, class probabilities."""
    return np.array(rows, dtype=np.float32)


def test_filter_predictions_threshold_classes_and_nms():
    pred = _pred([
        [50, 50, 20, 40, 0.9, 0.9, 0.1],     # class 0, score .81
        [52, 50, 20, 40, 0.8, 0.9, 0.1],     # overlaps the first: suppressed
        [50, 50, 20, 40, 0.9, 0.2, 0.8],     # class 1 at the same place: kept (score .72)
        [10, 10, 4, 4, 0.3, 1.0, 0.0],       # score .3: under a 0.4 threshold
    ])
    rows = filter_predictions(pred, conf_threshold=0.4, iou_threshold=0.45)
    assert rows.shape == (2, 6)
    assert rows[:, 5].tolist() == [0, 1]
    assert np.allclose(rows[0, :5], [40, 30, 60, 70, 0.81])
    only0 = filter_predictions(pred, conf_threshold=0.4, iou_threshold=0.45, classes=(0,))
    assert only0[:, 5].tolist() == [0]
    assert filter_predictions(pred, conf_threshold=0.95, iou_threshold=0.45).shape == (0, 6)


class _FakeBackend:
    """Predicts one box covering input pixels (40..60, 30..70) whatever the image."""

    name = "fake"
    input_hw = (128, 128)

    def run(self, batch):
        assert batch.shape[1:] == (3, 128, 128)
        return np.repeat(_pred([[50, 50, 20, 40, 0.9, 0.9]])[None], batch.shape[0], axis=0)


def test_detector_returns_boxes_in_original_pixels():
    det = BackendDetector(_FakeBackend(), conf_threshold=0.4)
    img = np.zeros((64, 256, 3), dtype=np.uint8)  # scale 0.5, 48 rows of padding on top
    (d,) = det.detect(img)
    assert isinstance(d, Detection)
    # input y 30..70 -> (30 - 48) / 0.5 = -36 (clipped to 0) .. (70 - 48) / 0.5 = 44
    assert (d.x1, d.y1, d.x2, d.y2) == pytest.approx((80.0, 0.0, 120.0, 44.0))
    assert d.score == pytest.approx(0.81)
    assert d.normalised_xywh(256, 64)[0] == pytest.approx(100 / 256)
    assert det.detect_batch([]) == []
    with pytest.raises(ValueError, match="multiple of 32"):
        BackendDetector(_FakeBackend(), input_size=100)
