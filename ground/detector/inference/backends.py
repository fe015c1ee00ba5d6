"""Inference backends and the :class:`BackendDetector` that uses them.

``TorchBackend`` (CPU, or CUDA with fp16), ``OnnxBackend`` (ONNX Runtime; needs only numpy and
onnxruntime, no torch) and ``TensorRTBackend`` (an engine built from the ONNX file, when TensorRT
is installed). Each takes an RGB ``(N, 3, H, W)`` float32 batch in ``[0, 1]`` and returns the
decoded ``(N, candidates, 5 + classes)`` array; the :class:`BackendDetector` adds letterboxing,
NMS and the mapping back to original-image pixels. torch is imported only by ``TorchBackend``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ground.detector.inference.letterbox import letterbox, to_tensor_layout
from ground.detector.inference.postprocess import Detection, filter_predictions, to_detections


class BackendUnavailable(RuntimeError):
    """A backend whose runtime is not installed or cannot run here."""


class Backend(Protocol):
    name: str

    @property
    def input_hw(self) -> tuple[int, int] | None:
        """The fixed input size, or None when any multiple of the stride works."""

    def run(self, batch: NDArray[np.float32]) -> NDArray[np.float32]:
        """Decoded predictions of an RGB ``(N, 3, H, W)`` batch in ``[0, 1]``."""


class TorchBackend:
    """A :class:`YoloModel` (fused for inference) on CPU or CUDA (fp16 on CUDA by default)."""

    name = "torch"

    def __init__(self, model: Any, *, device: str = "cpu", half: bool | None = None,
                 threads: int | None = None) -> None:
        import copy

        import torch

        if threads:
            torch.set_num_threads(threads)
        if device.startswith("cuda") and not torch.cuda.is_available():
            raise BackendUnavailable("CUDA was asked for but torch sees no GPU")
        self.device = torch.device(device)
        self.half = bool(half if half is not None else self.device.type == "cuda")
        if self.half and self.device.type != "cuda":
            raise BackendUnavailable("fp16 inference needs CUDA")
        model = copy.deepcopy(model).eval()
        model.head.export_decoded_only = False
        if not model.info.bn_fused:
            model.fuse_for_inference()
        model = model.to(self.device).to(memory_format=torch.channels_last)  # faster convolutions
        self.model = model.half() if self.half else model.float()
        self._torch = torch

    @property
    def input_hw(self) -> tuple[int, int] | None:
        return None

    def run(self, batch: NDArray[np.float32]) -> NDArray[np.float32]:
        torch = self._torch
        # Tiny activations otherwise slow CPU convolutions badly; the flag is per thread and also
        # flushes struct-decoded float32 subnormals (the int32 parameters of MAVLink), so it is on
        # only for the forward pass.
        torch.set_flush_denormal(True)
        try:
            return self._forward(torch, batch)
        finally:
            torch.set_flush_denormal(False)

    def _forward(self, torch, batch: NDArray[np.float32]) -> NDArray[np.float32]:
        with torch.inference_mode():
            x = torch.from_numpy(np.ascontiguousarray(batch)).to(self.device)
            x = (x.half() if self.half else x.float()).contiguous(memory_format=torch.channels_last)
            out = self.model(x)
            decoded = out[0] if isinstance(out, tuple) else out
            return decoded.float().cpu().numpy()


class OnnxBackend:
    """An exported ONNX model in ONNX Runtime (CPU by default; CUDA provider when asked)."""

    name = "onnx"

    def __init__(self, path: str | Path, *, providers: Sequence[str] | None = None,
                 threads: int | None = None, spinning: bool | None = None) -> None:
        try:
            import onnxruntime as ort
        except ImportError as exc:
            raise BackendUnavailable("onnxruntime is not installed (pip install onnxruntime)") from exc
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"{p}: no such ONNX file")
        from ground.detector.inference.quantize import check_quantized

        # An int8 model runs only with the calibration record that names it (QuantizedModelError).
        self.calibration = check_quantized(p)
        opts = ort.SessionOptions()
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        # Sequential execution, memory arena and pattern on, ORT_ENABLE_ALL (its NCHWc layout
        # transformer makes the convolutions fast): each measured better than the alternative
        # (docs/detector.md). spinning=False lets idle worker threads sleep (better when the CPU is
        # shared with other work); None keeps ONNX Runtime's default (spin).
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        if threads:
            opts.intra_op_num_threads = threads
            opts.inter_op_num_threads = 1
        if spinning is not None:
            opts.add_session_config_entry("session.intra_op.allow_spinning", "1" if spinning else "0")
        available = ort.get_available_providers()
        wanted = list(providers) if providers else ["CPUExecutionProvider"]
        missing = [pr for pr in wanted if pr not in available]
        if missing:
            raise BackendUnavailable(f"ONNX Runtime providers not available here: {missing} (have {available})")
        self.session = ort.InferenceSession(str(p), sess_options=opts, providers=wanted)
        inp = self.session.get_inputs()[0]
        self.input_name = inp.name
        shape = inp.shape
        self._hw = (int(shape[2]), int(shape[3])) if all(isinstance(s, int) for s in shape[2:4]) else None
        self._batch = int(shape[0]) if isinstance(shape[0], int) else None
        out = self.session.get_outputs()[0]
        self._binding = None
        if all(isinstance(d, int) for d in out.shape) and wanted == ["CPUExecutionProvider"]:
            # Fixed output shape on CPU: bind a preallocated output buffer (no allocation per call).
            self._out = np.empty(tuple(out.shape), dtype=np.float32)
            self._binding = self.session.io_binding()
            self._binding.bind_output(out.name, "cpu", 0, np.float32, self._out.shape, self._out.ctypes.data)

    @property
    def input_hw(self) -> tuple[int, int] | None:
        return self._hw

    def run(self, batch: NDArray[np.float32]) -> NDArray[np.float32]:
        batch = np.ascontiguousarray(batch, dtype=np.float32)
        if self._batch is not None and batch.shape[0] != self._batch:
            return np.concatenate([self.run(batch[i:i + 1]) for i in range(batch.shape[0])])
        if self._binding is not None:
            self._binding.bind_cpu_input(self.input_name, batch)
            self.session.run_with_iobinding(self._binding)
            return self._out.copy()
        return self.session.run(None, {self.input_name: batch})[0]


class TensorRTBackend:
    """A TensorRT engine built from the exported ONNX file (needs tensorrt and a CUDA GPU)."""

    name = "tensorrt"

    def __init__(self, onnx_path: str | Path, *, fp16: bool = True, workspace_mb: int = 1024) -> None:
        try:
            import tensorrt as trt
            import torch
        except ImportError as exc:
            raise BackendUnavailable(
                "TensorRT is not installed here: install NVIDIA's tensorrt Python package (and a CUDA "
                "torch for the buffers), or use the onnx / torch backends") from exc
        if not torch.cuda.is_available():
            raise BackendUnavailable("TensorRT needs a CUDA GPU; none is visible")
        self._torch = torch
        logger = trt.Logger(trt.Logger.WARNING)
        builder = trt.Builder(logger)
        network = builder.create_network(1 << int(trt.NetworkDefinitionCreationFlag.EXPLICIT_BATCH))
        parser = trt.OnnxParser(network, logger)
        if not parser.parse(Path(onnx_path).read_bytes()):
            errors = "; ".join(str(parser.get_error(i)) for i in range(parser.num_errors))
            raise BackendUnavailable(f"TensorRT could not parse {onnx_path}: {errors}")
        config = builder.create_builder_config()
        config.set_memory_pool_limit(trt.MemoryPoolType.WORKSPACE, workspace_mb << 20)
        if fp16 and builder.platform_has_fast_fp16:
            config.set_flag(trt.BuilderFlag.FP16)
        engine_bytes = builder.build_serialized_network(network, config)
        if engine_bytes is None:
            raise BackendUnavailable("TensorRT failed to build an engine")
        self.engine = trt.Runtime(logger).deserialize_cuda_engine(engine_bytes)
        self.context = self.engine.create_execution_context()
        self.in_name = self.engine.get_tensor_name(0)
        self.out_name = self.engine.get_tensor_name(1)
        shape = tuple(self.engine.get_tensor_shape(self.in_name))
        self._hw = (int(shape[2]), int(shape[3]))

    @property
    def input_hw(self) -> tuple[int, int] | None:
        return self._hw

    def run(self, batch: NDArray[np.float32]) -> NDArray[np.float32]:
        torch = self._torch
        outs = []
        for i in range(batch.shape[0]):
            x = torch.from_numpy(np.ascontiguousarray(batch[i:i + 1])).cuda()
            out_shape = tuple(self.engine.get_tensor_shape(self.out_name))
            y = torch.empty(out_shape, dtype=torch.float32, device="cuda")
            self.context.set_tensor_address(self.in_name, x.data_ptr())
            self.context.set_tensor_address(self.out_name, y.data_ptr())
            self.context.execute_async_v3(torch.cuda.current_stream().cuda_stream)
            torch.cuda.synchronize()
            outs.append(y.cpu().numpy())
        return np.concatenate(outs)


class BackendDetector:
    """A network on an inference backend, with its input size and NMS settings: letterbox, run the
    backend, NMS, boxes in original pixels (of a BGR image).

    ``input_size`` is used when the backend has no fixed input (a multiple of 32).
    """

    def __init__(self, backend: Backend, *, input_size: int = 640, conf_threshold: float = 0.4,
                 iou_threshold: float = 0.45, max_detections: int = 300,
                 classes: tuple[int, ...] | None = None) -> None:
        if input_size <= 0 or input_size % 32:
            raise ValueError(f"input_size must be a positive multiple of 32, got {input_size}")
        self.backend = backend
        self.input_hw = backend.input_hw or (input_size, input_size)
        self.conf_threshold = conf_threshold
        self.iou_threshold = iou_threshold
        self.max_detections = max_detections
        self.classes = classes

    def raw(self, images: Sequence[NDArray[np.uint8]]) -> tuple[NDArray[np.float32], list[Any]]:
        """Decoded predictions for BGR images and each image's letterbox."""
        boxed, boxes = zip(*(letterbox(im, self.input_hw) for im in images))
        return self.backend.run(to_tensor_layout(list(boxed))), list(boxes)

    def detect_batch(self, images: Sequence[NDArray[np.uint8]], *, conf_threshold: float | None = None,
                     iou_threshold: float | None = None) -> list[list[Detection]]:
        if not images:
            return []
        pred, lbs = self.raw(images)
        conf = self.conf_threshold if conf_threshold is None else conf_threshold
        iou = self.iou_threshold if iou_threshold is None else iou_threshold
        return [to_detections(filter_predictions(p, conf_threshold=conf, iou_threshold=iou,
                                                 max_detections=self.max_detections, classes=self.classes), lb)
                for p, lb in zip(pred, lbs)]

    def detect(self, image: NDArray[np.uint8], **kwargs: float) -> list[Detection]:
        """Detections in one BGR ``(H, W, 3)`` uint8 image, in its pixels."""
        return self.detect_batch([image], **kwargs)[0]
