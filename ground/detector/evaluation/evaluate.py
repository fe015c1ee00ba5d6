"""COCO AP split into near and far people, on the plain and the rotation-augmented test set.

Near and far follow the paper's split at normalised box area 0.0135, with its two inequalities
put the right way round (near people have the larger boxes, as its own table shows):

* near: ``w * h >= 0.0135 * W * H``;   far: ``w * h < 0.0135 * W * H``.

AP, AP50 and AP75 come from pycocotools (max 100 detections per image), with every box's COCO
``area`` set to its normalised area so that one area range serves images of any size. The
augmented set is the test set plus its copies turned 90, 180 and 270 degrees about the fisheye
centre. Near-person recall at the operating confidence threshold (IoU >= 0.5, greedy by score)
is the number that matters for landing safety.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ground.datasets.records import ImageRecord
from ground.detector.inference.nms import iou_matrix

NEAR_AREA = 0.0135
FAR_UPPER = float(np.nextafter(NEAR_AREA, 0.0))  # far is strictly below the threshold
AREA_RANGES = {"all": (0.0, 1e10), "near": (NEAR_AREA, 1e10), "far": (0.0, FAR_UPPER)}
ROTATIONS = (90.0, 180.0, 270.0)

Rows = NDArray[np.float64]  # (n, 6): x1, y1, x2, y2, score, class, original pixels
Predictor = Callable[[list[NDArray[np.uint8]]], list[tuple[Rows, Rows]]]


def is_near(normalised_area: float | NDArray[np.floating]) -> Any:
    """Near people have the larger boxes: ``area >= 0.0135`` (of the image)."""
    return np.asarray(normalised_area) >= NEAR_AREA


@dataclass(frozen=True)
class APSet:
    ap: float
    ap50: float
    ap75: float


@dataclass(frozen=True)
class SetResult:
    """The metrics of one test set (plain or augmented)."""

    name: str
    images: int
    near_people: int
    far_people: int
    all: APSet
    near: APSet
    far: APSet
    near_recall: float
    far_recall: float
    precision: float


@dataclass(frozen=True)
class EvalReport:
    model: str
    conf_threshold: float
    iou_threshold: float
    sets: tuple[SetResult, ...]

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        return json.loads(json.dumps(d, default=float).replace("NaN", "null"))

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def to_markdown(self) -> str:
        return format_table([self])


def _fmt(v: float) -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3f}"


def format_table(reports: Sequence[EvalReport]) -> str:
    """The paper's Table "abla" layout (plus near-person recall at the operating threshold)."""
    head = ("| Model | AP^all | AP^N | AP^N_50 | AP^N_75 | AP^F | AP^F_50 | AP^F_75 | near recall |\n"
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    lines = [head]
    names = []
    for r in reports:
        for s in r.sets:
            if s.name not in names:
                names.append(s.name)
    for set_name in names:
        lines.append(f"| *{set_name} test set* | | | | | | | | |")
        for r in reports:
            for s in r.sets:
                if s.name == set_name:
                    lines.append("| " + " | ".join([r.model, _fmt(s.all.ap), _fmt(s.near.ap), _fmt(s.near.ap50),
                                                    _fmt(s.near.ap75), _fmt(s.far.ap), _fmt(s.far.ap50),
                                                    _fmt(s.far.ap75), _fmt(s.near_recall)]) + " |")
    return "\n".join(lines)


# ------------------------------------------------------------------------------ COCO glue

def coco_ground_truth(records: Sequence[ImageRecord], names: Sequence[str]) -> dict[str, Any]:
    """A COCO dict of the records; each annotation's ``area`` is its normalised area."""
    images, anns = [], []
    for i, rec in enumerate(records, start=1):
        if rec.width <= 0 or rec.height <= 0:
            raise ValueError(f"{rec.file_name}: image size unknown")
        images.append({"id": i, "file_name": rec.file_name, "width": rec.width, "height": rec.height})
        for obj in rec.objects:
            x, y, w, h = obj.box.to_coco_xywh(rec.width, rec.height)
            anns.append({"id": len(anns) + 1, "image_id": i, "category_id": obj.category + 1,
                         "bbox": [x, y, w, h], "area": obj.box.area, "iscrowd": 0})
    cats = [{"id": i + 1, "name": n} for i, n in enumerate(names)]
    return {"images": images, "annotations": anns, "categories": cats}


def coco_ap(gt: dict[str, Any], detections: Sequence[Rows]) -> tuple[dict[str, APSet], dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]]:
    """AP sets and precision-recall curves (IoU 0.5) for all / near / far."""
    from pycocotools.coco import COCO
    from pycocotools.cocoeval import COCOeval

    nan = APSet(float("nan"), float("nan"), float("nan"))
    sizes = {im["id"]: im["width"] * im["height"] for im in gt["images"]}
    dts = []
    for image_id, rows in enumerate(detections, start=1):
        for r in np.asarray(rows).reshape(-1, 6):
            dts.append({"image_id": image_id, "category_id": int(r[5]) + 1,
                        "bbox": [float(r[0]), float(r[1]), float(r[2] - r[0]), float(r[3] - r[1])],
                        "score": float(r[4])})
    if not gt["annotations"]:
        return {k: nan for k in AREA_RANGES}, {}
    if not dts:
        zero = APSet(0.0, 0.0, 0.0)
        return {k: zero for k in AREA_RANGES}, {}
    with contextlib.redirect_stdout(io.StringIO()):
        cg = COCO()
        cg.dataset = json.loads(json.dumps(gt))
        cg.createIndex()
        cd = cg.loadRes(dts)
        for ann in cd.dataset["annotations"]:
            ann["area"] = ann["bbox"][2] * ann["bbox"][3] / sizes[ann["image_id"]]
        ev = COCOeval(cg, cd, "bbox")
        ev.params.areaRng = [list(v) for v in AREA_RANGES.values()]
        ev.params.areaRngLbl = list(AREA_RANGES)
        ev.evaluate()
        ev.accumulate()
    prec = ev.eval["precision"]  # (iou thresholds, recall points, classes, areas, max dets)
    out: dict[str, APSet] = {}
    curves: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
    for a, label in enumerate(AREA_RANGES):
        p = prec[:, :, :, a, -1]

        def mean(x: NDArray[np.float64]) -> float:
            v = x[x > -1]
            return float(v.mean()) if v.size else float("nan")

        out[label] = APSet(mean(p), mean(p[0]), mean(p[5]))
        pr = p[0, :, :]
        valid = pr[:, (pr > -1).any(0)] if pr.size else pr
        if valid.size:
            curves[label] = (np.asarray(ev.params.recThrs), np.clip(valid, 0, None).mean(1))
    return out, curves


