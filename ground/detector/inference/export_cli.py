"""Export detector weights to ONNX (fused for inference) and check it against torch.

The exported file runs with onnxruntime and numpy alone (no torch), e.g. through
``ground.detector.inference.backends.OnnxBackend``; TensorRT engines are built from it on the target.
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--weights", required=True, help="weights file (see ground/detector/model/convert.py)")
    p.add_argument("--out", required=True, help="ONNX file to write")
    p.add_argument("--official-pickle", action="store_true", help="--weights is an official .pt")
    p.add_argument("--person-from-coco", action="store_true", help="keep only COCO's person class")
    p.add_argument("--img", type=int, default=640, help="input size (default 640)")
    p.add_argument("--batch", type=int, default=1)
    p.add_argument("--dynamic", action="store_true", help="dynamic batch and image size")
    p.add_argument("--opset", type=int, default=17)
    p.add_argument("--fp16-weights", action="store_true",
                   help="store weights as fp16 in the file (half the size; still runs in float32)")
    p.add_argument("--no-check", action="store_true", help="skip the torch / ONNX Runtime comparison")


def run(args: argparse.Namespace) -> int:
    from ground.detector.inference.export import check_parity, export_onnx, store_weights_as_fp16
    from ground.detector.model.convert import WeightsError, load_weights
    from panodock.errors import CliError

    try:
        model = load_weights(args.weights, official_pickle=args.official_pickle,
                             keep_classes=(0,) if args.person_from_coco else None)
        path = export_onnx(model, args.out, image_size=args.img, batch=args.batch, dynamic=args.dynamic,
                           opset=args.opset)
        if args.fp16_weights:
            store_weights_as_fp16(path)
    except (ValueError, FileNotFoundError, WeightsError) as exc:
        raise CliError(str(exc)) from exc
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB, {model.info.config}, "
          f"{model.num_classes} classes, input {args.batch}x3x{args.img}x{args.img})")
    if not args.no_check:
        rep = check_parity(model, path, image_size=args.img, batch=args.batch)
        print(f"ONNX Runtime vs torch: max |box| diff {rep.max_abs_box:.2e} px, "
              f"max |score| diff {rep.max_abs_score:.2e} over {rep.candidates} candidates")
    return 0
