"""The detection head: one 1x1 convolution per level, anchors, and the box decoding.

In the training layout (the official ``IDetect``) each level also has an implicit offset
``ia.<k>`` before its convolution and an implicit scale ``im.<k>`` after it; for deployment both
fold exactly into the convolution (``fold_implicit``), giving the deploy layout (``Detect``).
Buffers: ``anchors`` ``(levels, anchors, 2)`` in grid cells, ``anchor_grid``
``(levels, 1, anchors, 1, 1, 2)`` in pixels, as the official checkpoints store them.
"""

from __future__ import annotations

import torch
from torch import nn

from ground.detector.model.layers import ImplicitAdd, ImplicitMul


class DetectHead(nn.Module):
    """Raw maps ``(batch, anchors, ny, nx, 5 + classes)`` per level; decoded boxes in eval mode.

    ``forward`` returns the list of raw maps while training; in eval mode it returns
    ``(decoded, raw)`` where ``decoded`` is ``(batch, boxes, 5 + classes)``: centre x, centre y,
    width, height in input pixels, objectness and class probabilities (all after the sigmoid).
    With ``export_decoded_only`` set it returns ``decoded`` alone (for ONNX).
    """

    def __init__(self, num_classes: int, anchors: tuple[tuple[tuple[float, float], ...], ...],
                 channels: tuple[int, ...], strides: tuple[int, ...], *, implicit: bool) -> None:
        super().__init__()
        if num_classes < 1:
            raise ValueError(f"num_classes must be at least 1, got {num_classes}")
        if not len(anchors) == len(channels) == len(strides):
            raise ValueError("anchors, channels and strides need one entry per level")
        self.num_classes = num_classes
        self.no = num_classes + 5
        self.nl = len(anchors)
        self.na = len(anchors[0])
        self.strides = tuple(int(s) for s in strides)
        self.export_decoded_only = False
        a = torch.tensor(anchors, dtype=torch.float32).view(self.nl, -1, 2)
        stride_t = torch.tensor(self.strides, dtype=torch.float32).view(-1, 1, 1)
        self.register_buffer("anchors", a / stride_t)
        self.register_buffer("anchor_grid", a.clone().view(self.nl, 1, -1, 1, 1, 2))
        self.m = nn.ModuleList(nn.Conv2d(c, self.no * self.na, 1) for c in channels)
        self.ia: nn.ModuleList | None = None
        self.im: nn.ModuleList | None = None
        if implicit:
            self.ia = nn.ModuleList(ImplicitAdd(c) for c in channels)
            self.im = nn.ModuleList(ImplicitMul(self.no * self.na) for _ in channels)

    @property
    def implicit(self) -> bool:
        return self.ia is not None

    def init_biases(self, image_size: int = 640) -> None:
        """Prior biases: about 8 objects per 640x640 image, classes equally likely."""
        with torch.no_grad():
            for conv, s in zip(self.m, self.strides):
                b = conv.bias.view(self.na, -1)
                b[:, 4] += torch.log(torch.tensor(8.0 / (image_size / s) ** 2))
                b[:, 5:] += torch.log(torch.tensor(0.6 / (self.num_classes - 0.99)))

    def raw_maps(self, xs: list[torch.Tensor]) -> list[torch.Tensor]:
        out = []
        for i, x in enumerate(xs):
            if self.ia is not None and self.im is not None:
                y = self.im[i](self.m[i](self.ia[i](x)))
            else:
                y = self.m[i](x)
            bs, _, ny, nx = y.shape
            out.append(y.view(bs, self.na, self.no, ny, nx).permute(0, 1, 3, 4, 2).contiguous())
        return out

    def decode(self, maps: list[torch.Tensor]) -> torch.Tensor:
        parts = []
        for i, p in enumerate(maps):
            bs, _, ny, nx, _ = p.shape
            ys = torch.arange(ny, device=p.device, dtype=p.dtype)
            xs = torch.arange(nx, device=p.device, dtype=p.dtype)
            gy, gx = torch.meshgrid(ys, xs, indexing="ij")
            grid = torch.stack((gx, gy), 2).view(1, 1, ny, nx, 2)
            y = p.sigmoid()
            xy = (y[..., 0:2] * 2.0 - 0.5 + grid) * self.strides[i]
            wh = (y[..., 2:4] * 2.0) ** 2 * self.anchor_grid[i].to(p.dtype)
            parts.append(torch.cat((xy, wh, y[..., 4:]), -1).view(bs, -1, self.no))
        return torch.cat(parts, 1)

    def forward(self, xs: list[torch.Tensor]):  # type: ignore[no-untyped-def]
        maps = self.raw_maps(xs)
        if self.training:
            return maps
        decoded = self.decode(maps)
        if self.export_decoded_only:
            return decoded
        return decoded, maps

    def fold_implicit(self) -> None:
        """Fold ``ia`` / ``im`` into the convolutions (the deploy layout); exact up to rounding.

        ``im * (W (x + ia) + b) = (im W) x + im (W ia + b)``.
        """
        if self.ia is None or self.im is None:
            return
        with torch.no_grad():
            for conv, add, mul in zip(self.m, self.ia, self.im):
                w = conv.weight                              # (out, in, 1, 1)
                shift = (w[:, :, 0, 0] @ add.implicit.view(-1))  # (out,)
                scale = mul.implicit.view(-1)
                conv.bias.copy_((conv.bias + shift) * scale)
                conv.weight.copy_(w * scale.view(-1, 1, 1, 1))
        self.ia = None
        self.im = None