def recall_at_threshold(records: Sequence[ImageRecord], rows: Sequence[Rows], *,
                        iou: float = 0.5) -> tuple[float, float, float, int, int]:
    """Near recall, far recall, precision, near count, far count (greedy matching by score)."""
    near_hit = far_hit = near_n = far_n = tp = n_det = 0
    for rec, det in zip(records, rows):
        det = np.asarray(det).reshape(-1, 6)
        det = det[np.argsort(-det[:, 4], kind="stable")]
        gt = np.array([o.box.to_pixels_xyxy(rec.width, rec.height) for o in rec.objects]).reshape(-1, 4)
        gcls = np.array([o.category for o in rec.objects], dtype=int)
        near = is_near(np.array([o.box.area for o in rec.objects]))
        near_n += int(near.sum())
        far_n += int((~near).sum())
        n_det += det.shape[0]
        taken = np.zeros(gt.shape[0], dtype=bool)
        if gt.shape[0] and det.shape[0]:
            m = iou_matrix(det[:, :4], gt)
            for d in range(det.shape[0]):
                cand = np.where(~taken & (gcls == int(det[d, 5])) & (m[d] >= iou))[0]
                if cand.size:
                    g = cand[np.argmax(m[d, cand])]
                    taken[g] = True
                    tp += 1
        near_hit += int((taken & near).sum())
        far_hit += int((taken & ~near).sum())
    ratio = lambda a, b: a / b if b else float("nan")  # noqa: E731
    return ratio(near_hit, near_n), ratio(far_hit, far_n), ratio(tp, n_det), near_n, far_n


