"""The network's building blocks, with the attribute names the official checkpoints use.

``Conv`` is convolution + batch norm + activation (``conv``, ``bn``); ``SPPCSPC`` holds ``cv1`` to
``cv7``; ``RepConv`` holds ``rbr_dense`` / ``rbr_1x1`` (``Sequential(conv, bn)``) and, once
re-parameterised, a single ``rbr_reparam``. Each knows how to fold itself for deployment.
"""

from __future__ import annotations

import torch
from torch import nn

from ground.detector.model.config import Activation

BN_EPS = 1e-3       # the official networks' batch-norm epsilon
BN_MOMENTUM = 0.03


def make_activation(kind: Activation) -> nn.Module:
    if kind == "leaky_relu":
        return nn.LeakyReLU(0.1, inplace=True)
    if kind == "silu":
        return nn.SiLU(inplace=True)
    raise ValueError(f"unknown activation {kind!r}")


def _bn(channels: int) -> nn.BatchNorm2d:
    return nn.BatchNorm2d(channels, eps=BN_EPS, momentum=BN_MOMENTUM)


def fuse_conv_bn(conv: nn.Conv2d, bn: nn.BatchNorm2d) -> nn.Conv2d:
    """A convolution with bias that computes ``bn(conv(x))`` (batch norm in inference mode)."""
    fused = nn.Conv2d(conv.in_channels, conv.out_channels, conv.kernel_size, conv.stride,
                      conv.padding, conv.dilation, conv.groups, bias=True).to(conv.weight.device)
    with torch.no_grad():
        scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
        fused.weight.copy_(conv.weight * scale.reshape(-1, 1, 1, 1))
        bias = conv.bias if conv.bias is not None else torch.zeros_like(bn.running_mean)
        fused.bias.copy_((bias - bn.running_mean) * scale + bn.bias)
    fused.requires_grad_(False)
    return fused


class Conv(nn.Module):
    """Convolution ("same" padding for odd kernels), batch norm, activation."""

    def __init__(self, c_in: int, c_out: int, kernel: int = 1, stride: int = 1, *,
                 activation: Activation = "silu") -> None:
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out, kernel, stride, kernel // 2, bias=False)
        self.bn: nn.Module = _bn(c_out)
        self.act = make_activation(activation)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.bn(self.conv(x)))

    def fuse(self) -> None:
        """Fold the batch norm into the convolution (keys become ``conv.weight``/``conv.bias``)."""
        if isinstance(self.bn, nn.BatchNorm2d):
            self.conv = fuse_conv_bn(self.conv, self.bn)
            del self.bn
            self.bn = nn.Identity()


