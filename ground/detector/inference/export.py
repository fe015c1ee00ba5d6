"""ONNX export of a :class:`YoloModel`, fused for inference, and a parity check against torch.

The exported graph takes ``images`` (RGB ``(N, 3, H, W)`` float32 in ``[0, 1]``) and returns
``predictions`` ``(N, candidates, 5 + classes)``: centre x, centre y, width, height in input
pixels, objectness and class probabilities; NMS stays outside the graph (numpy, see
:mod:`ground.detector.inference.nms`) so that the same post-processing serves every backend.
"""

from __future__ import annotations

import copy
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ground.detector.model.model import YoloModel

DEFAULT_OPSET = 17


@dataclass(frozen=True)
class ParityReport:
    """Largest absolute differences between torch and ONNX Runtime on the same input."""

    max_abs_box: float
    max_abs_score: float
    candidates: int


def fused_copy(model: YoloModel) -> YoloModel:
    """A copy of ``model`` in eval mode with implicit layers, RepConv and batch norms folded."""
    m = copy.deepcopy(model).float().cpu().eval()
    return m.fuse_for_inference()


def export_onnx(model: YoloModel, path: str | Path, *, image_size: int | tuple[int, int] = 640,
                batch: int = 1, dynamic: bool = False, opset: int = DEFAULT_OPSET) -> Path:
    """Write ``model`` as ONNX (fixed ``batch`` x 3 x H x W unless ``dynamic``); returns the path."""
    h, w = (image_size, image_size) if isinstance(image_size, int) else image_size
    stride = model.max_stride
    if h <= 0 or w <= 0 or h % stride or w % stride:
        raise ValueError(f"image size must be positive multiples of {stride}, got {h}x{w}")
    if batch < 1:
        raise ValueError(f"batch must be at least 1, got {batch}")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    m = fused_copy(model)
    m.head.export_decoded_only = True
    dummy = torch.zeros(batch, 3, h, w)
    axes = {"images": {0: "batch", 2: "height", 3: "width"}, "predictions": {0: "batch", 1: "candidates"}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(m, (dummy,), str(out), input_names=["images"], output_names=["predictions"],
                          opset_version=opset, do_constant_folding=True, dynamo=False,
                          dynamic_axes=axes if dynamic else None)
    return out


def store_weights_as_fp16(path: str | Path, *, min_elements: int = 16) -> Path:
    """Rewrite an ONNX file so its large float weights are stored as fp16 (half the file size).

    Each such weight becomes an fp16 initializer followed by a ``Cast`` to float32; ONNX Runtime
    folds the casts when it loads the model, so inference still runs in float32 (outputs change
    only by the weights' rounding to fp16).
    """
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    p = Path(path)
    model = onnx.load(str(p))
    graph = model.graph
    casts = []
    keep = []
    for init in graph.initializer:
        arr = numpy_helper.to_array(init)
        if init.data_type == TensorProto.FLOAT and arr.size >= min_elements:
            half = numpy_helper.from_array(arr.astype(np.float16), init.name + "_fp16")
            keep.append(half)
            casts.append(helper.make_node("Cast", [half.name], [init.name], to=TensorProto.FLOAT,
                                          name=init.name + "_cast"))
        else:
            keep.append(init)
    del graph.initializer[:]
    graph.initializer.extend(keep)
    nodes = casts + list(graph.node)
    del graph.node[:]
    graph.node.extend(nodes)
    onnx.checker.check_model(model)
    onnx.save(model, str(p))
    return p


def check_parity(model: YoloModel, onnx_path: str | Path, *, image_size: int | tuple[int, int] = 640,
                 batch: int = 1, seed: int = 0) -> ParityReport:
    """Run torch and ONNX Runtime on the same random batch and compare their outputs."""
    import onnxruntime as ort

    h, w = (image_size, image_size) if isinstance(image_size, int) else image_size
    x = np.random.default_rng(seed).random((batch, 3, h, w), dtype=np.float32)
    m = fused_copy(model)
    with torch.inference_mode():
        ref = m(torch.from_numpy(x))[0].numpy()
    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    got = sess.run(None, {sess.get_inputs()[0].name: x})[0]
    if got.shape != ref.shape:
        raise ValueError(f"ONNX output shape {got.shape} differs from torch's {ref.shape}")
    return ParityReport(float(np.abs(got[..., :4] - ref[..., :4]).max()),
                        float(np.abs(got[..., 4:] - ref[..., 4:]).max()), int(ref.shape[1]))
