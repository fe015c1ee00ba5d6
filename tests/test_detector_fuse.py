"""Deployment folds give the same outputs: conv+BN, RepConv, implicit layers, whole networks."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")

from ground.detector.model.layers import Conv, RepConv, fuse_conv_bn  # noqa: E402
from ground.detector.model.model import build_model  # noqa: E402

torch.set_num_threads(1)


def _randomise_bn(module: torch.nn.Module, seed: int = 0) -> None:
    """Non-trivial batch-norm statistics and affine terms (fresh ones make folding look easy)."""
    gen = torch.Generator().manual_seed(seed)
    for m in module.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            n = m.num_features
            m.running_mean.copy_(torch.randn(n, generator=gen) * 0.2)
            m.running_var.copy_(torch.rand(n, generator=gen) * 1.5 + 0.3)
            with torch.no_grad():
                m.weight.copy_(torch.rand(n, generator=gen) + 0.5)
                m.bias.copy_(torch.randn(n, generator=gen) * 0.1)


def test_fuse_conv_bn_matches():
    torch.manual_seed(0)
    conv = torch.nn.Conv2d(4, 6, 3, 2, 1, bias=False)
    bn = torch.nn.BatchNorm2d(6, eps=1e-3)
    _randomise_bn(bn)
    bn.eval()
    x = torch.randn(2, 4, 9, 9)
    with torch.no_grad():
        assert torch.allclose(fuse_conv_bn(conv, bn)(x), bn(conv(x)), atol=1e-5)


def test_conv_module_fuse_changes_keys_and_keeps_outputs():
    torch.manual_seed(1)
    m = Conv(3, 8, 3, 1, activation="leaky_relu")
    _randomise_bn(m)
    m.eval()
    x = torch.randn(1, 3, 16, 16)
    with torch.no_grad():
        before = m(x)
        m.fuse()
        after = m(x)
    assert torch.allclose(before, after, atol=1e-5)
    assert set(m.state_dict()) == {"conv.weight", "conv.bias"}


@pytest.mark.parametrize("c_in,c_out,stride", [(8, 8, 1), (8, 16, 1), (8, 8, 2)])
def test_repconv_reparameterisation_matches(c_in, c_out, stride):
    torch.manual_seed(2)
    m = RepConv(c_in, c_out, 3, stride, activation="silu")
    assert (m.rbr_identity is not None) == (c_in == c_out and stride == 1)
    _randomise_bn(m, seed=c_out + stride)
    m.eval()
    x = torch.randn(2, c_in, 12, 12)
    with torch.no_grad():
        before = m(x)
        m.reparameterize()
        after = m(x)
    assert torch.allclose(before, after, atol=1e-4)
    assert set(m.state_dict()) == {"rbr_reparam.weight", "rbr_reparam.bias"}


def test_implicit_fold_gives_the_deploy_layout_and_same_outputs():
    torch.manual_seed(3)
    m = build_model("yolov7-tiny", num_classes=2)
    with torch.no_grad():
        for p in m.head.ia.parameters():
            p.normal_(0, 0.5)
        for p in m.head.im.parameters():
            p.normal_(1, 0.3)
    m.eval()
    x = torch.rand(1, 3, 64, 64)
    with torch.no_grad():
        before = m(x)[0]
        m.to_deploy_layout()
        after = m(x)[0]
    assert torch.allclose(before, after, atol=1e-4)
    deploy_keys = set(build_model("yolov7-tiny", num_classes=2, layout="deploy").state_dict())
    assert set(m.state_dict()) == deploy_keys
    assert m.info.layout == "deploy"


@pytest.mark.parametrize("name", ["yolov7-tiny", "yolov7"])
def test_whole_network_fuse_matches(name):
    torch.manual_seed(4)
    m = build_model(name, num_classes=3)
    _randomise_bn(m, seed=5)
    m.eval()
    x = torch.rand(1, 3, 64, 64)
    with torch.no_grad():
        before = m(x)[0]
        m.fuse_for_inference()
        after = m(x)[0]
    assert torch.allclose(before[..., :4], after[..., :4], atol=1e-3)   # pixels
    assert torch.allclose(before[..., 4:], after[..., 4:], atol=1e-4)   # probabilities
    assert not any(isinstance(mod, torch.nn.BatchNorm2d) for mod in m.modules())
    assert m.info.bn_fused and m.info.repconv_fused
