"""Bad input to the int8 detector, on a tiny synthetic network quantized in the test.

A quantized file is refused, with a reason naming the paths, when its calibration record is missing,
unreadable, incomplete, or names another file or input size; a file that is not ONNX is refused
rather than crashing; a fixed input size other than ``PDG_INPUT_SIZE`` is refused at start in one
line, by the builder and by ``panodock ground``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

onnx = pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")

from onnx import TensorProto, helper, numpy_helper  # noqa: E402

from ground.detector.inference.quantize import (  # noqa: E402
    RECORD_KEYS, QuantizedModelError, check_quantized, quantize_detector, record_path, sha256)
from ground.pipeline.detectors import DetectorUnavailable, build_yolo_detector  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SIZE = 160  # the smallest PDG_INPUT_SIZE
OTHER = 192


def _tiny_fp32(path: Path, size: int = SIZE) -> Path:
    """Conv -> LeakyRelu -> (1, size*size, 6) sigmoid: the decoded layout the backends return."""
    rng = np.random.default_rng(0)
    w = numpy_helper.from_array(rng.normal(0, 0.3, (6, 3, 3, 3)).astype(np.float32), "w")
    b = numpy_helper.from_array(np.zeros(6, np.float32), "b")
    shape = numpy_helper.from_array(np.array([1, 6, -1], np.int64), "shape")
    nodes = [
        helper.make_node("Conv", ["images", "w", "b"], ["c"], name="/model.0/conv/Conv", pads=[1, 1, 1, 1]),
        helper.make_node("LeakyRelu", ["c"], ["a"], name="/model.0/act/LeakyRelu", alpha=0.1),
        helper.make_node("Reshape", ["a", "shape"], ["r"], name="/reshape"),
        helper.make_node("Transpose", ["r"], ["t"], name="/transpose", perm=[0, 2, 1]),
        helper.make_node("Sigmoid", ["t"], ["output"], name="/sigmoid"),
    ]
    graph = helper.make_graph(
        nodes, "tiny", [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, size, size])],
        [helper.make_tensor_value_info("output", TensorProto.FLOAT, [1, size * size, 6])], [w, b, shape])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    """The tiny fp32 file and its int8 version with the record quantize_detector writes."""
    tmp = tmp_path_factory.mktemp("int8")
    rng = np.random.default_rng(1)
    images = []
    for k in range(4):
        images.append(tmp / f"{k}.png")
        cv2.imwrite(str(images[-1]), rng.integers(0, 255, (SIZE, SIZE, 3), dtype=np.uint8))
    fp32 = _tiny_fp32(tmp / "tiny.onnx")
    int8 = tmp / "tiny_int8.onnx"
    quantize_detector(fp32, int8, images=images, method="minmax", data_command="test frames", seed=1)
    return fp32, int8


def _copy(src: Path, folder: Path, *, record: dict | str | None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    dst = folder / src.name
    dst.write_bytes(src.read_bytes())
    if record is not None:
        record_path(dst).write_text(record if isinstance(record, str) else json.dumps(record))
    return dst


def _record(int8: Path) -> dict:
    return json.loads(record_path(int8).read_text())


def test_the_quantizer_writes_a_record_that_names_the_file_and_the_calibration(models):
    fp32, int8 = models
    record = check_quantized(int8)
    assert record is not None and set(RECORD_KEYS) <= set(record)
    assert record["int8_sha256"] == sha256(int8) and record["fp32_sha256"] == sha256(fp32)
    assert record["input_size"] == [SIZE, SIZE] and record["frames"] == 4 and record["method"] == "minmax"
    assert check_quantized(fp32) is None
    det = build_yolo_detector(int8, backend="onnx", input_size=SIZE, threads=1)
    assert det.inner.raw([np.zeros((SIZE, SIZE, 3), np.uint8)])[0].shape == (1, SIZE * SIZE, 6)


def test_missing_record_is_refused_naming_both_paths(models, tmp_path):
    model = _copy(models[1], tmp_path, record=None)
    with pytest.raises(DetectorUnavailable) as exc:
        build_yolo_detector(model, backend="onnx", input_size=SIZE)
    assert str(exc.value) == (f"{model} is a quantized model without its calibration record "
                              f"({record_path(model)} is missing); refusing it")
    # TensorRT would build from a QDQ file as it is: the record is checked before any backend
    with pytest.raises(DetectorUnavailable, match="without its calibration record"):
        build_yolo_detector(model, backend="tensorrt", input_size=SIZE)


def test_a_record_of_another_file_is_refused(models, tmp_path):
    record = _record(models[1])
    record["int8_sha256"] = "ab" * 32
    model = _copy(models[1], tmp_path, record=record)
    with pytest.raises(DetectorUnavailable) as exc:
        build_yolo_detector(model, backend="onnx", input_size=SIZE)
    got = sha256(model)
    assert str(exc.value) == (f"{model}: SHA-256 {got[:12]}... does not match its calibration record "
                              f"{record_path(model)} (abababababab...); the file is not the one calibrated; "
                              f"refusing it")


def test_a_record_of_another_input_size_is_refused(models, tmp_path):
    record = _record(models[1])
    record["input_size"] = [OTHER, OTHER]
    model = _copy(models[1], tmp_path, record=record)
    with pytest.raises(QuantizedModelError) as exc:
        check_quantized(model)
    assert str(exc.value) == (f"{model} takes {SIZE}x{SIZE} input but its calibration record {record_path(model)} "
                              f"says [{OTHER}, {OTHER}]; refusing it")


@pytest.mark.parametrize("text, reason", [
    ("{not json", "JSONDecodeError"),
    ("[1, 2]", "KeyError"),
    ('{"int8_sha256": "x"}', "KeyError: 'fp32_sha256, input_size, data_command, frames, method'"),
])
def test_an_unreadable_or_incomplete_record_is_refused(models, tmp_path, text, reason):
    model = _copy(models[1], tmp_path, record=text)
    with pytest.raises(DetectorUnavailable) as exc:
        build_yolo_detector(model, backend="onnx", input_size=SIZE)
    message = str(exc.value)
    assert message.startswith(f"{record_path(model)}: unreadable calibration record ({reason}")
    assert message.endswith(f"refusing {model}") and "\n" not in message


def test_a_file_that_is_not_onnx_is_refused_not_a_crash(tmp_path):
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a model at all")
    with pytest.raises(DetectorUnavailable, match=f"^{bad}: not a readable ONNX model"):
        build_yolo_detector(bad, backend="onnx", input_size=SIZE)


def test_an_input_size_other_than_the_parameter_is_refused_in_one_line(models):
    for model in models:
        with pytest.raises(DetectorUnavailable) as exc:
            build_yolo_detector(model, backend="onnx", input_size=OTHER)
        assert str(exc.value) == (f"{model} takes {SIZE}x{SIZE} input but PDG_INPUT_SIZE is {OTHER}: "
                                  f"set PDG_INPUT_SIZE={SIZE} or use a model exported at {OTHER}")


def test_ground_says_so_at_start_and_exits(models, tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    cv2.imwrite(str(folder / "000.png"), np.zeros((SIZE, SIZE, 3), np.uint8))
    base = [sys.executable, "-m", "panodock", "ground", "--source", str(folder), "--link", "none",
            "--params", str(tmp_path / "p.json"), "--no-realtime"]
    size = subprocess.run([*base, "--weights", str(models[1]), "--set", f"PDG_INPUT_SIZE={OTHER}"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert size.returncode == 2 and size.stderr.strip().splitlines() == [
        f"panodock ground: error: detector: {models[1]} takes {SIZE}x{SIZE} input but PDG_INPUT_SIZE is {OTHER}: "
        f"set PDG_INPUT_SIZE={SIZE} or use a model exported at {OTHER}; fix it, or run with --allow-degraded"]
    unrecorded = _copy(models[1], tmp_path / "alone", record=None)
    missing = subprocess.run([*base, "--weights", str(unrecorded), "--set", f"PDG_INPUT_SIZE={SIZE}"], cwd=ROOT,
                             capture_output=True, text=True, timeout=120)
    assert missing.returncode == 2 and missing.stderr.strip().splitlines() == [
        f"panodock ground: error: detector: {unrecorded} is a quantized model without its calibration record "
        f"({record_path(unrecorded)} is missing); refusing it; fix it, or run with --allow-degraded"]
