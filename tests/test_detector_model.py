"""YOLOv7 / YOLOv7-tiny: layer tables, output shapes and the official state-dict layout."""

from __future__ import annotations

import re

import pytest

torch = pytest.importorskip("torch")

from ground.detector.model.config import YOLOV7, YOLOV7_TINY, config_by_name  # noqa: E402
from ground.detector.model.model import build_model  # noqa: E402

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def tiny80():
    torch.manual_seed(0)
    return build_model("yolov7-tiny", num_classes=80)


@pytest.fixture(scope="module")
def v7_80():
    torch.manual_seed(0)
    return build_model("yolov7", num_classes=80)


def _params(model) -> int:
    return sum(p.numel() for p in model.parameters())


def test_layer_tables_and_head_index():
    assert len(YOLOV7_TINY.layers) == 78 and YOLOV7_TINY.head_index == 77
    assert len(YOLOV7.layers) == 106 and YOLOV7.head_index == 105
    assert YOLOV7_TINY.activation == "leaky_relu" and YOLOV7.activation == "silu"
    assert YOLOV7_TINY.layers[77].source == (74, 75, 76)
    assert YOLOV7.layers[105].source == (102, 103, 104)
    assert [YOLOV7.layers[i].kind for i in (51, 102, 103, 104)] == ["sppcspc", "repconv", "repconv", "repconv"]
    assert config_by_name("YOLOv7_tiny") is YOLOV7_TINY
    with pytest.raises(ValueError, match="unknown detector"):
        config_by_name("yolov9")


def test_parameter_counts_match_the_official_summaries(tiny80, v7_80):
    # Official summaries (deploy head, 80 classes): YOLOv7 37,620,125 parameters; YOLOv7-tiny's
    # backbone+neck is 5,997,856 (its 4-class summary reads 6,022,129 = 5,997,856 + 3*9*899).
    implicit_tiny = (128 + 256 + 512) + 3 * 255
    implicit_v7 = (256 + 512 + 1024) + 3 * 255
    assert _params(v7_80) == 37_620_125 + implicit_v7
    head_tiny = 3 * 85 * (128 + 256 + 512 + 3)
    assert _params(tiny80) == 5_997_856 + head_tiny + implicit_tiny
    assert _params(build_model("yolov7-tiny", num_classes=4, layout="deploy")) == 6_022_129


def test_output_shapes_training_and_eval():
    torch.manual_seed(0)
    m = build_model("yolov7-tiny", num_classes=1)
    x = torch.rand(2, 3, 64, 96)
    m.train()
    maps = m(x)
    assert [tuple(p.shape) for p in maps] == [(2, 3, 8, 12, 6), (2, 3, 4, 6, 6), (2, 3, 2, 3, 6)]
    m.eval()
    with torch.no_grad():
        decoded, raw = m(x)
    assert tuple(decoded.shape) == (2, 3 * (96 + 24 + 6), 6)
    assert len(raw) == 3
    assert float(decoded[..., 4:].min()) >= 0.0 and float(decoded[..., 4:].max()) <= 1.0


def test_yolov7_output_shape(v7_80):
    v7_80.eval()
    with torch.no_grad():
        decoded, raw = v7_80(torch.rand(1, 3, 64, 64))
    assert tuple(decoded.shape) == (1, 3 * (64 + 16 + 4), 85)
    assert [tuple(r.shape) for r in raw] == [(1, 3, 8, 8, 85), (1, 3, 4, 4, 85), (1, 3, 2, 2, 85)]


def test_bad_inputs_are_rejected():
    m = build_model("yolov7-tiny", num_classes=1)
    with pytest.raises(ValueError, match="multiples of 32"):
        m(torch.rand(1, 3, 50, 64))
    with pytest.raises(ValueError, match="batch, 3, H, W"):
        m(torch.rand(3, 64, 64))
    with pytest.raises(ValueError, match="num_classes"):
        build_model("yolov7-tiny", num_classes=0)
    with pytest.raises(ValueError, match="layout"):
        build_model("yolov7-tiny", layout="fused")  # type: ignore[arg-type]


