"""``panodock bench detector``: frames/s of the detector per backend and size, against matmul peak.

For YOLOv7-tiny (and YOLOv7 unless ``--quick``) at 320 and 640: eager torch (fused for inference)
and ONNX Runtime (the exported file), same thread count, plus CUDA (fp16) when a GPU is there.
The network's multiply-accumulates are counted from its convolutions; achieved GFLOP/s divided
by this machine's float32 matrix-multiply GFLOP/s (measured in the same run, same threads) is
``gflops_ratio`` (best backend, lower of the two sizes).

With the shipped int8 file present, the shipped fp32 and int8 ONNX files also run interleaved
(``fps.onnx_shipped_fp32_*``, ``fps.onnx_int8_*``; the 640 int8 model is quantized in the run from
the shipped weights, skipped with ``--quick``): ``int8_speedup`` is int8 / fp32 at 320, and
``int8_speedup_cpu`` the same ratio in CPU time of one thread (least CPU seconds per inference of
single-threaded sessions, interleaved: what the work costs, which a CPU shared with other jobs
stretches in wall time but hardly in CPU time), and ``int8_ap_drop`` (fp32 minus int8 AP, all and
near AP50) is read from the eval JSONs committed beside the weights rather than re-evaluated.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

SIZES = (320, 640)


def _timed(fn: Any, *, min_runs: int, min_seconds: float) -> float:
    """Median seconds per call after one warm-up call."""
    fn()
    times: list[float] = []
    start = time.perf_counter()
    while len(times) < min_runs or time.perf_counter() - start < min_seconds:
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
        if len(times) >= 200:
            break
    return statistics.median(times)


def matmul_gflops(threads: int, *, n: int = 1024, quick: bool = False) -> float:
    """float32 matrix-multiply GFLOP/s with ``threads`` torch threads."""
    import torch

    torch.set_num_threads(threads)
    a = torch.rand(n, n)
    b = torch.rand(n, n)
    sec = _timed(lambda: torch.mm(a, b), min_runs=5 if quick else 10, min_seconds=0.5 if quick else 2.0)
    return 2.0 * n ** 3 / sec / 1e9


def conv_gflops(model: Any, size: int) -> float:
    """Floating-point operations (2 x multiply-accumulates) of the convolutions at ``size``."""
    import torch

    total = 0

    def hook(mod: Any, _inp: Any, out: Any) -> None:
        nonlocal total
        k = mod.kernel_size[0] * mod.kernel_size[1] * (mod.in_channels // mod.groups)
        total += 2 * k * out.numel()

    handles = [m.register_forward_hook(hook) for m in model.modules() if isinstance(m, torch.nn.Conv2d)]
    with torch.inference_mode():
        model(torch.zeros(1, 3, size, size))
    for h in handles:
        h.remove()
    return total / 1e9


def bench_model(name: str, *, threads: int, quick: bool, seed: int) -> dict[str, Any]:
    import torch

    from ground.detector.inference.backends import OnnxBackend, TorchBackend
    from ground.detector.inference.export import export_onnx, fused_copy
    from ground.detector.model.model import build_model

    torch.manual_seed(seed)
    torch.set_num_threads(threads)
    model = fused_copy(build_model(name, num_classes=1))
    rng = np.random.default_rng(seed)
    out: dict[str, Any] = {"gflop": {}, "fps": {}}
    runs, secs = (3, 1.0) if quick else (5, 4.0)
    with tempfile.TemporaryDirectory() as tmp:
        for size in SIZES:
            x = rng.random((1, 3, size, size), dtype=np.float32)
            out["gflop"][str(size)] = conv_gflops(model, size)
            xt = torch.from_numpy(x)
            eager = TorchBackend(model, threads=threads)  # channels-last, fused
            out["fps"][f"torch_{size}"] = 1.0 / _timed(lambda: eager.run(x), min_runs=runs, min_seconds=secs)
            path = export_onnx(model, Path(tmp) / f"{name}_{size}.onnx", image_size=size)
            backend = OnnxBackend(path, threads=threads)
            out["fps"][f"onnx_{size}"] = 1.0 / _timed(lambda: backend.run(x), min_runs=runs, min_seconds=secs)
            if torch.cuda.is_available():
                gpu = fused_copy(model).cuda().half()
                xg = xt.cuda().half()

                def step() -> None:
                    with torch.inference_mode():
                        gpu(xg)
                    torch.cuda.synchronize()

                out["fps"][f"cuda_fp16_{size}"] = 1.0 / _timed(step, min_runs=runs, min_seconds=secs)
    return out


WEIGHTS = Path(__file__).resolve().parents[3] / "ground" / "detector" / "weights"
FP32_320 = WEIGHTS / "yolov7_tiny_synth_320.onnx"
INT8_320 = WEIGHTS / "yolov7_tiny_synth_320_int8.onnx"


def _interleaved(fns: dict[str, Any], *, rounds: int, per_round: int = 2) -> dict[str, float]:
    """Median seconds per call of each function, the functions taking turns (one warm-up each)."""
    for fn in fns.values():
        fn()
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            for _ in range(per_round):
                fn()
            times[k].append((time.perf_counter() - t0) / per_round)
    return {k: statistics.median(v) for k, v in times.items()}


def cpu_seconds(fns: dict[str, Any], *, rounds: int, per_round: int = 2) -> dict[str, float]:
    """Least CPU seconds of the calling thread per call of each function, taking turns (one warm-up
    each). For single-threaded sessions, whose work runs in the calling thread: the cost of the work
    itself, which other jobs on a shared CPU stretch in wall time but hardly in CPU time."""
    for fn in fns.values():
        fn()
    best = {k: float("inf") for k in fns}
    for _ in range(rounds):
        for k, fn in fns.items():
            for _ in range(per_round):
                t0 = time.thread_time()
                fn()
                best[k] = min(best[k], time.thread_time() - t0)
    return best


def _int8_640(tmp: Path) -> Path:
    """The shipped weights exported at 640 and quantized like the 320 file (calibration ranges from
    16 frames of the same calibration command: enough for timing, not an accuracy claim)."""
    from ground.detector.inference.export import export_onnx
    from ground.detector.inference.quantize import calibration_images, quantize_detector
    from ground.detector.inference.quantize_cli import (
        FLOAT_FIRST, SHARE_CONCAT, calibration_command, render_calibration_set)
    from ground.detector.model.convert import load_weights

    record = json.loads((INT8_320.with_name(INT8_320.stem + ".calibration.json")).read_text())
    fp32 = export_onnx(load_weights(WEIGHTS / "yolov7_tiny_synth.pth"), tmp / "fp32_640.onnx", image_size=640)
    data = render_calibration_set(tmp / "calib")
    quantize_detector(fp32, tmp / "int8_640.onnx", images=calibration_images(data, "train", 16),
                      method=record["method"], data_command=calibration_command(), seed=record["seed"],
                      percentile=record.get("percentile") or 99.999, float_first=FLOAT_FIRST,
                      share_concat=SHARE_CONCAT)
    return tmp / "int8_640.onnx"


def bench_int8(*, threads: int, quick: bool, seed: int) -> dict[str, Any]:
    """fp32 and int8 ONNX Runtime fps of the shipped network, interleaved, at 320 and 640."""
    from ground.detector.inference.backends import OnnxBackend

    rng = np.random.default_rng(seed)
    rounds = 6 if quick else 20
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        from ground.detector.inference.export import export_onnx
        from ground.detector.model.convert import load_weights

        pairs = {320: (FP32_320, INT8_320)}
        if not quick:
            fp32_640 = export_onnx(load_weights(WEIGHTS / "yolov7_tiny_synth.pth"), Path(tmp) / "f640.onnx",
                                   image_size=640)
            with contextlib.redirect_stdout(sys.stderr):  # the renderer and quantizer talk; --json owns stdout
                pairs[640] = (fp32_640, _int8_640(Path(tmp)))
        for size, (fp32, int8) in pairs.items():
            x = rng.random((1, 3, size, size), dtype=np.float32)
            a, b = OnnxBackend(fp32, threads=threads), OnnxBackend(int8, threads=threads)
            sec = _interleaved({"fp32": lambda a=a: a.run(x), "int8": lambda b=b: b.run(x)},
                               rounds=rounds if size == 320 else max(3, rounds // 3))
            out[f"onnx_shipped_fp32_{size}"] = 1.0 / sec["fp32"]
            out[f"onnx_int8_{size}"] = 1.0 / sec["int8"]
            if size == 320:
                a1, b1 = OnnxBackend(fp32, threads=1), OnnxBackend(int8, threads=1)
                cpu = cpu_seconds({"fp32": lambda a=a1: a.run(x), "int8": lambda b=b1: b.run(x)}, rounds=rounds)
                out["cpu_ms_fp32_320_1t"], out["cpu_ms_int8_320_1t"] = cpu["fp32"] * 1e3, cpu["int8"] * 1e3
    return out


def int8_ap_drop() -> dict[str, Any]:
    """fp32 minus int8 AP from the eval JSONs committed beside the weights (not re-evaluated)."""
    fp = json.loads((WEIGHTS / "yolov7_tiny_synth.eval_320.json").read_text())
    q = json.loads((WEIGHTS / "yolov7_tiny_synth_320_int8.eval_320.json").read_text())
    drop: dict[str, Any] = {"source": "cached eval JSONs: weights/yolov7_tiny_synth.eval_320.json and "
                                      "weights/yolov7_tiny_synth_320_int8.eval_320.json (held-out test split)"}
    for a, b in zip(fp["sets"], q["sets"]):
        d = {"all": round(a["all"]["ap"] - b["all"]["ap"], 4),
             "near_50": round(a["near"]["ap50"] - b["near"]["ap50"], 4)}
        if a["name"] == "unaugmented":
            drop.update(d)
        else:
            drop[a["name"]] = d
    return drop


def run(args: argparse.Namespace) -> dict[str, Any]:
    """The benchmark (``args``: ``quick``, ``seed``; optional ``threads``, default 2)."""
    threads = int(getattr(args, "threads", 2) or 2)
    quick = bool(getattr(args, "quick", False))
    seed = int(getattr(args, "seed", 0))
    before = matmul_gflops(threads, quick=quick)
    models = ("yolov7-tiny",) if quick else ("yolov7-tiny", "yolov7")
    detail = {m: bench_model(m, threads=threads, quick=quick, seed=seed) for m in models}
    peak = max(before, matmul_gflops(threads, quick=quick))  # the better of before and after
    tiny = detail["yolov7-tiny"]
    ratios = {}
    for size in SIZES:
        best = max(tiny["fps"][f"{b}_{size}"] for b in ("torch", "onnx"))
        ratios[size] = best * tiny["gflop"][str(size)] / peak
    result: dict[str, Any] = {
        "fps": {k: round(v, 2) for k, v in tiny["fps"].items() if not k.startswith("cuda")},
        "gflops_ratio": round(min(ratios.values()), 3),
        "matmul_gflops": round(peak, 1),
        "threads": threads,
        "models": {m: {"fps": {k: round(v, 2) for k, v in d["fps"].items()},
                       "gflop": {k: round(v, 3) for k, v in d["gflop"].items()},
                       "gflops_ratio": {k.split("_")[0] + "_" + k.split("_")[-1]:
                                        round(v * d["gflop"][k.split("_")[-1]] / peak, 3)
                                        for k, v in d["fps"].items()}}
                   for m, d in detail.items()},
    }
    if INT8_320.is_file():
        q = bench_int8(threads=threads, quick=quick, seed=seed)
        result["fps"].update({k: round(v, 2) for k, v in q.items() if not k.startswith("cpu_ms")})
        result["int8_speedup"] = round(q["onnx_int8_320"] / q["onnx_shipped_fp32_320"], 3)
        result["int8_cpu_ms_1t"] = {"fp32_320": round(q["cpu_ms_fp32_320_1t"], 2),
                                    "int8_320": round(q["cpu_ms_int8_320_1t"], 2)}
        result["int8_speedup_cpu"] = round(q["cpu_ms_fp32_320_1t"] / q["cpu_ms_int8_320_1t"], 3)
        result["int8_ap_drop"] = int8_ap_drop()
    if "cuda_fp16_320" in tiny["fps"]:
        result["fps_cuda"] = {k: round(v, 1) for k, v in tiny["fps"].items() if k.startswith("cuda")}
    return result
