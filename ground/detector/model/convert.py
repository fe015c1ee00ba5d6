"""Loading official YOLOv7 / YOLOv7-tiny weights into :class:`YoloModel` with ``strict=True``.

The official ``.pt`` files are pickles of the official repository's classes, not plain tensors.
Two ways in:

1. **Plain state dict (safe, recommended).** In the official repository's environment::

       import torch
       ckpt = torch.load("yolov7-tiny.pt", map_location="cpu")
       sd = {k: v.float() for k, v in (ckpt.get("ema") or ckpt["model"]).state_dict().items()}
       torch.save(sd, "yolov7-tiny_state.pth")

   then here ``load_weights("yolov7-tiny_state.pth")`` (or ``panodock export onnx --weights``).
   ``.pth`` / ``.pt`` holding a dict of tensors (optionally under ``"model"`` or
   ``"state_dict"``), ``.npz`` and ``.safetensors`` files are read.
2. **The official ``.pt`` directly** (``read_official_checkpoint``, opt-in): it is unpickled with
   stand-ins for the official classes and an allow-list of torch classes, so neither the official
   code nor arbitrary pickled callables are needed; the tensors are then taken out by name.

The layout is recognised from the keys: which network (``model.77`` or ``model.105`` is the head),
the number of classes (head output channels / 3 - 5), training (``ia`` / ``im`` present) or deploy
layout, RepConv re-parameterised (``rbr_reparam``) or not, batch norm fused or not.
"""

from __future__ import annotations

import json
import pickle
import re
import types
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from ground.detector.model.config import CONFIGS
from ground.detector.model.layers import Conv
from ground.detector.model.model import ModelInfo, YoloModel, build_model


class WeightsError(ValueError):
    """Weights that cannot be read or do not fit the network."""


# ----------------------------------------------------------------------------- reading files

def _safetensors_read(path: Path) -> dict[str, torch.Tensor]:
    dtypes = {"F32": np.float32, "F16": np.float16, "F64": np.float64, "I64": np.int64,
              "I32": np.int32, "U8": np.uint8, "I8": np.int8, "BOOL": np.bool_}
    data = path.read_bytes()
    if len(data) < 8:
        raise WeightsError(f"{path}: too short for a safetensors file")
    n = int.from_bytes(data[:8], "little")
    try:
        header = json.loads(data[8:8 + n])
    except ValueError as exc:
        raise WeightsError(f"{path}: bad safetensors header: {exc}") from exc
    base = 8 + n
    out: dict[str, torch.Tensor] = {}
    for key, entry in header.items():
        if key == "__metadata__":
            continue
        if entry["dtype"] not in dtypes:
            raise WeightsError(f"{path}: {key}: unsupported dtype {entry['dtype']}")
        lo, hi = entry["data_offsets"]
        arr = np.frombuffer(data[base + lo:base + hi], dtype=dtypes[entry["dtype"]]).reshape(entry["shape"])
        out[key] = torch.from_numpy(arr.copy())
    return out


def _unwrap(obj: Any, path: Path) -> dict[str, torch.Tensor]:
    if isinstance(obj, Mapping):
        for key in ("ema", "model", "state_dict", "model_state"):
            inner = obj.get(key)
            if isinstance(inner, Mapping) and inner and all(isinstance(v, torch.Tensor) for v in inner.values()):
                return dict(inner)
        if obj and all(isinstance(v, torch.Tensor) for v in obj.values()):
            return dict(obj)
    raise WeightsError(f"{path}: no state dict (a mapping of names to tensors) found")


def read_state_file(path: str | Path) -> dict[str, torch.Tensor]:
    """The tensors in a ``.pth``/``.pt``, ``.npz`` or ``.safetensors`` file, as float32."""
    p = Path(path)
    if not p.is_file():
        raise WeightsError(f"{p}: no such file")
    if p.suffix == ".safetensors":
        sd = _safetensors_read(p)
    elif p.suffix == ".npz":
        with np.load(p, allow_pickle=False) as z:
            sd = {k: torch.from_numpy(z[k].copy()) for k in z.files}
    else:
        try:
            obj = torch.load(p, map_location="cpu", weights_only=True)
        except pickle.UnpicklingError as exc:
            raise WeightsError(
                f"{p}: not a plain state dict (it pickles classes: {str(exc).splitlines()[0][:160]}). "
                "An official checkpoint needs converting first: dump model.state_dict() in the "
                "official environment, or use read_official_checkpoint / --official-pickle"
            ) from exc
        sd = _unwrap(obj, p)
    return {k: (v.float() if v.is_floating_point() else v) for k, v in sd.items()}


