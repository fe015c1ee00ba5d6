"""Augmentations, the YOLOv7 loss and its assignment, and short training runs on tiny images."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

torch = pytest.importorskip("torch")

from ground.datasets.records import Box, ImageRecord, ObjectLabel  # noqa: E402
from ground.detector.inference.backends import BackendDetector, TorchBackend  # noqa: E402
from ground.detector.inference.nms import iou_matrix  # noqa: E402
from ground.detector.model.convert import load_weights  # noqa: E402
from ground.detector.model.model import build_model  # noqa: E402
from ground.detector.training.augment import (AugmentConfig, multi_resolution_size,  # noqa: E402
                                              random_flips, random_hsv, random_rotation, record_labels)
from ground.detector.training.dataset import DetectionDataset, collate, load_split  # noqa: E402
from ground.detector.training.loss import LossWeights, YoloV7Loss  # noqa: E402
from ground.detector.training.train import TrainConfig, train  # noqa: E402

torch.set_num_threads(1)
SIZE = 64


def _person(rng: np.random.Generator) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """A dark fisheye disc with one obvious 'person': red body, pale head."""
    img = np.full((SIZE, SIZE, 3), 40, np.uint8)
    cv2.circle(img, (SIZE // 2, SIZE // 2), SIZE // 2 - 1, (70, 60, 50), -1)
    w, h = int(rng.integers(16, 22)), int(rng.integers(22, 30))
    x, y = int(rng.integers(2, SIZE - w - 2)), int(rng.integers(2, SIZE - h - 2))
    cv2.rectangle(img, (x, y + h // 4), (x + w - 1, y + h - 1), (40, 40, 220), -1)
    cv2.circle(img, (x + w // 2, y + h // 8 + 1), max(2, w // 4), (150, 190, 230), -1)
    return img, (x, y, x + w, y + h)


def _write_dataset(root: Path, n: int, seed: int = 0) -> list[tuple[int, int, int, int]]:
    rng = np.random.default_rng(seed)
    boxes = []
    for split in ("images/train", "labels/train"):
        (root / split).mkdir(parents=True, exist_ok=True)
    for i in range(n):
        img, (x1, y1, x2, y2) = _person(rng)
        cv2.imwrite(str(root / "images/train" / f"{i:02d}.png"), img)
        (root / "labels/train" / f"{i:02d}.txt").write_text(
            f"0 {(x1 + x2) / 2 / SIZE:.6f} {(y1 + y2) / 2 / SIZE:.6f} {(x2 - x1) / SIZE:.6f} {(y2 - y1) / SIZE:.6f}\n")
        boxes.append((x1, y1, x2, y2))
    (root / "data.yaml").write_text("train: images/train\nval: images/train\nnames: [person]\n")
    return boxes


# ---------------------------------------------------------------------------- augmentation

def test_multi_resolution_sizes_stay_within_half_either_way():
    rng = np.random.default_rng(0)
    sizes = {multi_resolution_size(640, rng, 0.5) for _ in range(2000)}
    assert sizes == set(range(320, 961, 32))
    assert multi_resolution_size(640, rng, 0.0) == 640
    assert {multi_resolution_size(64, rng, 0.5) for _ in range(200)} == {32, 64, 96}


def test_rotation_about_the_centre_and_flips_move_boxes_exactly():
    img = np.zeros((100, 100, 3), np.uint8)
    img[10:30, 60:90] = 255  # x 60..90, y 10..30
    rec = ImageRecord("a.png", 100, 100, (ObjectLabel(Box.from_pixels_xyxy(60, 10, 90, 30, 100, 100)),))
    cfg = AugmentConfig(rotate_p=1.0, rotate_quarter_turns_only=True)
    rng = np.random.default_rng(1)
    out, r = random_rotation(img, rec, rng, cfg)
    ys, xs = np.where(out[:, :, 0] > 0)
    lab = record_labels(r)[0]
    assert np.allclose(lab[1:], [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], atol=1e-6)
    flipped, labs = random_flips(img, record_labels(rec), np.random.default_rng(0),
                                 AugmentConfig(flip_lr=1.0, flip_ud=1.0))
    assert labs[0, 1:].tolist() == [10.0, 70.0, 40.0, 90.0]
    assert flipped[70:90, 10:40].min() == 255 and flipped.sum() == img.sum()


def test_hsv_and_bad_configs():
    img = np.random.default_rng(0).integers(0, 255, (16, 16, 3), dtype=np.uint8)
    out = random_hsv(img, np.random.default_rng(0), AugmentConfig())
    assert out.shape == img.shape and out.dtype == np.uint8 and not np.array_equal(out, img)
    assert random_hsv(img, np.random.default_rng(0), AugmentConfig.none()) is img
    with pytest.raises(ValueError, match="probability"):
        AugmentConfig(flip_lr=2.0)
    with pytest.raises(ValueError, match="multi_resolution"):
        AugmentConfig(multi_resolution=1.5)


def test_dataset_samples_and_collate(tmp_path):
    boxes = _write_dataset(tmp_path, 3)
    ds = DetectionDataset(load_split(tmp_path, "train"), image_size=96)
    img, lab = ds[0]
    assert img.shape == (3, 96, 96) and img.dtype == torch.uint8
    x1, y1, x2, y2 = boxes[0]  # 64 -> 96: scale 1.5, no padding
    assert lab.shape == (1, 5)
    assert lab[0].tolist() == pytest.approx([0, (x1 + x2) / 2 / SIZE, (y1 + y2) / 2 / SIZE,
                                             (x2 - x1) / SIZE, (y2 - y1) / SIZE], abs=1e-5)
    images, targets = collate([ds[0], ds[1]])
    assert images.shape == (2, 3, 96, 96) and float(images.max()) <= 1.0
    assert targets[:, 0].tolist() == [0.0, 1.0]
    with pytest.raises(ValueError, match="no images in split"):
        load_split(tmp_path, "test")


# ---------------------------------------------------------------------------------- loss

def test_candidate_cells_are_the_centre_and_two_nearest_neighbours():
    model = build_model("yolov7-tiny", num_classes=1)
    loss = YoloV7Loss(model.head)
    maps = [torch.zeros(1, 3, n, n, 6) for n in (8, 4, 2)]
    target = torch.tensor([[0, 0, 0.3, 0.3, 0.25, 0.25]])  # 16x16 px box centred at (19.2, 19.2)
    cands = loss._candidates(maps, target)
    cells = [sorted({(int(a), int(j), int(i)) for a, j, i in zip(c.a, c.gj, c.gi)}) for c in cands]
    # level 0 (8x8): centre (2.4, 2.4) -> cell (2, 2) plus left (1) and upper (1) neighbours; all anchors
    assert cells[0] == sorted((a, j, i) for a in range(3) for j, i in ((2, 2), (2, 1), (1, 2)))
    # level 1 (4x4): anchors 0 and 1 are within 4x of a 1-cell box, anchor 2 (59x119 px) is not
    assert cells[1] == sorted((a, j, i) for a in range(2) for j, i in ((1, 1), (1, 0), (0, 1)))
    assert cells[2] == []  # every level-2 anchor is more than 4x the box


def test_zero_box_loss_on_empty_targets():
    torch.manual_seed(0)
    model = build_model("yolov7-tiny", num_classes=2)
    model.train()
    maps = model(torch.rand(2, 3, 64, 64))
    loss_fn = YoloV7Loss(model.head, LossWeights().scaled(levels=3, num_classes=2, image_size=64))
    total, (lbox, lobj, lcls) = loss_fn(maps, torch.zeros((0, 6)), (64, 64))
    assert float(lbox) == 0.0 and float(lcls) == 0.0
    assert float(lobj) > 0.0 and float(total.detach()) == pytest.approx(2 * float(lobj))
    total.backward()  # objectness alone still gives gradients
    with pytest.raises(ValueError, match=r"\(n, 6\)"):
        loss_fn(maps, torch.zeros((3, 5)), (64, 64))


def test_loss_decreases_over_a_few_steps(tmp_path):
    _write_dataset(tmp_path, 4)
    ds = DetectionDataset(load_split(tmp_path, "train"), image_size=SIZE)
    images, targets = collate([ds[i] for i in range(4)])
    torch.manual_seed(0)
    model = build_model("yolov7-tiny", num_classes=1, image_size_for_bias=SIZE)
    model.train()
    loss_fn = YoloV7Loss(model.head, LossWeights().scaled(levels=3, num_classes=1, image_size=SIZE))
    opt = torch.optim.Adam(model.parameters(), lr=2e-3)
    losses = []
    for _ in range(20):
        loss, _ = loss_fn(model(images), targets, (SIZE, SIZE))
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    # the objectness loss jumps for a step or two whenever the anchors a target is assigned to change
    # (which steps, differs with the CPU's kernels): judge the last five steps, not the last one
    assert float(np.median(losses[-5:])) < 0.6 * losses[0]
    assert all(np.isfinite(losses))


# ------------------------------------------------------------------------------ training

def _cfg(root: Path, out: Path, **kw) -> TrainConfig:
    base = dict(data=str(root), out_dir=str(out), image_size=SIZE, epochs=1, batch_size=2, optimizer="adam",
                lr0=2e-3, momentum=0.9, weight_decay=0.0, warmup_epochs=0.0, augment=AugmentConfig.none(),
                ema=False, progress=False, seed=3, checkpoint_every=1000, threads=1)
    base.update(kw)
    return TrainConfig(**base)


def test_training_is_deterministic_and_resumes(tmp_path):
    _write_dataset(tmp_path / "data", 2)
    aug = AugmentConfig(multi_resolution=0.5)
    a = train(_cfg(tmp_path / "data", tmp_path / "a", epochs=2, augment=aug, ema=True, width=0.25))
    b = train(_cfg(tmp_path / "data", tmp_path / "b", epochs=1, augment=aug, ema=True, width=0.25))
    assert [h["loss"] for h in a.history][:1] == [h["loss"] for h in b.history]
    resumed = train(_cfg(tmp_path / "data", tmp_path / "b", epochs=2, augment=aug, ema=True, width=0.25), resume=True)
    assert [h["loss"] for h in resumed.history] == [h["loss"] for h in a.history]
    assert resumed.steps == a.steps == 2
    sa, sb = load_weights(a.weights).state_dict(), load_weights(resumed.weights).state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    for name in ("last.pt", "weights.pth", "history.json", "loss.png"):
        assert (tmp_path / "a" / name).is_file()
    with pytest.raises(FileNotFoundError, match="nothing to resume"):
        train(_cfg(tmp_path / "data", tmp_path / "c"), resume=True)
    with pytest.raises(ValueError, match="multiple of 32"):
        _cfg(tmp_path, tmp_path, image_size=50)


def test_a_model_trained_for_seconds_finds_an_obvious_person(tmp_path):
    """A quarter-width YOLOv7-tiny, 60 Adam steps on four images: its top box is on the person."""
    boxes = _write_dataset(tmp_path / "data", 4, seed=5)
    res = train(_cfg(tmp_path / "data", tmp_path / "run", epochs=100, batch_size=4, max_steps=60, lr0=6e-3,
                     width=0.25, precise_bn_batches=1))
    assert res.steps == 60
    model = load_weights(res.weights)
    assert model.info.width == 0.25
    det = BackendDetector(TorchBackend(model), input_size=SIZE, conf_threshold=0.001)
    found, scores = 0, []
    for i, gt in enumerate(boxes):
        img = cv2.imread(str(tmp_path / "data/images/train" / f"{i:02d}.png"))
        best = max(det.detect(img), key=lambda d: d.score)
        scores.append(best.score)
        found += iou_matrix(np.array([[best.x1, best.y1, best.x2, best.y2]]), np.array([gt]))[0, 0] >= 0.5
    empty = np.full((SIZE, SIZE, 3), 40, np.uint8)
    background = max((d.score for d in det.detect(empty)), default=0.0)
    assert found >= 3, (found, scores)
    assert np.median(scores) > 2 * background, (scores, background)


def test_fine_tuning_from_coco_layout_weights_keeps_the_person_class(tmp_path):
    from ground.detector.model.convert import save_weights

    _write_dataset(tmp_path / "data", 2)
    torch.manual_seed(7)
    coco = build_model("yolov7-tiny", num_classes=80, layout="deploy", width=0.25)
    names = ["person"] + [f"c{i}" for i in range(79)]
    weights = save_weights(coco, tmp_path / "coco.pth", names=names, half=False)
    with pytest.raises(ValueError, match="keep_classes"):
        train(_cfg(tmp_path / "data", tmp_path / "x", weights=str(weights), width=0.25, max_steps=1))
    res = train(_cfg(tmp_path / "data", tmp_path / "ft", weights=str(weights), keep_classes=(0,),
                     width=0.25, max_steps=1))
    tuned = load_weights(res.weights)
    assert res.steps == 1 and tuned.num_classes == 1 and tuned.info.layout == "training"
