"""The benchmark's operation count and timing helper (the full benchmark is too slow for tests)."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from ground.detector.model.model import build_model  # noqa: E402
from panodock.harness.bench.detector import _timed, conv_gflops  # noqa: E402

torch.set_num_threads(1)


def test_conv_gflops_counts_multiply_accumulates():
    net = torch.nn.Sequential(torch.nn.Conv2d(3, 8, 3, 2, 1), torch.nn.Conv2d(8, 4, 1))
    # 8 x 16 x 16 outputs of 27 MACs, then 4 x 16 x 16 outputs of 8 MACs
    assert conv_gflops(net, 32) == pytest.approx(2 * (8 * 256 * 27 + 4 * 256 * 8) / 1e9)


def test_tiny_is_about_13_gflop_at_640():
    gflop = conv_gflops(build_model("yolov7-tiny", num_classes=1).eval(), 640)
    assert 12.5 < gflop < 13.5  # the official figure is 13.2 at 640 (with 4 classes)
    assert conv_gflops(build_model("yolov7-tiny", num_classes=1).eval(), 320) == pytest.approx(gflop / 4, rel=0.01)


def test_timed_returns_a_median():
    calls = []
    sec = _timed(lambda: calls.append(1), min_runs=5, min_seconds=0.0)
    assert len(calls) == 6 and sec >= 0.0


def test_cpu_seconds_counts_the_calling_threads_work_not_its_sleep():
    import time

    from panodock.harness.bench.detector import cpu_seconds

    def busy():
        t0 = time.thread_time()
        while time.thread_time() - t0 < 0.004:
            pass

    got = cpu_seconds({"sleep": lambda: time.sleep(0.02), "busy": busy}, rounds=3)
    assert got["sleep"] < 0.003 and 0.004 <= got["busy"] < 0.02
