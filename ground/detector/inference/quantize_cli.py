"""Reproduce the shipped int8 detector: render the calibration frames, quantize, write the record.

``python -m ground.detector.inference.quantize_cli`` with no arguments rebuilds
``ground/detector/weights/yolov7_tiny_synth_320_int8.onnx`` and its ``.calibration.json`` from the
shipped fp32 file; ``--img 640`` exports the fp32 weights at 640 first and quantizes that. The
calibration frames are the train split of a ``panodock synth`` data set with its own seed, disjoint
from the held-out test set (seed 7) that the eval JSONs use.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

WEIGHTS = Path(__file__).resolve().parents[1] / "weights"
CALIB_SEED = 1001
# 48 recordings (47 in the train split): enough scenes for the rare large activations of the
# coarse levels (near people) to be in the calibration set; 9 recordings missed them.
CALIB_RECORDINGS = 48
CALIB_ARGS = ("--frames", "480", "--size", "416", "--seed", str(CALIB_SEED), "--recordings", str(CALIB_RECORDINGS),
              "--test-recordings", "1", "--fps", "2")
CALIB_FRAMES = 128
CALIB_METHOD = "minmax"
CALIB_PERCENTILE = 99.999
FLOAT_FIRST = False
SHARE_CONCAT = True


def calibration_command() -> str:
    return "panodock synth --out DIR " + " ".join(CALIB_ARGS) + " (split train)"


def render_calibration_set(out: Path) -> Path:
    """Render the calibration set into ``out`` (what ``panodock synth`` with ``CALIB_ARGS`` writes)."""
    from ground.synth.generate import SynthConfig, generate
    from panodock.fisheye import DEFAULT_FOV_DEG

    config = SynthConfig(frames=480, seed=CALIB_SEED, recordings=CALIB_RECORDINGS, test_recordings=1, val_recordings=0,
                         scene=None, people=(1, 4), size=(416, 416), fps=2.0, fov_deg=DEFAULT_FOV_DEG,
                         model="equidistant", distractors=True, min_visibility=0.2)
    generate(config, out)
    return out


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--img", type=int, default=320, help="input size (320 uses the shipped fp32 ONNX file)")
    p.add_argument("--fp32", default=None, help="fp32 ONNX file to quantize (default: the shipped one, "
                                                "or an export of the shipped weights at --img)")
    p.add_argument("--out", default=None, help="int8 file (default weights/yolov7_tiny_synth_<img>_int8.onnx)")
    p.add_argument("--data", default=None, help="an already rendered calibration set (default: render it)")
    p.add_argument("--frames", type=int, default=CALIB_FRAMES)
    p.add_argument("--method", default=CALIB_METHOD, choices=("minmax", "entropy", "percentile"))
    p.add_argument("--percentile", type=float, default=CALIB_PERCENTILE, help="for --method percentile")


def run(args: argparse.Namespace) -> int:
    from ground.detector.inference.quantize import calibration_images, quantize_detector

    out = Path(args.out or WEIGHTS / f"yolov7_tiny_synth_{args.img}_int8.onnx")
    with tempfile.TemporaryDirectory(prefix="panodock-calib-") as tmp:
        fp32 = Path(args.fp32) if args.fp32 else WEIGHTS / f"yolov7_tiny_synth_{args.img}.onnx"
        if not fp32.is_file():
            from ground.detector.inference.export import export_onnx
            from ground.detector.model.convert import load_weights

            fp32 = export_onnx(load_weights(WEIGHTS / "yolov7_tiny_synth.pth"), Path(tmp) / fp32.name,
                               image_size=args.img)
        data = Path(args.data) if args.data else render_calibration_set(Path(tmp) / "calib")
        images = calibration_images(data, "train", args.frames)
        record = quantize_detector(fp32, out, images=images, method=args.method,
                                   data_command=calibration_command(), seed=CALIB_SEED,
                                   percentile=args.percentile, float_first=FLOAT_FIRST, share_concat=SHARE_CONCAT)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB) calibrated on {record['frames']} frames "
          f"({record['method']}); record {out.stem}.calibration.json")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
