"""COCO AP split near / far at area 0.0135 (near = larger boxes), recall, table, full evaluation."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

pytest.importorskip("pycocotools")

from ground.datasets.records import Box, ImageRecord, ObjectLabel  # noqa: E402
from ground.detector.evaluation.evaluate import (FAR_UPPER, NEAR_AREA, APSet, EvalReport,  # noqa: E402
                                                 SetResult, coco_ap, coco_ground_truth, evaluate,
                                                 format_table, is_near, recall_at_threshold)


def test_near_is_the_larger_boxes():
    assert NEAR_AREA == 0.0135
    assert bool(is_near(0.0135)) and bool(is_near(0.2))
    assert not bool(is_near(FAR_UPPER)) and not bool(is_near(0.001))
    assert FAR_UPPER < NEAR_AREA


def _rec(name: str, boxes: list[tuple[float, float, float, float]], size: int = 100) -> ImageRecord:
    objs = tuple(ObjectLabel(Box.from_pixels_xyxy(*b, size, size)) for b in boxes)
    return ImageRecord(name, size, size, objs)


def _rows(boxes, score=0.9):
    return np.array([[*b, score, 0] for b in boxes], dtype=float).reshape(-1, 6)


NEAR_BOX = (10, 10, 30, 30)     # 400 px of 10 000: area 0.04 -> near
FAR_BOX = (60, 60, 70, 70)      # 100 px: area 0.01 -> far
EDGE_BOX = (0, 80, 27, 85)      # 135 px: area exactly 0.0135 -> near


def test_coco_ap_split_by_area():
    recs = [_rec("a.png", [NEAR_BOX, FAR_BOX])]
    gt = coco_ground_truth(recs, ["person"])
    assert [a["area"] for a in gt["annotations"]] == pytest.approx([0.04, 0.01])
    aps, curves = coco_ap(gt, [_rows([NEAR_BOX])])      # the near person only
    assert [aps["near"].ap, aps["near"].ap50, aps["near"].ap75] == pytest.approx([1.0, 1.0, 1.0])
    assert aps["far"] == APSet(0.0, 0.0, 0.0)
    # all: precision 1 up to recall 0.5, then nothing: 51 of COCO's 101 recall points
    assert aps["all"].ap == pytest.approx(51 / 101)
    aps, _ = coco_ap(gt, [_rows([FAR_BOX])])           # the far person only
    assert aps["near"].ap == 0.0 and aps["far"].ap == pytest.approx(1.0)
    assert set(curves) == {"all", "near", "far"}


def test_box_on_the_threshold_counts_as_near():
    recs = [_rec("a.png", [EDGE_BOX])]
    assert recs[0].objects[0].box.area == pytest.approx(0.0135)
    aps, _ = coco_ap(coco_ground_truth(recs, ["person"]), [_rows([EDGE_BOX])])
    assert aps["near"].ap == pytest.approx(1.0)
    assert np.isnan(aps["far"].ap)  # no far people at all


def test_recall_at_threshold_greedy():
    recs = [_rec("a.png", [NEAR_BOX, FAR_BOX]), _rec("b.png", [NEAR_BOX])]
    shifted = (12, 10, 32, 30)  # IoU 360/440 with NEAR_BOX
    rows = [_rows([shifted, (80, 0, 90, 10)]), _rows([])]
    near_r, far_r, prec, n_near, n_far = recall_at_threshold(recs, rows)
    assert (near_r, far_r, prec, n_near, n_far) == (0.5, 0.0, 0.5, 2, 1)


def test_table_markdown_and_json():
    ap = APSet(0.5, 0.75, 0.25)
    s = SetResult("unaugmented", 3, 2, 1, ap, ap, APSet(float("nan"), float("nan"), float("nan")), 1.0, 0.5, 0.9)
    rep = EvalReport("tiny", 0.4, 0.45, (s,))
    md = format_table([rep])
    assert md.splitlines()[0].startswith("| Model | AP^all | AP^N | AP^N_50 | AP^N_75 | AP^F |")
    assert "| tiny | 0.500 | 0.500 | 0.750 | 0.250 | n/a | n/a | n/a | 1.000 |" in md
    data = json.loads(rep.to_json())
    assert data["sets"][0]["near"]["ap50"] == 0.75 and data["sets"][0]["far"]["ap"] is None


def _blob_predictor(images):
    """Finds the white rectangles exactly: a perfect detector for these images."""
    out = []
    for im in images:
        mask = (im[:, :, 0] > 128).astype(np.uint8)
        n, _, stats, _ = cv2.connectedComponentsWithStats(mask)
        boxes = [(x, y, x + w, y + h) for x, y, w, h, _ in stats[1:]]
        rows = _rows(boxes)
        out.append((rows, rows))
    return out


def test_evaluate_plain_and_rotated_sets(tmp_path):
    recs = []
    for i, boxes in enumerate([[NEAR_BOX, FAR_BOX], [(40, 20, 80, 50)], [FAR_BOX]]):
        img = np.zeros((100, 100, 3), np.uint8)
        for x1, y1, x2, y2 in boxes:
            img[y1:y2, x1:x2] = 255
        cv2.imwrite(str(tmp_path / f"{i}.png"), img)
        recs.append(_rec(f"{i}.png", boxes))
    report, curves = evaluate(_blob_predictor, recs, str(tmp_path), ["person"], model_name="blobs")
    plain, augmented = report.sets
    assert (plain.name, plain.images, plain.near_people, plain.far_people) == ("unaugmented", 3, 2, 2)
    assert augmented.images == 12 and augmented.near_people == 8
    for s in report.sets:
        assert s.all.ap == pytest.approx(1.0) and s.near.ap == pytest.approx(1.0) and s.far.ap == pytest.approx(1.0)
        assert s.near_recall == 1.0 and s.precision == 1.0
    assert "blobs" in report.to_markdown()
    with pytest.raises(ValueError, match="no test images"):
        evaluate(_blob_predictor, [], str(tmp_path), ["person"])
