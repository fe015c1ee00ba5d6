"""INT8 static quantization of the exported detector in ONNX Runtime, and its calibration record.

:func:`quantize_detector` folds the fp32 file's fp16-stored weights back to float32, quantizes it
with ``onnxruntime.quantization.quantize_static`` (QDQ format, per-channel int8 weights, uint8
activations) on letterboxed frames of a rendered synthetic data set, optionally a second time with
each concatenation's inputs at the concatenation's scale (:func:`concat_overrides`, so that the int8
concatenation copies), and writes, next to the int8 file, a calibration record
(``<model>.calibration.json``): the command that renders the frames, its seed, the frame count, the
method, the float nodes, and the SHA-256 of the fp32 source and of the int8 file. The head
(detection convolutions, sigmoid, grid and anchor arithmetic) stays in float32.

:func:`check_quantized` is what loaders call: a file with quantization operators must have its
record beside it, and the record's SHA-256 and input size must be the file's; otherwise
:class:`QuantizedModelError` says why, naming the paths. Needs onnx and onnxruntime (no torch).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

RECORD_SUFFIX = ".calibration.json"
QUANT_OPS = frozenset({"QuantizeLinear", "DequantizeLinear", "QLinearConv", "QLinearAdd", "QLinearConcat",
                       "QLinearLeakyRelu", "QLinearMul", "QLinearSigmoid", "ConvInteger", "MatMulInteger"})
METHODS = ("minmax", "entropy", "percentile")
# The head (three 1x1 detection convolutions, then sigmoid and box arithmetic) stays fp32: its
# logits feed the sigmoid and the box exponent, where uint8 steps cost near-person AP, and its
# convolutions are a tiny part of the work.
HEAD_PREFIX = "/model.77/"
# The first convolution sees the image's 3 channels, too few for the int8 kernels to beat float.
FIRST_PREFIX = "/model.0/"
# What a calibration record must hold for its model to be loaded.
RECORD_KEYS = ("int8_sha256", "fp32_sha256", "input_size", "data_command", "frames", "method")


class QuantizedModelError(ValueError):
    """A quantized model that may not be used (record missing, or not this file's)."""


def sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def record_path(model_path: str | Path) -> Path:
    p = Path(model_path)
    return p.with_name(p.stem + RECORD_SUFFIX)


def is_quantized(model: Any) -> bool:
    """Whether an ONNX ``ModelProto`` holds quantization operators."""
    return any(n.op_type in QUANT_OPS for n in model.graph.node)


def check_quantized(path: str | Path) -> dict[str, Any] | None:
    """The calibration record of a quantized ONNX file (None for a float model).

    Raises :class:`QuantizedModelError`, naming the paths, when the file is not a readable ONNX
    model, or is quantized and its record is missing, unreadable, lacks one of ``RECORD_KEYS``,
    names another file (SHA-256) or another input size.
    """
    p = Path(path)
    hw: tuple[int, int] | None = None
    try:
        import onnx
    except ImportError:  # a deployment with onnxruntime only: the operator names are plain bytes
        if not any(op.encode() in p.read_bytes() for op in ("QuantizeLinear", "QLinearConv")):
            return None
    else:
        try:
            model = onnx.load(str(p), load_external_data=False)
        except Exception as exc:  # protobuf's DecodeError derives from Exception only
            raise QuantizedModelError(f"{p}: not a readable ONNX model ({type(exc).__name__}: {exc})") from exc
        if not is_quantized(model):
            return None
        hw = _fixed_hw(model)
    rec_path = record_path(p)
    if not rec_path.is_file():
        raise QuantizedModelError(f"{p} is a quantized model without its calibration record "
                                  f"({rec_path} is missing); refusing it")
    try:
        record = json.loads(rec_path.read_text())
        missing = [k for k in RECORD_KEYS if k not in record]
        if missing:
            raise KeyError(", ".join(missing))
        want = str(record["int8_sha256"])
    except (ValueError, KeyError, TypeError) as exc:
        raise QuantizedModelError(f"{rec_path}: unreadable calibration record ({type(exc).__name__}: {exc}); "
                                  f"refusing {p}") from exc
    got = sha256(p)
    if got != want:
        raise QuantizedModelError(f"{p}: SHA-256 {got[:12]}... does not match its calibration record "
                                  f"{rec_path} ({want[:12]}...); the file is not the one calibrated; refusing it")
    if hw is not None and list(record["input_size"]) != list(hw):
        raise QuantizedModelError(f"{p} takes {hw[1]}x{hw[0]} input but its calibration record {rec_path} "
                                  f"says {record['input_size']}; refusing it")
    return record


def _fixed_hw(model: Any) -> tuple[int, int] | None:
    dims = model.graph.input[0].type.tensor_type.shape.dim
    if len(dims) == 4 and dims[2].dim_value and dims[3].dim_value:
        return int(dims[2].dim_value), int(dims[3].dim_value)
    return None


def float_model(path: str | Path) -> Any:
    """The ONNX model with fp16-stored weights (``init -> Cast(float)``) turned into float32 ones."""
    import onnx
    from onnx import TensorProto, numpy_helper

    model = onnx.load(str(path))
    graph = model.graph
    inits = {i.name: i for i in graph.initializer}
    folded: dict[str, Any] = {}
    keep_nodes = []
    for node in graph.node:
        src = node.input[0] if node.input else ""
        if (node.op_type == "Cast" and src in inits and inits[src].data_type == TensorProto.FLOAT16
                and any(a.name == "to" and a.i == TensorProto.FLOAT for a in node.attribute)):
            folded[node.output[0]] = numpy_helper.from_array(
                numpy_helper.to_array(inits[src]).astype(np.float32), node.output[0])
            continue
        keep_nodes.append(node)
    if not folded:
        return model
    used = {i for n in keep_nodes for i in n.input}
    new_inits = [i for i in graph.initializer if i.name in used] + list(folded.values())
    del graph.node[:]
    graph.node.extend(keep_nodes)
    del graph.initializer[:]
    graph.initializer.extend(new_inits)
    onnx.checker.check_model(model)
    return model


def input_hw(model: Any) -> tuple[int, int]:
    hw = _fixed_hw(model)
    if hw is None:
        raise ValueError("the model has no fixed input size; export it at one size (--img) to quantize")
    return hw


def calibration_images(root: str | Path, split: str, count: int) -> list[Path]:
    """The first ``count`` images (sorted by name, spread evenly) of a data set split."""
    from ground.detector.training.dataset import load_split

    data = load_split(str(root), split)
    paths = sorted(Path(data.root) / r.file_name for r in data.images)
    if not paths:
        raise ValueError(f"{root}: no images in split {split!r}")
    if count >= len(paths):
        return paths
    idx = np.linspace(0, len(paths) - 1, count).round().astype(int)
    return [paths[i] for i in idx]


def letterboxed(paths: Sequence[Path], hw: tuple[int, int]) -> Iterator[np.ndarray]:
    """Each image as the detector sees it: letterboxed, RGB ``(1, 3, H, W)`` float32 in [0, 1]."""
    import cv2

    from ground.detector.inference.letterbox import letterbox, to_tensor_layout

    for p in paths:
        img = cv2.imread(str(p), cv2.IMREAD_COLOR)
        if img is None:
            raise ValueError(f"{p}: not an image")
        yield to_tensor_layout([letterbox(img, hw)[0]])


@dataclass
class _Reader:
    name: str
    batches: list[np.ndarray]

    def __post_init__(self) -> None:
        self._it = iter(self.batches)

    def get_next(self) -> dict[str, np.ndarray] | None:
        x = next(self._it, None)
        return None if x is None else {self.name: x}

    def rewind(self) -> None:
        self._it = iter(self.batches)


def concat_overrides(float_model_: Any, quantized: Any, skip: Sequence[str] = ()) -> dict[str, list[dict[str, Any]]]:
    """Quantization overrides giving each concatenation's LeakyRelu inputs the scale and zero point
    of the concatenation's own output in ``quantized`` (a first pass): the int8 concatenation is
    then a copy rather than a requantization of each input. Nodes named in ``skip`` are left alone."""
    from onnx import numpy_helper

    inits = {i.name: i for i in quantized.graph.initializer}
    qparams = {n.input[0]: (numpy_helper.to_array(inits[n.input[1]]), numpy_helper.to_array(inits[n.input[2]]))
               for n in quantized.graph.node
               if n.op_type == "QuantizeLinear" and n.input[1] in inits and n.input[2] in inits}
    producer = {o: n for n in float_model_.graph.node for o in n.output}
    overrides: dict[str, list[dict[str, Any]]] = {}
    for node in float_model_.graph.node:
        if node.op_type != "Concat" or node.name in skip or node.output[0] not in qparams:
            continue
        scale, zero = qparams[node.output[0]]
        for t in node.input:
            src = producer.get(t)
            if src is not None and src.op_type == "LeakyRelu" and src.name not in skip and t not in overrides:
                overrides[t] = [{"scale": np.asarray(scale, np.float32), "zero_point": np.asarray(zero, np.uint8)}]
    return overrides


def quantize_detector(fp32_path: str | Path, out_path: str | Path, *, images: Sequence[Path],
                      method: str = "percentile", data_command: str = "", seed: int | None = None,
                      percentile: float = 99.999, quantize_head: bool = False, float_first: bool = False,
                      share_concat: bool = False) -> dict[str, Any]:
    """Write the int8 (QDQ) model and its calibration record; returns the record.

    ``float_first`` keeps the first convolution (3 input channels, for which the int8 kernels are
    slower than the float ones) in float32; ``share_concat`` quantizes twice, the second time with
    each concatenation's inputs at its output's scale (:func:`concat_overrides`).
    """
    import tempfile

    import onnx
    from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    if method not in METHODS:
        raise ValueError(f"unknown calibration method {method!r}; expected one of {METHODS}")
    src = Path(fp32_path)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    model = float_model(src)
    hw = input_hw(model)
    batches = list(letterboxed(images, hw))
    prefixes = (() if quantize_head else (HEAD_PREFIX,)) + ((FIRST_PREFIX,) if float_first else ())
    excluded = [n.name for n in model.graph.node if n.name.startswith(prefixes)] if prefixes else []
    extra: dict[str, Any] = {"ActivationSymmetric": False, "WeightSymmetric": True}
    if method == "percentile":
        extra["CalibPercentile"] = percentile
    calibrate = {"minmax": CalibrationMethod.MinMax, "entropy": CalibrationMethod.Entropy,
                 "percentile": CalibrationMethod.Percentile}[method]
    with tempfile.TemporaryDirectory() as tmp:
        plain = Path(tmp) / "float.onnx"
        prep = Path(tmp) / "prep.onnx"
        onnx.save(model, str(plain))
        quant_pre_process(str(plain), str(prep), skip_symbolic_shape=False)

        def run(dst: Path, options: dict[str, Any]) -> None:
            quantize_static(str(prep), str(dst), _Reader(model.graph.input[0].name, batches),
                            quant_format=QuantFormat.QDQ, per_channel=True, activation_type=QuantType.QUInt8,
                            weight_type=QuantType.QInt8, reduce_range=False, nodes_to_exclude=excluded,
                            calibrate_method=calibrate, extra_options=options)

        if share_concat:
            first = Path(tmp) / "first_pass.onnx"
            run(first, extra)
            shared = concat_overrides(onnx.load(str(prep)), onnx.load(str(first)), excluded)
            run(out, {**extra, "TensorQuantOverrides": shared})
        else:
            run(out, extra)
    floats = (["the head (its three 1x1 detection convolutions and the decode)"] if not quantize_head else []) + \
        (["the first convolution and its activation"] if float_first else [])
    record = {
        "model": out.name,
        "source": src.name,
        "fp32_sha256": sha256(src),
        "int8_sha256": sha256(out),
        "input_size": list(hw),
        "data_command": data_command,
        "seed": seed,
        "split": "train",
        "frames": len(batches),
        "method": method,
        "percentile": percentile if method == "percentile" else None,
        "format": "QDQ, per-channel symmetric int8 weights, asymmetric uint8 activations",
        "float_nodes": "; ".join(floats) or "none",
        "concat_inputs": "at their concatenation's output scale (second pass)" if share_concat else "own scales",
    }
    record_path(out).write_text(json.dumps(record, indent=2) + "\n")
    return record
