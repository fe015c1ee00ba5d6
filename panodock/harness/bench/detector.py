"""``panodock bench detector``: frames/s of the detector per backend and size, against matmul peak.

For YOLOv7-tiny (and YOLOv7 unless ``--quick``) at 320 and 640: eager torch (fused for inference)
and ONNX Runtime (the exported file), same thread count, plus CUDA (fp16) when a GPU is there.
The network's multiply-accumulates are counted from its convolutions; achieved GFLOP/s divided
by this machine's float32 matrix-multiply GFLOP/s (measured in the same run, same threads) is
``gflops_ratio`` (best backend, lower of the two sizes).
"""

from __future__ import annotations

import argparse
import statistics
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
    if "cuda_fp16_320" in tiny["fps"]:
        result["fps_cuda"] = {k: round(v, 1) for k, v in tiny["fps"].items() if k.startswith("cuda")}
    return result
