"""ONNX export matches torch, and the ONNX Runtime backend runs with torch not importable."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("onnxruntime")
pytest.importorskip("onnx")

from ground.detector.inference.backends import BackendDetector, OnnxBackend, TorchBackend  # noqa: E402
from ground.detector.inference.export import check_parity, export_onnx  # noqa: E402
from ground.detector.model.model import build_model  # noqa: E402

torch.set_num_threads(1)
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    torch.manual_seed(0)
    model = build_model("yolov7-tiny", num_classes=1)
    with torch.no_grad():  # a prior that puts some candidates above the thresholds
        for conv in model.head.m:
            conv.bias.view(3, -1)[:, 4] += 4.0
    path = export_onnx(model, tmp_path_factory.mktemp("onnx") / "tiny.onnx", image_size=64)
    return model, path


def test_onnx_matches_torch(exported):
    model, path = exported
    rep = check_parity(model, path, image_size=64)
    assert rep.candidates == 3 * (64 + 16 + 4)
    assert rep.max_abs_box < 1e-3 and rep.max_abs_score < 1e-5


def test_backends_give_the_same_detections(exported):
    model, path = exported
    rng = np.random.default_rng(0)
    img = rng.integers(0, 255, (48, 80, 3), dtype=np.uint8)
    a = BackendDetector(TorchBackend(model), input_size=64, conf_threshold=0.3).detect(img)
    b = BackendDetector(OnnxBackend(path), conf_threshold=0.3).detect(img)
    assert len(a) == len(b) > 0
    for da, db in zip(a, b):
        assert np.allclose([da.x1, da.y1, da.x2, da.y2], [db.x1, db.y1, db.x2, db.y2], atol=1e-2)
        assert abs(da.score - db.score) < 1e-4


_NO_TORCH = """
import json, sys
sys.modules["torch"] = None  # any 'import torch' now fails
import numpy as np
from ground.detector.inference.backends import BackendDetector, OnnxBackend
img = np.random.default_rng(0).integers(0, 255, (48, 80, 3), dtype=np.uint8)
dets = BackendDetector(OnnxBackend(sys.argv[1]), conf_threshold=0.3).detect(img)
try:
    import torch  # noqa: F401
    blocked = False
except ImportError:
    blocked = True
# the evaluation runs torch-free too
import cv2
from pathlib import Path
from ground.datasets.records import Box, ImageRecord, ObjectLabel
from ground.detector.evaluation.evaluate import detector_predictor, evaluate
Path(sys.argv[2], "0.png").write_bytes(cv2.imencode(".png", img)[1].tobytes())
rec = ImageRecord("0.png", 80, 48, (ObjectLabel(Box(0.5, 0.5, 0.3, 0.4)),))
det = BackendDetector(OnnxBackend(sys.argv[1]), conf_threshold=0.3)
report, _ = evaluate(detector_predictor(det), [rec], sys.argv[2], ["person"], rotations=(180.0,))
print(json.dumps({"blocked": blocked, "dets": [[d.x1, d.y1, d.x2, d.y2, d.score] for d in dets],
                  "sets": [s.name for s in report.sets], "torch": "torch" in sys.modules and sys.modules["torch"] is not None}))
"""


def test_onnx_inference_and_evaluation_without_torch(exported, tmp_path):
    model, path = exported
    proc = subprocess.run([sys.executable, "-c", _NO_TORCH, str(path), str(tmp_path)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["blocked"] is True and out["torch"] is False
    assert out["sets"] == ["unaugmented", "augmented"]
    img = np.random.default_rng(0).integers(0, 255, (48, 80, 3), dtype=np.uint8)
    ref = BackendDetector(TorchBackend(model), input_size=64, conf_threshold=0.3).detect(img)
    assert len(out["dets"]) == len(ref) > 0
    assert np.allclose(np.array(out["dets"])[:, :4], [[d.x1, d.y1, d.x2, d.y2] for d in ref], atol=1e-2)


def test_export_cli_and_dynamic_shapes(tmp_path):
    from panodock.harness.cli import main

    from ground.detector.model.convert import save_weights

    torch.manual_seed(1)
    model = build_model("yolov7-tiny", num_classes=1)
    weights = save_weights(model, tmp_path / "w.pth", names=["person"], half=False)
    out = tmp_path / "dyn.onnx"
    assert main(["export", "onnx", "--weights", str(weights), "--out", str(out), "--img", "64", "--dynamic"]) == 0
    backend = OnnxBackend(out)
    assert backend.input_hw is None
    pred = backend.run(np.zeros((2, 3, 96, 64), np.float32))
    assert pred.shape == (2, 3 * (12 * 8 + 6 * 4 + 3 * 2), 6)
    assert main(["export", "onnx", "--weights", str(tmp_path / "nope.pth"), "--out", str(out)]) == 2


def test_fp16_weight_storage_halves_the_file_and_keeps_outputs(exported, tmp_path):
    import shutil

    from ground.detector.inference.export import store_weights_as_fp16

    model, path = exported
    small = tmp_path / "small.onnx"
    shutil.copy(path, small)
    store_weights_as_fp16(small)
    assert small.stat().st_size < 0.55 * path.stat().st_size
    rep = check_parity(model, small, image_size=64)
    assert rep.max_abs_box < 0.5 and rep.max_abs_score < 5e-3


def test_unavailable_backends_say_so(tmp_path):
    from ground.detector.inference.backends import BackendUnavailable, TensorRTBackend

    import importlib.util

    if importlib.util.find_spec("tensorrt") is None:
        with pytest.raises(BackendUnavailable, match="TensorRT is not installed"):
            TensorRTBackend(tmp_path / "x.onnx")
    if not torch.cuda.is_available():
        with pytest.raises(BackendUnavailable, match="CUDA"):
            TorchBackend(build_model("yolov7-tiny"), device="cuda")
    with pytest.raises(FileNotFoundError):
        OnnxBackend(tmp_path / "missing.onnx")
