"""The shipped weights: load strictly, carry their metadata, and the ONNX copy agrees with them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

WEIGHTS = Path(__file__).resolve().parents[1] / "ground" / "detector" / "weights"
PTH = WEIGHTS / "yolov7_tiny_synth.pth"
ONNX = WEIGHTS / "yolov7_tiny_synth_320.onnx"

pytestmark = pytest.mark.skipif(not PTH.is_file(), reason="shipped weights not present")


def test_shipped_weights_load_and_describe_themselves():
    pytest.importorskip("torch")
    from ground.detector.model.convert import load_weights, read_weights_meta

    meta = read_weights_meta(PTH)
    assert (meta["config"], meta["num_classes"], meta["names"], meta["image_size"]) == ("yolov7-tiny", 1, ["person"], 320)
    model = load_weights(PTH)
    assert model.info.config == "yolov7-tiny" and model.num_classes == 1 and model.info.width == 1.0
    assert sum(p.numel() for p in model.parameters()) == 6_014_038 + 896 + 54  # 1 class, with implicit layers
    for s in (320, 416):
        report = json.loads((WEIGHTS / f"yolov7_tiny_synth.eval_{s}.json").read_text())
        assert [x["name"] for x in report["sets"]] == ["unaugmented", "augmented"]


def test_shipped_onnx_agrees_with_the_torch_weights():
    pytest.importorskip("torch")
    pytest.importorskip("onnxruntime")
    from ground.detector.inference.backends import BackendDetector, OnnxBackend, TorchBackend
    from ground.detector.model.convert import load_weights

    img = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    onnx = OnnxBackend(ONNX, threads=1)
    assert onnx.input_hw == (320, 320)
    a = BackendDetector(TorchBackend(load_weights(PTH), threads=1), input_size=320).raw([img])[0]
    b = BackendDetector(onnx).raw([img])[0]
    assert a.shape == b.shape == (1, 6300, 6)
    assert np.abs(a[..., 4:] - b[..., 4:]).max() < 5e-3