class MaxPool(nn.Module):
    """Max-pool; stride 2 halves the map, stride 1 keeps its size."""

    def __init__(self, kernel: int, stride: int) -> None:
        super().__init__()
        self.pool = nn.MaxPool2d(kernel, stride, 0 if stride == kernel else kernel // 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.pool(x)


class Concat(nn.Module):
    def forward(self, xs: list[torch.Tensor]) -> torch.Tensor:  # type: ignore[override]
        return torch.cat(xs, 1)


class SPPCSPC(nn.Module):
    """Spatial pyramid pooling (5, 9, 13) on one half, a cross-stage shortcut on the other."""

    def __init__(self, c_in: int, c_out: int, *, activation: Activation = "silu") -> None:
        super().__init__()
        c = c_out
        a = activation
        self.cv1 = Conv(c_in, c, 1, activation=a)
        self.cv2 = Conv(c_in, c, 1, activation=a)
        self.cv3 = Conv(c, c, 3, activation=a)
        self.cv4 = Conv(c, c, 1, activation=a)
        self.m = nn.ModuleList(nn.MaxPool2d(k, 1, k // 2) for k in (5, 9, 13))
        self.cv5 = Conv(4 * c, c, 1, activation=a)
        self.cv6 = Conv(c, c, 3, activation=a)
        self.cv7 = Conv(2 * c, c_out, 1, activation=a)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x1 = self.cv4(self.cv3(self.cv1(x)))
        pooled = [x1] + [pool(x1) for pool in self.m]
        y1 = self.cv6(self.cv5(torch.cat(pooled, 1)))
        return self.cv7(torch.cat((y1, self.cv2(x)), 1))


class RepConv(nn.Module):
    """3x3 + 1x1 (+ identity when shapes allow) branches in training; one 3x3 once fused."""

    def __init__(self, c_in: int, c_out: int, kernel: int = 3, stride: int = 1, *,
                 activation: Activation = "silu", fused: bool = False) -> None:
        super().__init__()
        if kernel != 3:
            raise ValueError(f"RepConv needs a 3x3 kernel, got {kernel}")
        self.c_in, self.c_out, self.stride = c_in, c_out, stride
        self.act = make_activation(activation)
        self.rbr_identity: nn.Module | None = None
        self.rbr_dense: nn.Module | None = None
        self.rbr_1x1: nn.Module | None = None
        self.rbr_reparam: nn.Conv2d | None = None
        if fused:
            self.rbr_reparam = nn.Conv2d(c_in, c_out, 3, stride, 1, bias=True)
        else:
            if c_in == c_out and stride == 1:
                self.rbr_identity = _bn(c_in)
            self.rbr_dense = nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False), _bn(c_out))
            self.rbr_1x1 = nn.Sequential(nn.Conv2d(c_in, c_out, 1, stride, 0, bias=False), _bn(c_out))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.rbr_reparam is not None:
            return self.act(self.rbr_reparam(x))
        assert self.rbr_dense is not None and self.rbr_1x1 is not None
        y = self.rbr_dense(x) + self.rbr_1x1(x)
        if self.rbr_identity is not None:
            y = y + self.rbr_identity(x)
        return self.act(y)

    def reparameterize(self) -> None:
        """Merge the branches into ``rbr_reparam`` (same outputs in inference mode)."""
        if self.rbr_reparam is not None:
            return
        assert isinstance(self.rbr_dense, nn.Sequential) and isinstance(self.rbr_1x1, nn.Sequential)
        dense = fuse_conv_bn(self.rbr_dense[0], self.rbr_dense[1])
        one = fuse_conv_bn(self.rbr_1x1[0], self.rbr_1x1[1])
        weight = dense.weight + nn.functional.pad(one.weight, [1, 1, 1, 1])
        bias = dense.bias + one.bias
        if isinstance(self.rbr_identity, nn.BatchNorm2d):
            bn = self.rbr_identity
            eye = torch.zeros_like(dense.weight)
            idx = torch.arange(self.c_in, device=eye.device)
            eye[idx, idx, 1, 1] = 1.0
            scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
            weight = weight + eye * scale.reshape(-1, 1, 1, 1)
            bias = bias + bn.bias - bn.running_mean * scale
        conv = nn.Conv2d(self.c_in, self.c_out, 3, self.stride, 1, bias=True).to(weight.device)
        with torch.no_grad():
            conv.weight.copy_(weight)
            conv.bias.copy_(bias)
        conv.requires_grad_(False)
        self.rbr_reparam = conv
        self.rbr_dense = self.rbr_1x1 = self.rbr_identity = None


class ImplicitAdd(nn.Module):
    """A learned per-channel offset added before the head's convolution (``implicit``)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.implicit = nn.Parameter(torch.zeros(1, channels, 1, 1))
        nn.init.normal_(self.implicit, mean=0.0, std=0.02)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.implicit


class ImplicitMul(nn.Module):
    """A learned per-channel scale applied after the head's convolution (``implicit``)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.implicit = nn.Parameter(torch.ones(1, channels, 1, 1))
        nn.init.normal_(self.implicit, mean=1.0, std=0.02)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.implicit
