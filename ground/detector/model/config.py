"""The two network configurations, YOLOv7-tiny and YOLOv7, as data for one builder.

A configuration is an ordered list of layers. Layer ``i`` becomes ``model.<i>`` in the state
dict, so the order below is what makes the official checkpoints' keys line up. Each layer names
its inputs by index: negative numbers count back from the layer itself (``-1`` is the previous
layer), non-negative ones are absolute. The helpers below spell out the repeated blocks (the
ELAN aggregation blocks and the max-pool down-sampling blocks) so the two tables stay short.

This module does not import torch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

LayerKind = Literal["conv", "maxpool", "concat", "upsample", "sppcspc", "repconv", "detect"]
Activation = Literal["leaky_relu", "silu"]


@dataclass(frozen=True)
class LayerSpec:
    """One layer: where its input comes from, what it is, and its output channels.

    ``kernel`` / ``stride`` are the convolution's (``conv``, ``repconv``) or the max-pool's
    (``maxpool``: stride 2 halves the map, stride 1 keeps it with "same" padding).
    """

    source: tuple[int, ...]
    kind: LayerKind
    channels: int = 0
    kernel: int = 1
    stride: int = 1


@dataclass(frozen=True)
class DetectorConfig:
    """A network: its layers, activation, anchors (pixels, per level) and level strides."""

    name: str
    layers: tuple[LayerSpec, ...]
    activation: Activation
    anchors: tuple[tuple[tuple[float, float], ...], ...]
    strides: tuple[int, ...] = (8, 16, 32)

    @property
    def head_index(self) -> int:
        """Index of the detect head (``model.77`` in tiny, ``model.105`` in YOLOv7)."""
        return len(self.layers) - 1

    @property
    def num_anchors(self) -> int:
        return len(self.anchors[0])


def _conv(channels: int, kernel: int = 1, stride: int = 1, source: int = -1) -> LayerSpec:
    return LayerSpec((source,), "conv", channels, kernel, stride)


def _concat(*sources: int) -> LayerSpec:
    return LayerSpec(tuple(sources), "concat")


def _tiny_elan(branch: int, out: int) -> list[LayerSpec]:
    """Two 1x1 branches from the same input, two 3x3 on the second, all four joined, 1x1 out."""
    return [_conv(branch), _conv(branch, source=-2), _conv(branch, 3), _conv(branch, 3),
            _concat(-1, -2, -3, -4), _conv(out)]


def _elan(branch: int, out: int) -> list[LayerSpec]:
    """YOLOv7 backbone ELAN: two 1x1 branches, four chained 3x3, every other one joined."""
    return [_conv(branch), _conv(branch, source=-2)] + [_conv(branch, 3) for _ in range(4)] + [
        _concat(-1, -3, -5, -6), _conv(out)]


def _elan_wide(branch: int, inner: int, out: int) -> list[LayerSpec]:
    """YOLOv7 head ELAN: two 1x1 branches, four chained 3x3 of half width, all six joined."""
    return [_conv(branch), _conv(branch, source=-2)] + [_conv(inner, 3) for _ in range(4)] + [
        _concat(-1, -2, -3, -4, -5, -6), _conv(out)]


def _mp_down(channels: int, *extra: int) -> list[LayerSpec]:
    """Down-sampling by two ways, joined: max-pool then 1x1, and 1x1 then strided 3x3."""
    return [LayerSpec((-1,), "maxpool", 0, 2, 2), _conv(channels), _conv(channels, source=-3),
            _conv(channels, 3, 2), _concat(-1, -3, *extra)]


def _tiny_layers() -> tuple[LayerSpec, ...]:
    mp = LayerSpec((-1,), "maxpool", 0, 2, 2)
    up = LayerSpec((-1,), "upsample")
    layers: list[LayerSpec] = [_conv(32, 3, 2), _conv(64, 3, 2)]          # 0, 1
    layers += _tiny_elan(32, 64)                                          # 2-7
    layers += [mp] + _tiny_elan(64, 128)                                  # 8-14   (P3)
    layers += [mp] + _tiny_elan(128, 256)                                 # 15-21  (P4)
    layers += [mp] + _tiny_elan(256, 512)                                 # 22-28  (P5)
    # spatial pyramid pooling with a cross-stage shortcut
    layers += [_conv(256), _conv(256, source=-2),                         # 29, 30
               LayerSpec((-1,), "maxpool", 0, 5, 1), LayerSpec((-2,), "maxpool", 0, 9, 1),
               LayerSpec((-3,), "maxpool", 0, 13, 1), _concat(-1, -2, -3, -4),
               _conv(256), _concat(-1, -7), _conv(256)]                   # 31-37
    layers += [_conv(128), up, _conv(128, source=21), _concat(-1, -2)]    # 38-41
    layers += _tiny_elan(64, 128)                                         # 42-47
    layers += [_conv(64), up, _conv(64, source=14), _concat(-1, -2)]      # 48-51
    layers += _tiny_elan(32, 64)                                          # 52-57
    layers += [_conv(128, 3, 2), _concat(-1, 47)] + _tiny_elan(64, 128)   # 58-65
    layers += [_conv(256, 3, 2), _concat(-1, 37)] + _tiny_elan(128, 256)  # 66-73
    layers += [_conv(128, 3, source=57), _conv(256, 3, source=65), _conv(512, 3, source=73)]  # 74-76
    layers += [LayerSpec((74, 75, 76), "detect")]                         # 77
    return tuple(layers)


def _yolov7_layers() -> tuple[LayerSpec, ...]:
    up = LayerSpec((-1,), "upsample")
    layers: list[LayerSpec] = [_conv(32, 3), _conv(64, 3, 2), _conv(64, 3), _conv(128, 3, 2)]  # 0-3
    layers += _elan(64, 256)                                              # 4-11
    layers += _mp_down(128) + _elan(128, 512)                             # 12-24  (P3)
    layers += _mp_down(256) + _elan(256, 1024)                            # 25-37  (P4)
    layers += _mp_down(512) + _elan(256, 1024)                            # 38-50  (P5)
    layers += [LayerSpec((-1,), "sppcspc", 512)]                          # 51
    layers += [_conv(256), up, _conv(256, source=37), _concat(-1, -2)]    # 52-55
    layers += _elan_wide(256, 128, 256)                                   # 56-63
    layers += [_conv(128), up, _conv(128, source=24), _concat(-1, -2)]    # 64-67
    layers += _elan_wide(128, 64, 128)                                    # 68-75
    layers += _mp_down(128, 63) + _elan_wide(256, 128, 256)               # 76-88
    layers += _mp_down(256, 51) + _elan_wide(512, 256, 512)               # 89-101
    layers += [LayerSpec((75,), "repconv", 256, 3), LayerSpec((88,), "repconv", 512, 3),
               LayerSpec((101,), "repconv", 1024, 3)]                     # 102-104
    layers += [LayerSpec((102, 103, 104), "detect")]                      # 105
    return tuple(layers)


YOLOV7_TINY = DetectorConfig(
    name="yolov7-tiny",
    layers=_tiny_layers(),
    activation="leaky_relu",
    anchors=(((10, 13), (16, 30), (33, 23)),
             ((30, 61), (62, 45), (59, 119)),
             ((116, 90), (156, 198), (373, 326))),
)

YOLOV7 = DetectorConfig(
    name="yolov7",
    layers=_yolov7_layers(),
    activation="silu",
    anchors=(((12, 16), (19, 36), (40, 28)),
             ((36, 75), (76, 55), (72, 146)),
             ((142, 110), (192, 243), (459, 401))),
)

CONFIGS: dict[str, DetectorConfig] = {c.name: c for c in (YOLOV7_TINY, YOLOV7)}


def config_by_name(name: str) -> DetectorConfig:
    """``"yolov7-tiny"`` or ``"yolov7"`` (case and ``_`` / ``-`` do not matter)."""
    key = name.strip().lower().replace("_", "-")
    if key not in CONFIGS:
        raise ValueError(f"unknown detector {name!r}; choose one of {', '.join(CONFIGS)}")
    return CONFIGS[key]