_KEY = re.compile(
    r"^model\.\d+\.(conv\.weight|bn\.(weight|bias|running_mean|running_var|num_batches_tracked)"
    r"|cv[1-7]\.(conv\.weight|bn\.(weight|bias|running_mean|running_var|num_batches_tracked))"
    r"|rbr_(dense|1x1)\.(0\.weight|1\.(weight|bias|running_mean|running_var|num_batches_tracked))"
    r"|m\.[012]\.(weight|bias)|(ia|im)\.[012]\.implicit|anchors|anchor_grid)$")


def test_state_dict_layout_tiny(tiny80):
    sd = tiny80.state_dict()
    assert all(_KEY.match(k) for k in sd), [k for k in sd if not _KEY.match(k)][:5]
    shapes = {k: tuple(v.shape) for k, v in sd.items()}
    assert shapes["model.0.conv.weight"] == (32, 3, 3, 3)
    assert shapes["model.7.conv.weight"] == (64, 128, 1, 1)     # 4 x 32 concatenated
    assert shapes["model.37.conv.weight"] == (256, 512, 1, 1)   # SPP joined with its shortcut
    assert shapes["model.74.conv.weight"] == (128, 64, 3, 3)
    assert shapes["model.75.conv.weight"] == (256, 128, 3, 3)
    assert shapes["model.76.conv.weight"] == (512, 256, 3, 3)
    assert shapes["model.77.m.0.weight"] == (255, 128, 1, 1)
    assert shapes["model.77.m.2.weight"] == (255, 512, 1, 1)
    assert shapes["model.77.ia.1.implicit"] == (1, 256, 1, 1)
    assert shapes["model.77.im.1.implicit"] == (1, 255, 1, 1)
    assert shapes["model.77.anchors"] == (3, 3, 2)
    assert shapes["model.77.anchor_grid"] == (3, 1, 3, 1, 1, 2)
    # anchors are stored in grid cells, anchor_grid in pixels
    assert torch.equal(sd["model.77.anchors"][0, 0], torch.tensor([10 / 8, 13 / 8]))
    assert torch.equal(sd["model.77.anchor_grid"][2, 0, 2, 0, 0], torch.tensor([373.0, 326.0]))
    conv_layers = {int(k.split(".")[1]) for k in sd if k.endswith(".conv.weight")}
    assert len(conv_layers) == 55
    assert not any(k.startswith(("model.8.", "model.31.", "model.34.", "model.39.")) for k in sd)


def test_state_dict_layout_yolov7(v7_80):
    shapes = {k: tuple(v.shape) for k, v in v7_80.state_dict().items()}
    assert all(_KEY.match(k) for k in shapes)
    assert shapes["model.51.cv1.conv.weight"] == (512, 1024, 1, 1)
    assert shapes["model.51.cv5.conv.weight"] == (512, 2048, 1, 1)
    assert shapes["model.51.cv7.conv.weight"] == (512, 1024, 1, 1)
    assert shapes["model.102.rbr_dense.0.weight"] == (256, 128, 3, 3)
    assert shapes["model.104.rbr_1x1.0.weight"] == (1024, 512, 1, 1)
    assert "model.102.rbr_identity.weight" not in shapes
    assert shapes["model.105.m.0.weight"] == (255, 256, 1, 1)
    assert shapes["model.105.ia.2.implicit"] == (1, 1024, 1, 1)
    assert not any(k.startswith("model.80.") for k in shapes)  # a concatenation
    assert shapes["model.81.conv.weight"] == (256, 512, 1, 1)   # 128 + 128 + 256 joined
    assert shapes["model.94.conv.weight"] == (512, 1024, 1, 1)  # 256 + 256 + 512 joined


def test_deploy_layout_has_no_implicit_layers():
    sd = build_model("yolov7-tiny", num_classes=1, layout="deploy").state_dict()
    assert not any(".ia." in k or ".im." in k for k in sd)
    assert tuple(sd["model.77.m.1.weight"].shape) == (18, 256, 1, 1)