# ------------------------------------------------------------------- official pickles, opt in

_ALLOWED = {
    ("collections", "OrderedDict"), ("builtins", "set"), ("builtins", "frozenset"),
    ("builtins", "slice"), ("copyreg", "_reconstructor"), ("builtins", "object"),
    ("torch._utils", "_rebuild_tensor_v2"), ("torch._utils", "_rebuild_parameter"),
    ("torch._utils", "_rebuild_parameter_with_state"), ("torch", "Size"),
    ("torch._tensor", "_rebuild_from_type_v2"), ("torch.nn.parameter", "Parameter"),
    ("torch", "Tensor"), ("argparse", "Namespace"),
    ("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar"), ("numpy", "dtype"),
}
_TORCH_DTYPES = {"float16", "float32", "float64", "bfloat16", "int64", "int32", "uint8", "bool"}
_STUB_MODULES = ("models.", "utils.", "__main__")


class _Stub:
    """Stands in for a class of the official code; keeps the pickled attributes."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        pass

    def __setstate__(self, state: Any) -> None:
        if isinstance(state, tuple) and len(state) == 2:  # (dict, slots)
            state = {**(state[0] or {}), **(state[1] or {})}
        if isinstance(state, dict):
            self.__dict__.update(state)


class _RestrictedUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        if module == "__builtin__":  # protocol-2 pickles name builtins the Python 2 way
            module = "builtins"
        if module.startswith(_STUB_MODULES) or module in ("models", "utils"):
            return type(name, (_Stub,), {"__module__": "stub." + module})
        if (module, name) in _ALLOWED:
            return super().find_class(module, name)
        if module == "torch" and (name in _TORCH_DTYPES or name.endswith("Storage")):
            return super().find_class(module, name)
        if module.startswith("torch.nn.modules.") and name[:1].isupper():
            cls = super().find_class(module, name)
            if isinstance(cls, type) and issubclass(cls, nn.Module):
                return cls
        raise pickle.UnpicklingError(f"refusing to load {module}.{name} from a checkpoint")


_restricted_pickle = types.ModuleType("restricted_pickle")
_restricted_pickle.Unpickler = _RestrictedUnpickler  # type: ignore[attr-defined]
_restricted_pickle.load = pickle.load  # type: ignore[attr-defined]
_restricted_pickle.__name__ = "pickle"


def _collect(obj: Any, prefix: str, out: dict[str, torch.Tensor]) -> None:
    # walk the pickled attributes: real torch modules may hold stand-ins and vice versa
    attrs = getattr(obj, "__dict__", {})
    non_persistent = attrs.get("_non_persistent_buffers_set", set())
    for name, value in (attrs.get("_parameters") or {}).items():
        if value is not None:
            out[prefix + name] = value.detach()
    for name, value in (attrs.get("_buffers") or {}).items():
        if value is not None and name not in non_persistent:
            out[prefix + name] = value
    for name, value in (attrs.get("_modules") or {}).items():
        if value is not None:
            _collect(value, f"{prefix}{name}.", out)


def read_official_checkpoint(path: str | Path) -> dict[str, torch.Tensor]:
    """The state dict inside an official ``.pt`` (its EMA weights when present), as float32."""
    p = Path(path)
    if not p.is_file():
        raise WeightsError(f"{p}: no such file")
    try:
        ckpt = torch.load(p, map_location="cpu", pickle_module=_restricted_pickle, weights_only=False)
    except pickle.UnpicklingError as exc:
        raise WeightsError(f"{p}: {exc}") from exc
    model = ckpt.get("ema") or ckpt.get("model") if isinstance(ckpt, dict) else ckpt
    if model is None:
        raise WeightsError(f"{p}: no 'model' in the checkpoint")
    sd: dict[str, torch.Tensor] = {}
    _collect(model, "", sd)
    if not sd:
        raise WeightsError(f"{p}: the checkpoint's model holds no tensors")
    return {k: (v.float() if v.is_floating_point() else v) for k, v in sd.items()}


# --------------------------------------------------------------------------- keys and layout

def normalise_keys(sd: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Drop ``module.`` prefixes (data-parallel) and add ``model.`` where it was dumped without."""
    out: dict[str, torch.Tensor] = {}
    for k, v in sd.items():
        while k.startswith("module."):
            k = k[len("module."):]
        if re.match(r"^\d+\.", k):
            k = "model." + k
        out[k] = v
    return out


