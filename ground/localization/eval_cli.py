"""Evaluate localization (paper eqs. 1-2) against a ground-truth trajectory: APE and cosine similarity.

    panodock eval localization --dataset DATA [--recording rec0007] [--figure vislocal.png]
    panodock eval localization --predicted pred.csv --truth truth.csv [--match nearest]

With ``--dataset``, the recording's labelled boxes (or a detector's, with ``--weights``, associated to
the labels by IoU) go through the distance model and eq. 2 with the recording's calibration, and
are compared with ``trajectories/<rec>.csv``; ``--tracked`` scores the Kalman tracker's output
instead of per-frame positions. With ``--predicted``, any ``t,id,x,y`` CSV (for example the
pipeline's ``--trajectory``) is compared with a truth CSV, matching by id or by nearest person.
Missed frames are left out of the metrics, as the paper does, and counted.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

from panodock.errors import CliError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dataset", type=Path, default=None, help="data set folder (panodock synth layout)")
    p.add_argument("--recording", action="append", default=None,
                   help="recording(s) to evaluate (repeatable; default: every test recording)")
    p.add_argument("--model", type=Path, default=None, help="distance model .json (default: the shipped one)")
    p.add_argument("--distance", choices=("model", "height-prior"), default="model",
                   help="distance estimate: the XGBoost model or the geometric height prior")
    p.add_argument("--weights", type=Path, default=None, help="run this detector instead of using the labels")
    p.add_argument("--backend", choices=("torch", "onnx", "tensorrt"), default="onnx")
    p.add_argument("--tracked", action="store_true", help="score the tracker's output (nearest matching)")
    p.add_argument("--box-noise", type=float, default=0.0,
                   help="labelled boxes only: jitter each edge by this fraction of the box size (seeded)")
    p.add_argument("--seed", type=int, default=0, help="seed of the box noise")
    p.add_argument("--predicted", type=Path, default=None, help="predicted trajectory CSV (t,id,x,y)")
    p.add_argument("--truth", type=Path, default=None, help="ground-truth trajectory CSV (t,id,x,y)")
    p.add_argument("--match", choices=("id", "nearest"), default="nearest", help="with --predicted: how to pair")
    p.add_argument("--gate", type=float, default=1.5, help="nearest matching: farthest pair (m)")
    p.add_argument("--figure", type=Path, default=None, help="plot predicted vs true trajectories here (PNG)")
    p.add_argument("--write-predicted", type=Path, default=None, help="write the predicted trajectory CSV here")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def _iou_assign(boxes: list[tuple[float, ...]], labels: list[tuple[float, ...]], threshold: float = 0.3) -> list[int]:
    """For each box, the index of the label it overlaps best one to one (IoU >= threshold), else -1."""
    import numpy as np

    from ground.tracking import assign

    if not boxes or not labels:
        return [-1] * len(boxes)
    b, lab = np.asarray(boxes, dtype=float), np.asarray(labels, dtype=float)
    x1, y1 = np.maximum(b[:, None, 0], lab[None, :, 0]), np.maximum(b[:, None, 1], lab[None, :, 1])
    x2, y2 = np.minimum(b[:, None, 2], lab[None, :, 2]), np.minimum(b[:, None, 3], lab[None, :, 3])
    inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
    area = lambda r: (r[..., 2] - r[..., 0]) * (r[..., 3] - r[..., 1])  # noqa: E731
    iou = inter / (area(b)[:, None] + area(lab)[None, :] - inter + 1e-12)
    out = [-1] * len(boxes)
    for r, c in assign(1.0 - iou, 1.0 - threshold):
        out[r] = c
    return out


def test_recordings(root: Path) -> list[str]:
    listing = root / "recordings.csv"
    if not listing.is_file():
        return []
    return [line.split(",")[0] for line in listing.read_text().splitlines()[1:] if line.split(",")[1:2] == ["test"]]


def _from_dataset(args: argparse.Namespace, recording: str) -> tuple[Any, list[Any], list[float]]:
    import cv2
    import numpy as np

    from ground.datasets.coco import read_coco
    from ground.datasets.tables import TrajectoryPoint, read_trajectories
    from ground.distance.geometric import HeightPriorEstimator
    from ground.distance.model import DEFAULT_MODEL, DistanceModel
    from ground.distance.training_data import read_setup
    from ground.localization.locate import localize_boxes
    from ground.pipeline.types import CameraFrame
    from ground.tracking import Measurement, PersonTracker

    root: Path = args.dataset
    rng = np.random.default_rng(args.seed)
    setup = read_setup(root / "recordings" / f"{recording}.json")
    camera = setup.camera
    records = sorted((r for r in read_coco(root / "annotations" / f"{setup.split}.json", root=root).images
                      if r.recording == recording), key=lambda r: r.frame)
    if not records:
        raise CliError(f"{root}: recording {recording} has no frames in annotations/{setup.split}.json")
    truth = read_trajectories(root / "trajectories" / f"{recording}.csv")
    estimator = (HeightPriorEstimator(camera_height_m=setup.camera_height_m) if args.distance == "height-prior"
                 else DistanceModel.load(args.model or DEFAULT_MODEL))
    detector = None
    if args.weights is not None:
        from ground.pipeline.detectors import build_yolo_detector

        detector = build_yolo_detector(args.weights, backend=args.backend, camera=camera)
    tracker = PersonTracker() if args.tracked else None
    predicted: list[TrajectoryPoint] = []
    for rec in records:
        labels = [o.box.to_pixels_xyxy(rec.width, rec.height) for o in rec.objects]
        ids = [int(o.track_id) if o.track_id is not None else -1 for o in rec.objects]
        if detector is None:
            boxes, box_ids = labels, ids
            if args.box_noise > 0:
                boxes = [_jitter(b, args.box_noise, rng) for b in labels]
        else:
            image = cv2.imread(str(root / rec.file_name), cv2.IMREAD_COLOR)
            found = detector.detect(CameraFrame(rec.frame, rec.t or 0.0, image))
            boxes = [b.as_row() for b in found]
            box_ids = [ids[k] if k >= 0 else -1 for k in _iou_assign(boxes, labels)]
        t = float(rec.t if rec.t is not None else rec.frame)
        if boxes:
            dist = estimator.predict(np.asarray(boxes, dtype=float), camera)
            north, east = localize_boxes(boxes, dist, camera)
        else:
            north = east = np.zeros(0)
        if tracker is not None:
            for tr in tracker.update(t, [Measurement(float(n), float(e)) for n, e in zip(north, east)]):
                predicted.append(TrajectoryPoint(t, tr.track_id, tr.north, tr.east))
        else:
            predicted.extend(TrajectoryPoint(t, i, float(n), float(e)) for i, n, e in zip(box_ids, north, east))
    times = [float(r.t if r.t is not None else r.frame) for r in records]
    return truth, predicted, times


def _jitter(box: tuple[float, ...], fraction: float, rng: Any) -> tuple[float, float, float, float]:
    x1, y1, x2, y2 = box
    w, h = x2 - x1, y2 - y1
    d = rng.normal(0.0, fraction, 4) * (w, h, w, h)
    xs, ys = sorted((x1 + d[0], x2 + d[2])), sorted((y1 + d[1], y2 + d[3]))
    return (xs[0], ys[0], xs[1], ys[1])


def run(args: argparse.Namespace) -> int:
    from ground.datasets.records import LabelFormatError
    from ground.datasets.tables import read_trajectories, write_trajectories
    from ground.distance.model import DistanceModelError
    from ground.localization.evaluate import evaluate, plot_trajectories

    reports = {}
    written = []
    try:
        if args.dataset is not None:
            names = args.recording or test_recordings(args.dataset)
            if not names:
                raise CliError(f"{args.dataset}: no test recording listed; give --recording")
            for name in names:
                truth, predicted, times = _from_dataset(args, name)
                reports[name] = evaluate(predicted, truth, frame_times=times,
                                         match="nearest" if args.tracked else "id", gate_m=args.gate)
                written.extend(predicted)
        elif args.predicted is not None and args.truth is not None:
            truth, predicted = read_trajectories(args.truth), read_trajectories(args.predicted)
            reports[args.predicted.name] = evaluate(predicted, truth, match=args.match, gate_m=args.gate)
            written = predicted
        else:
            raise CliError("give --dataset DIR, or --predicted CSV and --truth CSV")
    except (FileNotFoundError, LabelFormatError, DistanceModelError, ValueError) as exc:
        raise CliError(str(exc)) from None
    if args.write_predicted is not None:
        write_trajectories(args.write_predicted, written)
    if args.figure is not None:
        args.figure.parent.mkdir(parents=True, exist_ok=True)
        plot_trajectories(reports, str(args.figure), title="predicted vs ground truth (missed frames omitted)")
    if args.json:
        print(json.dumps({name: {"tracks": [asdict(s) for s in rep.tracks], "overall": asdict(rep.overall),
                                 "unmatched_predictions": rep.unmatched_predictions}
                          for name, rep in reports.items()}, indent=1))
        return 0
    print("| Trajectory | APE (m) | Cossim | frames scored | frames missed | unmatched predictions |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    for name, rep in reports.items():
        for s in rep.tracks:
            print(f"| {name} person {s.track_id} | {s.ape:.3f} | {s.cossim:.4f} | {s.frames} | {s.missed} | |")
        o = rep.overall
        print(f"| {name} all | {o.ape:.3f} | {o.cossim:.4f} | {o.frames} | {o.missed} | {rep.unmatched_predictions} |")
    return 0
