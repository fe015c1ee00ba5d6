"""Official-layout state dicts load with strict=True; layouts are recognised; pickles are handled."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from ground.detector.model import convert  # noqa: E402
from ground.detector.model.convert import (WeightsError, infer_layout, load_weights,  # noqa: E402
                                           model_for_state_dict, read_official_checkpoint, read_state_file,
                                           save_weights, select_classes)
from ground.detector.model.head import DetectHead  # noqa: E402
from ground.detector.model.layers import SPPCSPC, Concat, Conv, ImplicitAdd, ImplicitMul, MaxPool, RepConv  # noqa: E402
from ground.detector.model.model import YoloModel, build_model  # noqa: E402

torch.set_num_threads(1)


def _official_like(name: str, nc: int, layout: str, seed: int = 0) -> dict[str, torch.Tensor]:
    """A state dict with the official key names and shapes, random values, fp16 as released."""
    gen = torch.Generator().manual_seed(seed)
    ref = build_model(name, num_classes=nc, layout=layout, image_size_for_bias=None).state_dict()
    out = {}
    for k, v in ref.items():
        if k.endswith("num_batches_tracked"):
            out[k] = torch.tensor(123)
        elif k.endswith("running_var"):
            out[k] = (torch.rand(v.shape, generator=gen) + 0.5).half()
        elif k.endswith(("anchors", "anchor_grid")):
            out[k] = v.clone().half()
        else:
            out[k] = (torch.randn(v.shape, generator=gen) * 0.1).half()
    return out


def _run(model: YoloModel, x: torch.Tensor) -> torch.Tensor:
    model.eval()
    with torch.no_grad():
        return model(x)[0]


@pytest.mark.parametrize("name,nc,layout", [("yolov7-tiny", 80, "training"), ("yolov7-tiny", 80, "deploy"),
                                            ("yolov7-tiny", 1, "training"), ("yolov7", 80, "deploy")])
def test_official_layout_state_dict_loads_strictly(tmp_path, name, nc, layout):
    sd = _official_like(name, nc, layout)
    info = infer_layout(sd)
    assert (info.config, info.num_classes, info.layout, info.repconv_fused, info.bn_fused) == (
        name, nc, layout, False, False)
    path = tmp_path / "state.pth"
    torch.save(sd, path)
    model = load_weights(path)
    got = model.state_dict()
    assert set(got) == set(sd)
    for k, v in sd.items():
        assert torch.equal(got[k], v.float() if v.is_floating_point() else v), k


def test_nested_and_prefixed_dicts_and_npz_and_safetensors(tmp_path):
    sd = _official_like("yolov7-tiny", 1, "training")
    ref = model_for_state_dict(sd)
    x = torch.rand(1, 3, 64, 64)
    expected = _run(ref, x)
    torch.save({"model": {"module." + k: v for k, v in sd.items()}, "epoch": 3}, tmp_path / "nested.pt")
    np.savez(tmp_path / "w.npz", **{k: v.numpy() for k, v in sd.items()})
    # a hand-written safetensors file: 8-byte header length, JSON header, raw little-endian data
    import json

    blobs, header, offset = [], {}, 0
    for k, v in sd.items():
        arr = v.numpy()
        dtype = {"float16": "F16", "int64": "I64"}[str(arr.dtype)]
        data = arr.tobytes()
        header[k] = {"dtype": dtype, "shape": list(arr.shape), "data_offsets": [offset, offset + len(data)]}
        blobs.append(data)
        offset += len(data)
    head = json.dumps(header).encode()
    (tmp_path / "w.safetensors").write_bytes(len(head).to_bytes(8, "little") + head + b"".join(blobs))
    for f in ("nested.pt", "w.npz", "w.safetensors"):
        assert torch.allclose(_run(load_weights(tmp_path / f), x), expected), f


def test_mismatch_is_a_clear_error(tmp_path):
    sd = _official_like("yolov7-tiny", 80, "training")
    del sd["model.12.bn.running_mean"]
    with pytest.raises(WeightsError, match=r"1 missing: model\.12\.bn\.running_mean"):
        model_for_state_dict(sd)
    sd = _official_like("yolov7-tiny", 80, "training")
    sd["model.3.conv.weight"] = torch.zeros(32, 64, 3, 3)
    with pytest.raises(WeightsError, match=r"shape: model\.3\.conv\.weight"):
        model_for_state_dict(sd)
    with pytest.raises(WeightsError, match="no YOLOv7"):
        infer_layout({"model.10.m.0.weight": torch.zeros(18, 4, 1, 1)})
    (tmp_path / "junk.pth").write_bytes(b"not a checkpoint")
    with pytest.raises(Exception):
        read_state_file(tmp_path / "junk.pth")
    with pytest.raises(WeightsError, match="no such file"):
        read_state_file(tmp_path / "missing.pth")


def test_fused_layouts_are_recognised_and_load():
    torch.manual_seed(1)
    m = build_model("yolov7", num_classes=2).eval().fuse_for_inference()
    sd = m.state_dict()
    assert "model.102.rbr_reparam.weight" in sd and "model.0.conv.bias" in sd
    info = infer_layout(sd)
    assert (info.layout, info.repconv_fused, info.bn_fused) == ("deploy", True, True)
    x = torch.rand(1, 3, 64, 64)
    assert torch.allclose(_run(model_for_state_dict(sd), x), _run(m, x))


def test_deploy_weights_gain_identity_implicit_layers():
    sd = _official_like("yolov7-tiny", 2, "deploy")
    deploy = model_for_state_dict(sd)
    training = model_for_state_dict(convert.with_identity_implicit(sd))
    assert training.info.layout == "training"
    x = torch.rand(1, 3, 64, 64)
    assert torch.allclose(_run(training, x), _run(deploy, x), atol=1e-5)


def test_select_person_class_keeps_its_outputs():
    torch.manual_seed(2)
    full = build_model("yolov7-tiny", num_classes=80)
    full.eval()
    person = model_for_state_dict(select_classes(full.state_dict(), [0]))
    assert person.num_classes == 1 and person.info.layout == "training"
    x = torch.rand(1, 3, 64, 64)
    a, b = _run(full, x), _run(person, x)
    assert torch.allclose(b[..., :5], a[..., :5], atol=1e-6)
    assert torch.allclose(b[..., 5], a[..., 5], atol=1e-6)
    with pytest.raises(WeightsError, match="within 0..79"):
        select_classes(full.state_dict(), [80])


def test_save_weights_round_trip(tmp_path):
    torch.manual_seed(3)
    m = build_model("yolov7-tiny", num_classes=1)
    path = save_weights(m, tmp_path / "w.pth", names=["person"], image_size=416, half=True)
    assert convert.read_weights_meta(path)["image_size"] == 416
    loaded = load_weights(path)
    for k, v in m.state_dict().items():
        tol = 1e-3 * (1 + float(v.float().abs().max())) if v.is_floating_point() else 0
        assert torch.allclose(loaded.state_dict()[k].float(), v.float(), atol=tol), k
    with pytest.raises(ValueError, match="class names"):
        save_weights(m, tmp_path / "x.pth", names=["a", "b"])


_FAKE = {"models.yolo": {"Model": YoloModel, "IDetect": DetectHead},
         "models.common": {"Conv": Conv, "MP": MaxPool, "SP": MaxPool, "Concat": Concat, "SPPCSPC": SPPCSPC,
                           "RepConv": RepConv, "ImplicitA": ImplicitAdd, "ImplicitM": ImplicitMul}}


def test_official_pickle_is_read_without_the_official_code(tmp_path, monkeypatch):
    """A checkpoint pickling classes of modules this project does not have (as the official .pt)."""
    torch.manual_seed(4)
    model = build_model("yolov7-tiny", num_classes=3)
    expected = {k: (v.half().float() if v.is_floating_point() else v) for k, v in model.state_dict().items()}
    fakes: dict[type, type] = {}
    for mod_name, classes in _FAKE.items():
        mod = types.ModuleType(mod_name)
        for cls_name, base in classes.items():
            fake = type(cls_name, (base,), {"__module__": mod_name})
            setattr(mod, cls_name, fake)
            fakes.setdefault(base, fake)
        monkeypatch.setitem(sys.modules, mod_name, mod)
    monkeypatch.setitem(sys.modules, "models", types.ModuleType("models"))
    for module in model.modules():
        if type(module) in fakes:
            module.__class__ = fakes[type(module)]
    for attr in ("config", "info"):  # our own dataclasses would not be in an official file
        del model.__dict__[attr]
    path = tmp_path / "official.pt"
    torch.save({"model": model.half(), "optimizer": None, "epoch": -1, "training_results": None}, path)
    for name in ("models", "models.yolo", "models.common"):
        monkeypatch.delitem(sys.modules, name)
    with pytest.raises(WeightsError, match="converting first"):
        read_state_file(path)
    sd = read_official_checkpoint(path)
    assert set(sd) == set(expected)
    assert all(torch.equal(sd[k], v) for k, v in expected.items())
    loaded = model_for_state_dict(sd)
    assert loaded.num_classes == 3 and loaded.info.layout == "training"


def test_official_pickle_refuses_arbitrary_callables(tmp_path):
    import os

    class Evil:
        def __reduce__(self):
            return (os.system, ("echo pwned",))

    path = tmp_path / "evil.pt"
    torch.save({"model": Evil()}, path)
    with pytest.raises(WeightsError, match="refusing to load"):
        read_official_checkpoint(path)
