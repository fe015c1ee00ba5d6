"""Detectors the pipeline can use: the YOLOv7 network through a backend, and an oracle.

- :class:`YoloDetector` adapts :class:`ground.detector.inference.backends.BackendDetector` (torch,
  ONNX Runtime or TensorRT) to the pipeline: it crops the frame to the fisheye circle's square first
  (a wide sensor with a round image wastes most of a letterbox otherwise), blacks out what lies
  outside the circle, and maps the boxes back to the full frame.
- :class:`OracleDetector` reads the boxes of synthetic frames from the renderer's labels, with
  optional misses and box noise: the pipeline, its tests and the closed-loop ``camera`` mode then
  run without trained weights. It refuses frames that carry no labels.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ground.pipeline.types import CameraFrame, DetectedBox
from panodock.fisheye import FisheyeCamera

if TYPE_CHECKING:
    from ground.pipeline.settings import PipelineSettings

WEIGHT_SUFFIXES = (".pt", ".pth", ".safetensors", ".npz")
BACKENDS = ("torch", "onnx", "tensorrt")


# The network that ships in the package: YOLOv7-tiny trained on synthetic pad frames, exported for
# ONNX Runtime at its evaluated input size (ground/detector/weights/*.eval_320.json).
SHIPPED_DETECTOR = Path(__file__).resolve().parents[1] / "detector" / "weights" / "yolov7_tiny_synth_320.onnx"
SHIPPED_INPUT_SIZE = 320


class DetectorUnavailable(RuntimeError):
    """The detector could not be built (weights missing, backend not installed, bad file)."""


@dataclass(frozen=True)
class CircleCrop:
    """The square around the fisheye circle, clipped to the image, and the circle's mask in it."""

    x0: int
    y0: int
    x1: int
    y1: int
    mask: NDArray[np.uint8] | None

    @classmethod
    def for_camera(cls, camera: FisheyeCamera, *, mask_outside: bool = True) -> CircleCrop:
        x0 = max(0, int(math.floor(camera.cx - camera.radius)))
        y0 = max(0, int(math.floor(camera.cy - camera.radius)))
        x1 = min(camera.width, int(math.ceil(camera.cx + camera.radius)))
        y1 = min(camera.height, int(math.ceil(camera.cy + camera.radius)))
        if x1 <= x0 or y1 <= y0:
            raise ValueError(f"the fisheye circle lies outside the {camera.width}x{camera.height} image")
        mask = None
        if mask_outside:
            inside = camera.circle_mask()[y0:y1, x0:x1]
            if not inside.all():
                mask = inside.astype(np.uint8)[..., None]
        return cls(x0, y0, x1, y1, mask)

    def apply(self, image: NDArray[np.uint8]) -> NDArray[np.uint8]:
        view = image[self.y0:self.y1, self.x0:self.x1]
        if self.mask is not None and view.shape[:2] == self.mask.shape[:2]:
            return view * self.mask
        return view


class YoloDetector:
    """A :class:`ground.detector.inference.backends.BackendDetector` behind the pipeline's
    :class:`~ground.pipeline.types.FrameDetector` protocol."""

    def __init__(self, inner: Any, *, crop: CircleCrop | None = None, name: str = "yolo") -> None:
        self.inner = inner
        self.crop = crop
        self.name = name
        self.conf_threshold: float | None = None  # None: the inner detector's own
        self.iou_threshold: float | None = None

    def apply(self, settings: PipelineSettings) -> None:
        """Take the confidence and NMS IoU thresholds (``PDG_CONF_THR``, ``PDG_IOU_THR``)."""
        self.conf_threshold = settings.conf_threshold
        self.iou_threshold = settings.iou_threshold

    def detect(self, frame: CameraFrame) -> list[DetectedBox]:
        image = frame.image if self.crop is None else self.crop.apply(frame.image)
        ox, oy = (0, 0) if self.crop is None else (self.crop.x0, self.crop.y0)
        kwargs = {}
        if self.conf_threshold is not None:
            kwargs["conf_threshold"] = self.conf_threshold
        if self.iou_threshold is not None:
            kwargs["iou_threshold"] = self.iou_threshold
        found = self.inner.detect(np.ascontiguousarray(image), **kwargs)
        return [DetectedBox(d.x1 + ox, d.y1 + oy, d.x2 + ox, d.y2 + oy, float(d.score)) for d in found]