def _set_result(name: str, records: Sequence[ImageRecord], names: Sequence[str],
                preds: Sequence[tuple[Rows, Rows]]) -> tuple[SetResult, dict[str, Any]]:
    aps, curves = coco_ap(coco_ground_truth(records, names), [p[0] for p in preds])
    nr, fr, prec, nn_, fn_ = recall_at_threshold(records, [p[1] for p in preds])
    return SetResult(name, len(records), nn_, fn_, aps["all"], aps["near"], aps["far"], nr, fr, prec), curves


def evaluate(predict: Predictor, records: Sequence[ImageRecord], root: str, names: Sequence[str], *,
             model_name: str = "model", conf_threshold: float = 0.4, iou_threshold: float = 0.45,
             rotations: Sequence[float] = ROTATIONS, batch_size: int = 1,
             progress: bool = False) -> tuple[EvalReport, dict[str, dict[str, Any]]]:
    """Evaluate on the plain test set and (unless ``rotations`` is empty) the augmented one.

    ``predict`` maps BGR images to ``(rows for AP, rows at the operating threshold)`` per image.
    Returns the report and the precision-recall curves per set.
    """
    from tqdm import tqdm

    from ground.datasets.rotation import rotate_sample
    from ground.detector.training.dataset import read_image

    if not records:
        raise ValueError("no test images")
    plain_recs: list[ImageRecord] = []
    plain_preds: list[tuple[Rows, Rows]] = []
    rot_recs: list[ImageRecord] = []
    rot_preds: list[tuple[Rows, Rows]] = []
    for start in tqdm(range(0, len(records), batch_size), disable=not progress, desc="evaluate"):
        batch = [read_image(root, r) for r in records[start:start + batch_size]]
        plain_recs += [r for _, r in batch]
        plain_preds += predict([im for im, _ in batch])
        for angle in rotations:
            turned = [rotate_sample(im, r, angle) for im, r in batch]
            rot_recs += [r for _, r in turned]
            rot_preds += predict([np.ascontiguousarray(im) for im, _ in turned])
    sets, curves = [], {}
    res, cur = _set_result("unaugmented", plain_recs, names, plain_preds)
    sets.append(res)
    curves[res.name] = cur
    if rotations:
        res, cur = _set_result("augmented", plain_recs + rot_recs, names, plain_preds + rot_preds)
        sets.append(res)
        curves[res.name] = cur
    return EvalReport(model_name, conf_threshold, iou_threshold, tuple(sets)), curves


def detector_predictor(detector: Any, *, eval_conf: float = 0.001, eval_iou: float = 0.65) -> Predictor:
    """A :data:`Predictor` from a :class:`~ground.detector.inference.backends.BackendDetector` (one
    forward pass)."""
    from ground.detector.inference.postprocess import filter_predictions

    def predict(images: list[NDArray[np.uint8]]) -> list[tuple[Rows, Rows]]:
        pred, lbs = detector.raw(images)
        out = []
        for p, lb in zip(pred, lbs):
            pair = []
            for conf, iou in ((eval_conf, eval_iou), (detector.conf_threshold, detector.iou_threshold)):
                rows = filter_predictions(p, conf_threshold=conf, iou_threshold=iou,
                                          max_detections=detector.max_detections, classes=detector.classes)
                if rows.shape[0]:
                    rows = np.concatenate((lb.to_original(rows[:, :4]), rows[:, 4:]), 1)
                pair.append(rows)
            out.append((pair[0], pair[1]))
        return out

    return predict
