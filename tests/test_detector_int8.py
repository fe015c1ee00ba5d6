"""The int8 detector: its calibration record is required and must name the file; input size check."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("onnxruntime")
pytest.importorskip("onnx")

from ground.detector.inference.quantize import QuantizedModelError, check_quantized, record_path, sha256  # noqa: E402
from ground.pipeline.detectors import DetectorUnavailable, build_yolo_detector  # noqa: E402

WEIGHTS = Path(__file__).resolve().parents[1] / "ground" / "detector" / "weights"
INT8 = WEIGHTS / "yolov7_tiny_synth_320_int8.onnx"
FP32 = WEIGHTS / "yolov7_tiny_synth_320.onnx"

pytestmark = pytest.mark.skipif(not INT8.is_file(), reason="int8 weights not present")


def test_shipped_record_names_both_files_and_the_calibration_set():
    record = check_quantized(INT8)
    assert record is not None
    assert record["int8_sha256"] == sha256(INT8) and record["fp32_sha256"] == sha256(FP32)
    assert record["method"] in ("minmax", "entropy", "percentile") and record["frames"] >= 32
    assert "--seed 1001" in record["data_command"] and "--seed 7 " not in record["data_command"]
    assert check_quantized(FP32) is None  # a float model needs no record


def test_int8_loads_like_fp32_and_agrees_roughly(tmp_path):
    det = build_yolo_detector(INT8, backend="onnx", input_size=320, threads=1)
    ref = build_yolo_detector(FP32, backend="onnx", input_size=320, threads=1)
    img = np.random.default_rng(0).integers(0, 255, (240, 320, 3), dtype=np.uint8)
    a, b = det.inner.raw([img])[0], ref.inner.raw([img])[0]
    assert a.shape == b.shape == (1, 6300, 6)
    assert np.abs(a[..., 4] - b[..., 4]).max() < 0.2  # objectness, int8 body vs fp32


def test_int8_without_record_is_refused(tmp_path):
    model = tmp_path / "m_int8.onnx"
    shutil.copy(INT8, model)
    with pytest.raises(QuantizedModelError, match="without its calibration record"):
        check_quantized(model)
    with pytest.raises(DetectorUnavailable, match="calibration record"):
        build_yolo_detector(model, backend="onnx", input_size=320)


def test_int8_whose_record_names_another_file_is_refused(tmp_path):
    model = tmp_path / "m_int8.onnx"
    shutil.copy(INT8, model)
    record = json.loads(record_path(INT8).read_text())
    record["int8_sha256"] = "0" * 64
    record_path(model).write_text(json.dumps(record))
    with pytest.raises(DetectorUnavailable, match="does not match its calibration record"):
        build_yolo_detector(model, backend="onnx", input_size=320)
    record_path(model).write_text("{not json")
    with pytest.raises(DetectorUnavailable, match="unreadable calibration record"):
        build_yolo_detector(model, backend="onnx", input_size=320)


def test_fixed_input_size_other_than_the_setting_is_refused_in_one_line():
    for model in (FP32, INT8):
        with pytest.raises(DetectorUnavailable) as exc:
            build_yolo_detector(model, backend="onnx", input_size=640)
        assert "320x320" in str(exc.value) and "PDG_INPUT_SIZE is 640" in str(exc.value)
        assert "\n" not in str(exc.value)


def test_bench_reads_the_cached_ap_drop():
    from panodock.harness.bench.detector import int8_ap_drop

    drop = int8_ap_drop()
    assert set(drop) >= {"all", "near_50", "source", "augmented"}
    assert -1.0 < drop["all"] < 1.0 and "cached" in drop["source"]