def infer_layout(sd: Mapping[str, torch.Tensor]) -> ModelInfo:
    """Which network, how many classes and which layout a state dict holds."""
    for name, config in CONFIGS.items():
        h = config.head_index
        key = f"model.{h}.m.0.weight"
        if key in sd and f"model.{h + 1}.m.0.weight" not in sd:
            out_ch = int(sd[key].shape[0])
            na = config.num_anchors
            if out_ch % na or out_ch // na < 6:
                raise WeightsError(f"{key} has {out_ch} output channels, not 3 x (5 + classes)")
            nc = out_ch // na - 5
            layout = "training" if f"model.{h}.ia.0.implicit" in sd else "deploy"
            rep = any(".rbr_reparam." in k for k in sd)
            bn_fused = "model.0.conv.bias" in sd and "model.0.bn.weight" not in sd
            first = sd.get("model.0.conv.weight")
            width = 1.0
            if first is not None and int(first.shape[0]) != config.layers[0].channels:
                width = _width_from(int(sd[f"model.{h}.m.2.weight"].shape[1]), config.layers[config.layers[h].source[2]].channels)
            return ModelInfo(name, nc, layout, rep, bn_fused, width)  # type: ignore[arg-type]
    heads = sorted({m.group(1) for k in sd if (m := re.match(r"model\.(\d+)\.m\.0\.weight$", k))})
    raise WeightsError(f"no YOLOv7 / YOLOv7-tiny head found (head keys at layers {heads or 'none'}; "
                       "expected model.77 for yolov7-tiny or model.105 for yolov7)")


def _width_from(channels: int, full: int) -> float:
    """The width multiple that turns ``full`` channels into ``channels`` (tried in 1/64 steps)."""
    from ground.detector.model.model import scaled_channels

    for k in range(1, 257):
        if scaled_channels(full, k / 64) == channels:
            return k / 64
    raise WeightsError(f"no width multiple turns {full} channels into {channels}")


def _describe_mismatch(missing: Iterable[str], unexpected: Iterable[str], shapes: list[str]) -> str:
    parts = []
    for label, keys in (("missing", list(missing)), ("unexpected", list(unexpected)), ("shape", shapes)):
        if keys:
            parts.append(f"{len(keys)} {label}: {', '.join(keys[:6])}{' ...' if len(keys) > 6 else ''}")
    return "; ".join(parts)


def load_into(model: YoloModel, sd: Mapping[str, torch.Tensor]) -> YoloModel:
    """``model.load_state_dict(sd, strict=True)`` with a readable error on any mismatch."""
    own = model.state_dict()
    missing = [k for k in own if k not in sd]
    unexpected = [k for k in sd if k not in own]
    shapes = [f"{k} {tuple(sd[k].shape)} vs {tuple(v.shape)}" for k, v in own.items()
              if k in sd and tuple(sd[k].shape) != tuple(v.shape)]
    if missing or unexpected or shapes:
        raise WeightsError(f"weights do not fit {model.info.config}: {_describe_mismatch(missing, unexpected, shapes)}")
    model.load_state_dict(dict(sd), strict=True)
    return model


def model_for_state_dict(sd: Mapping[str, torch.Tensor]) -> YoloModel:
    """A network with the layout of ``sd``, loaded from it (strict)."""
    sd = normalise_keys(sd)
    info = infer_layout(sd)
    model = build_model(info.config, num_classes=info.num_classes, layout=info.layout,
                        repconv_fused=info.repconv_fused, width=info.width, image_size_for_bias=None)
    if info.bn_fused:
        for module in model.modules():
            if isinstance(module, Conv):
                module.fuse()
        model.info = info
    return load_into(model, sd)