class OracleDetector:
    """Boxes from a synthetic frame's labels: each visible person detected, minus misses, plus noise.

    ``miss_rate`` is the chance a person is missed in a frame, ``box_noise`` the standard deviation
    of each box edge as a fraction of the box size. People showing fewer than ``min_pixels`` pixels
    or less than ``min_visibility`` of themselves are not seen (as the data set leaves them out).
    """

    name = "oracle"

    def __init__(self, *, miss_rate: float = 0.0, box_noise: float = 0.0, score: float = 0.9,
                 min_visibility: float = 0.2, min_pixels: int = 40, seed: int = 0) -> None:
        if not 0.0 <= miss_rate <= 1.0 or box_noise < 0:
            raise ValueError(f"miss rate must be within 0..1 and box noise >= 0, got {miss_rate}, {box_noise}")
        self.miss_rate = miss_rate
        self.box_noise = box_noise
        self.score = score
        self.min_visibility = min_visibility
        self.min_pixels = min_pixels
        self._rng = np.random.default_rng(seed)

    def detect(self, frame: CameraFrame) -> list[DetectedBox]:
        if frame.truth is None:
            raise ValueError("the oracle detector needs synthetic frames (with labels); this frame has none")
        h, w = frame.image.shape[:2]
        out = []
        for person in frame.truth:
            if person.box is None or person.visibility < self.min_visibility or person.visible_pixels < self.min_pixels:
                continue
            if self.miss_rate and self._rng.random() < self.miss_rate:
                continue
            cx, cy, bw, bh = person.box
            x1, y1, x2, y2 = (cx - bw / 2) * w, (cy - bh / 2) * h, (cx + bw / 2) * w, (cy + bh / 2) * h
            if self.box_noise:
                jitter = self._rng.normal(0.0, self.box_noise, 4) * np.array([bw * w, bh * h, bw * w, bh * h])
                x1, y1, x2, y2 = x1 + jitter[0], y1 + jitter[1], x2 + jitter[2], y2 + jitter[3]
                x1, x2 = sorted((x1, x2))
                y1, y2 = sorted((y1, y2))
            out.append(DetectedBox(float(x1), float(y1), float(x2), float(y2), self.score, person.track_id))
        return out


def build_yolo_detector(weights: str | Path, *, backend: str = "onnx", input_size: int = 640,
                        conf_threshold: float = 0.4, iou_threshold: float = 0.45,
                        camera: FisheyeCamera | None = None, device: str = "cpu",
                        threads: int | None = None) -> YoloDetector:
    """A YOLOv7 detector from a weights file (``.pt``/``.safetensors``/``.npz``) or an ONNX file.

    ``backend="onnx"`` with a weights file exports it to a temporary ONNX file first;
    ``"tensorrt"`` builds an engine from the ONNX file. An int8 ONNX file (``*_int8.onnx``) loads like
    the fp32 one, but only beside its calibration record whose SHA-256 is the file's; a file with a
    fixed input size other than ``input_size`` (``PDG_INPUT_SIZE``) is refused too. Raises
    :class:`DetectorUnavailable` with the reason.
    """
    if backend not in BACKENDS:
        raise DetectorUnavailable(f"unknown backend {backend!r}; expected one of {BACKENDS}")
    path = Path(weights)
    if not path.is_file():
        raise DetectorUnavailable(f"{path}: no such detector weights file")
    try:
        from ground.detector.inference import backends as bk
    except ImportError as exc:
        raise DetectorUnavailable(f"the detector package cannot be imported: {exc}") from exc
    try:
        if path.suffix == ".onnx":
            if backend == "torch":
                raise DetectorUnavailable("an .onnx file runs on the onnx or tensorrt backend, not torch")
            _check_record(path)  # before any backend: TensorRT would take a QDQ file as it is
            runtime = bk.TensorRTBackend(path) if backend == "tensorrt" else bk.OnnxBackend(path, threads=threads)
            fixed = runtime.input_hw
            if fixed is not None and fixed != (input_size, input_size):
                raise DetectorUnavailable(
                    f"{path} takes {fixed[1]}x{fixed[0]} input but PDG_INPUT_SIZE is {input_size}: "
                    f"set PDG_INPUT_SIZE={fixed[0]} or use a model exported at {input_size}")
        elif path.suffix in WEIGHT_SUFFIXES:
            from ground.detector.model.convert import load_weights

            model = load_weights(path)
            if backend == "torch":
                runtime = bk.TorchBackend(model, device=device, threads=threads)
            else:
                runtime = _exported(model, input_size, backend, bk, threads)
        else:
            raise DetectorUnavailable(f"{path}: expected .onnx or weights ({', '.join(WEIGHT_SUFFIXES)})")
        inner = bk.BackendDetector(runtime, input_size=input_size, conf_threshold=conf_threshold,
                                   iou_threshold=iou_threshold, classes=(0,))
    except DetectorUnavailable:
        raise
    except (bk.BackendUnavailable, OSError, ValueError, RuntimeError) as exc:
        raise DetectorUnavailable(f"{path}: {exc}") from exc
    crop = CircleCrop.for_camera(camera) if camera is not None else None
    return YoloDetector(inner, crop=crop, name=f"yolo/{runtime.name}")


def _check_record(path: Path) -> None:
    """Refuse a quantized file without the calibration record that names it (the reason, one line)."""
    try:
        from ground.detector.inference.quantize import QuantizedModelError, check_quantized
    except ImportError:
        return  # the check runs again in OnnxBackend where onnxruntime is there
    try:
        check_quantized(path)
    except QuantizedModelError as exc:
        raise DetectorUnavailable(str(exc)) from exc


def _exported(model: Any, input_size: int, backend: str, bk: Any, threads: int | None) -> Any:
    from ground.detector.inference.export import export_onnx

    folder = Path(tempfile.mkdtemp(prefix="panodock-onnx-"))
    onnx_path = export_onnx(model, folder / "detector.onnx", image_size=input_size)
    return bk.TensorRTBackend(onnx_path) if backend == "tensorrt" else bk.OnnxBackend(onnx_path, threads=threads)
