"""One builder for YOLOv7-tiny and YOLOv7: a ``model`` sequence laid out like the official ones.

``build_model("yolov7-tiny", num_classes=1)`` gives a network whose ``state_dict()`` keys and
shapes are those of the official training checkpoint (``layout="training"``: the head with its
implicit layers) or deploy checkpoint (``layout="deploy"``: implicit layers folded into the head).
``fuse_for_inference`` then folds batch norms and RepConv branches for the fastest inference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import torch
from torch import nn

from ground.detector.model.config import DetectorConfig, LayerSpec, config_by_name
from ground.detector.model.head import DetectHead
from ground.detector.model.layers import SPPCSPC, Concat, Conv, MaxPool, RepConv

Layout = Literal["training", "deploy"]
LAYOUTS: tuple[str, ...] = ("training", "deploy")


@dataclass(frozen=True)
class ModelInfo:
    """What a built network is: its configuration, classes, layout and whether it is fused."""

    config: str
    num_classes: int
    layout: Layout
    repconv_fused: bool = False
    bn_fused: bool = False
    width: float = 1.0


def scaled_channels(channels: int, width: float) -> int:
    """Channels times the width multiple, rounded up to a multiple of 8 (unchanged at 1.0)."""
    if width == 1.0:
        return channels
    return max(8, int(math.ceil(channels * width / 8)) * 8)


def _resolve(source: tuple[int, ...], index: int) -> tuple[int, ...]:
    out = tuple(index + s if s < 0 else s for s in source)
    for s in out:
        if not 0 <= s < index:
            raise ValueError(f"layer {index} takes input from layer {s}, which does not precede it")
    return out


class YoloModel(nn.Module):
    """The network: ``self.model[i]`` is layer ``i`` of the configuration; the last is the head."""

    def __init__(self, config: DetectorConfig, *, num_classes: int = 80, layout: Layout = "training",
                 repconv_fused: bool = False, width: float = 1.0) -> None:
        super().__init__()
        if layout not in LAYOUTS:
            raise ValueError(f"layout must be one of {LAYOUTS}, got {layout!r}")
        if not 0.0 < width <= 4.0:
            raise ValueError(f"width must be within (0, 4], got {width}")
        self.config = config
        self.width = float(width)
        channels: list[int] = []
        sources: list[tuple[int, ...]] = []
        modules: list[nn.Module] = []
        act = config.activation
        for i, spec in enumerate(config.layers):
            src = _resolve(spec.source, i) if i > 0 else ()
            c_in = [channels[s] for s in src] if src else [3]
            module, c_out = self._make(spec, c_in, act, num_classes, layout, repconv_fused, i)
            modules.append(module)
            channels.append(c_out)
            sources.append(src if i > 0 else (-1,))
        self.model = nn.Sequential(*modules)
        self._sources = sources
        used = {s for src in sources[1:] for s in src}
        self._keep = frozenset(used)
        self.info = ModelInfo(config.name, num_classes, layout, repconv_fused, False, self.width)

    def _make(self, spec: LayerSpec, c_in: list[int], act: str, num_classes: int, layout: Layout,
              repconv_fused: bool, index: int) -> tuple[nn.Module, int]:
        c_out = scaled_channels(spec.channels, self.width)
        if spec.kind == "conv":
            return Conv(c_in[0], c_out, spec.kernel, spec.stride, activation=act), c_out  # type: ignore[arg-type]
        if spec.kind == "maxpool":
            return MaxPool(spec.kernel, spec.stride), c_in[0]
        if spec.kind == "concat":
            return Concat(), sum(c_in)
        if spec.kind == "upsample":
            return nn.Upsample(scale_factor=2.0, mode="nearest"), c_in[0]
        if spec.kind == "sppcspc":
            return SPPCSPC(c_in[0], c_out, activation=act), c_out  # type: ignore[arg-type]
        if spec.kind == "repconv":
            return RepConv(c_in[0], c_out, spec.kernel, spec.stride, activation=act,  # type: ignore[arg-type]
                           fused=repconv_fused), c_out
        if spec.kind == "detect":
            if index != len(self.config.layers) - 1:
                raise ValueError("the detect head must be the last layer")
            head = DetectHead(num_classes, self.config.anchors, tuple(c_in), self.config.strides,
                              implicit=(layout == "training"))
            return head, 0
        raise ValueError(f"layer {index}: unknown kind {spec.kind!r}")

    @property
    def head(self) -> DetectHead:
        head = self.model[-1]
        assert isinstance(head, DetectHead)
        return head

    @property
    def num_classes(self) -> int:
        return self.head.num_classes

    @property
    def max_stride(self) -> int:
        return max(self.head.strides)

    def forward(self, x: torch.Tensor):  # type: ignore[no-untyped-def]
        """Training: list of raw maps. Eval: ``(decoded, raw)`` (see :class:`DetectHead`)."""
        if x.ndim != 4 or x.shape[1] != 3:
            raise ValueError(f"expected a (batch, 3, H, W) tensor, got shape {tuple(x.shape)}")
        s = self.max_stride
        if x.shape[2] % s or x.shape[3] % s:
            raise ValueError(f"input height and width must be multiples of {s}, got {tuple(x.shape[2:])}")
        outputs: dict[int, torch.Tensor] = {}
        y: torch.Tensor = x
        last = len(self.model) - 1
        for i, layer in enumerate(self.model):
            src = self._sources[i]
            if i == 0:
                inp: torch.Tensor | list[torch.Tensor] = x
            elif len(src) == 1 and not isinstance(layer, (Concat, DetectHead)):
                inp = y if src[0] == i - 1 else outputs[src[0]]
            else:
                inp = [y if s == i - 1 else outputs[s] for s in src]
            if i == last:
                return layer(inp)
            y = layer(inp)
            if i in self._keep:
                outputs[i] = y
        raise AssertionError("unreachable")

    def to_deploy_layout(self) -> YoloModel:
        """Fold the head's implicit layers (training layout -> deploy layout), in place."""
        self.head.fold_implicit()
        self.info = replace(self.info, layout="deploy")
        return self

    def fuse_for_inference(self) -> YoloModel:
        """Fold implicit layers, RepConv branches and batch norms; call in eval mode only."""
        self.eval()
        self.to_deploy_layout()
        for module in self.modules():
            if isinstance(module, RepConv):
                module.reparameterize()
            elif isinstance(module, Conv):
                module.fuse()
        self.info = replace(self.info, layout="deploy", repconv_fused=True, bn_fused=True)
        return self


def build_model(name: str | DetectorConfig = "yolov7-tiny", *, num_classes: int = 1,
                layout: Layout = "training", repconv_fused: bool = False, width: float = 1.0,
                image_size_for_bias: int | None = 640) -> YoloModel:
    """A freshly initialised network (``num_classes`` 1 for person only, 80 for COCO).

    ``width`` multiplies every layer's channels (as the official ``width_multiple``); only 1.0
    matches the official checkpoints, smaller values make cheap networks for tests.
    """
    config = name if isinstance(name, DetectorConfig) else config_by_name(name)
    model = YoloModel(config, num_classes=num_classes, layout=layout, repconv_fused=repconv_fused, width=width)
    if image_size_for_bias:
        model.head.init_biases(image_size_for_bias)
    return model