def with_identity_implicit(sd: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """A deploy-layout state dict in the training layout: ``ia = 0``, ``im = 1`` (same outputs)."""
    sd = normalise_keys(sd)
    info = infer_layout(sd)
    if info.layout == "training":
        return dict(sd)
    h = CONFIGS[info.config].head_index
    out = dict(sd)
    for k in range(len(CONFIGS[info.config].anchors)):
        w = sd[f"model.{h}.m.{k}.weight"]
        out[f"model.{h}.ia.{k}.implicit"] = torch.zeros(1, w.shape[1], 1, 1)
        out[f"model.{h}.im.{k}.implicit"] = torch.ones(1, w.shape[0], 1, 1)
    return out


def select_classes(sd: Mapping[str, torch.Tensor], keep: Iterable[int]) -> dict[str, torch.Tensor]:
    """The head cut down to the classes in ``keep`` (e.g. ``[0]``: COCO's person only).

    The kept classes' weights (and the box and objectness rows) are copied, so a COCO model cut
    to ``[0]`` still detects people before any fine-tuning: the paper's "baseline".
    """
    sd = normalise_keys(sd)
    info = infer_layout(sd)
    keep = list(keep)
    if not keep or min(keep) < 0 or max(keep) >= info.num_classes:
        raise WeightsError(f"classes to keep must be within 0..{info.num_classes - 1}, got {keep}")
    h = CONFIGS[info.config].head_index
    na = CONFIGS[info.config].num_anchors
    no = info.num_classes + 5
    rows = [a * no + r for a in range(na) for r in list(range(5)) + [5 + c for c in keep]]
    index = torch.tensor(rows)
    out = dict(sd)
    for k, v in sd.items():
        m = re.match(rf"model\.{h}\.(m\.\d+\.(weight|bias)|im\.\d+\.implicit)$", k)
        if m:
            dim = 1 if k.endswith("implicit") else 0
            out[k] = v.index_select(dim, index).clone()
    return out


def load_weights(path: str | Path, *, official_pickle: bool = False,
                 keep_classes: Iterable[int] | None = None) -> YoloModel:
    """A network loaded (strict) from a weights file; see the module docstring for formats."""
    p = Path(path)
    sd = read_official_checkpoint(p) if official_pickle else read_state_file(p)
    meta_free = {k: v for k, v in sd.items() if not k.startswith("__")}
    if keep_classes is not None:
        meta_free = select_classes(meta_free, keep_classes)
    return model_for_state_dict(meta_free)


# ------------------------------------------------------------------------ our weights files

def save_weights(model: YoloModel, path: str | Path, *, names: Iterable[str] = ("person",),
                 image_size: int = 640, half: bool = True, extra: Mapping[str, Any] | None = None) -> Path:
    """A plain weights file: ``{"model": state dict, "meta": {...}}`` (readable with weights_only).

    The state dict keeps the model's own layout (official key names); ``half`` stores fp16.
    """
    names = list(names)
    if len(names) != model.num_classes:
        raise ValueError(f"{len(names)} class names for a {model.num_classes}-class model")
    sd = {k: (v.detach().half() if half and v.is_floating_point() else v.detach()).cpu().clone()
          for k, v in model.state_dict().items()}
    info = model.info
    meta = {"config": info.config, "num_classes": info.num_classes, "layout": info.layout, "width": info.width,
            "names": names, "image_size": int(image_size), **dict(extra or {})}
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"model": sd, "meta": meta}, out)
    return out


def read_weights_meta(path: str | Path) -> dict[str, Any]:
    """The ``meta`` of a file written by :func:`save_weights` (empty for other files)."""
    p = Path(path)
    if p.suffix in (".npz", ".safetensors"):
        return {}
    try:
        obj = torch.load(p, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError):
        return {}
    meta = obj.get("meta") if isinstance(obj, dict) else None
    return dict(meta) if isinstance(meta, dict) else {}
