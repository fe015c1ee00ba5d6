"""Evaluate a detector: COCO AP for all / near / far people, plain and rotation-augmented test set.

Prints the paper's Table "abla" as markdown (and writes it as JSON with ``--json-out``), plus the
near-person recall at the operating confidence threshold. Near = box area >= 0.0135 of the image.
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", required=True, help="data set root, data YAML or COCO JSON")
    p.add_argument("--split", default="test", help="split to evaluate (default test)")
    p.add_argument("--weights", required=True, help="weights (.pth, or an exported .onnx)")
    p.add_argument("--official-pickle", action="store_true", help="--weights is an official .pt")
    p.add_argument("--person-from-coco", action="store_true", help="keep only COCO's person class")
    p.add_argument("--img", type=int, default=640, help="input size (default 640)")
    p.add_argument("--conf", type=float, default=0.4, help="operating confidence threshold (default 0.4)")
    p.add_argument("--iou", type=float, default=0.45, help="operating NMS IoU (default 0.45)")
    p.add_argument("--no-rotations", action="store_true", help="skip the rotation-augmented test set")
    p.add_argument("--device", default="cpu")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--name", default=None, help="model name in the table")
    p.add_argument("--json-out", default=None, help="write the report as JSON here")
    p.add_argument("--plots", default=None, help="folder for precision-recall plots")
    p.add_argument("--limit", type=int, default=None, help="evaluate only the first N images")
    p.add_argument("--quiet", action="store_true")


def run(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from ground.detector.evaluation.evaluate import ROTATIONS, detector_predictor, evaluate
    from ground.detector.inference.backends import BackendDetector, OnnxBackend, TorchBackend
    from ground.detector.model.convert import WeightsError, load_weights
    from ground.detector.training.dataset import load_split
    from panodock.errors import CliError

    try:
        data = load_split(args.data, args.split)
        if args.weights.endswith(".onnx"):
            backend = OnnxBackend(args.weights, threads=args.threads)
        else:
            model = load_weights(args.weights, official_pickle=args.official_pickle,
                                 keep_classes=(0,) if args.person_from_coco else None)
            backend = TorchBackend(model, device=args.device, threads=args.threads)
        det = BackendDetector(backend, input_size=args.img, conf_threshold=args.conf, iou_threshold=args.iou,
                              classes=tuple(range(len(data.names))) if data.names else None)
        records = data.images[: args.limit] if args.limit else data.images
        report, curves = evaluate(detector_predictor(det), records, data.root, data.names or ("person",),
                                  model_name=args.name or Path(args.weights).stem, conf_threshold=args.conf,
                                  iou_threshold=args.iou, rotations=() if args.no_rotations else ROTATIONS,
                                  progress=not args.quiet)
    except (ValueError, FileNotFoundError, WeightsError) as exc:
        raise CliError(str(exc)) from exc
    print(report.to_markdown())
    for s in report.sets:
        print(f"{s.name}: near-person recall {s.near_recall:.3f} at confidence {args.conf} "
              f"({s.near_people} near, {s.far_people} far people, {s.images} images)")
    if args.json_out:
        Path(args.json_out).parent.mkdir(parents=True, exist_ok=True)
        meta = {"weights": str(args.weights), "data": str(args.data), "split": args.split, "image_size": args.img}
        Path(args.json_out).write_text(json.dumps({**meta, **report.to_dict()}, indent=2))
    if args.plots:
        from ground.detector.evaluation.plots import plot_pr_curves

        for set_name, cur in curves.items():
            if cur:
                plot_pr_curves(cur, Path(args.plots) / f"pr_{set_name}.png", title=f"PR @0.5, {set_name}")
    return 0
