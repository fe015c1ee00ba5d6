"""Training and evaluation samples from a labelled data set (YOLO txt layout or COCO JSON).

``load_split(source, split)`` reads a data set root (with ``data.yaml`` and, when present,
``annotations/<split>.json``: the COCO file is preferred since its outlines give exact boxes
after rotation), a data YAML, or a COCO JSON file. ``DetectionDataset`` turns its records into
letterboxed ``(3, S, S)`` float tensors and ``(n, 5)`` label tensors ``class, cx, cy, w, h``
(normalised), augmenting with a generator seeded by ``(seed, epoch, index)``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from ground.datasets.coco import read_coco
from ground.datasets.records import Dataset, ImageRecord
from ground.datasets.yolo import read_yolo
from ground.detector.inference.letterbox import letterbox
from ground.detector.training.augment import (AugmentConfig, clip_labels, random_affine, random_flips,
                                              random_hsv, random_rotation, record_labels)


def load_split(source: str | Path, split: str) -> Dataset:
    """The records of one split (``train``, ``val``, ``test``; ``""`` = everything)."""
    p = Path(source)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such data set")
    if p.is_file() and p.suffix == ".json":
        ds = read_coco(p, split=split)
        return replace(ds, images=tuple(replace(r, split=split) for r in ds.images))
    if p.is_dir() and split and (p / "annotations" / f"{split}.json").is_file():
        ds = read_coco(p / "annotations" / f"{split}.json", root=p, split=split)
        return ds
    ds = read_yolo(p)
    if split:
        images = ds.split(split)
        if not images and split == "val":
            images = ds.split("test")
        if not images:
            have = sorted({r.split for r in ds.images})
            raise ValueError(f"{p}: no images in split {split!r} (splits here: {have})")
        ds = replace(ds, images=images)
    return ds


def read_image(root: str | Path, record: ImageRecord) -> tuple[NDArray[np.uint8], ImageRecord]:
    """The BGR image of a record, and the record with its size filled in."""
    path = Path(root) / record.file_name
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise FileNotFoundError(f"{path}: cannot read image")
    h, w = img.shape[:2]
    if (record.width, record.height) != (w, h):
        if record.width > 0 and record.height > 0:
            raise ValueError(f"{path}: labels are for {record.width}x{record.height}, image is {w}x{h}")
        record = replace(record, width=w, height=h)
    return img, record


class DetectionDataset:
    """Letterboxed, optionally augmented samples; call ``set_epoch`` to vary augmentation.

    A map-style data set for ``torch.utils.data.DataLoader``; torch is imported only to build
    tensors, so reading and augmenting samples (``sample``) works without it.
    """

    def __init__(self, dataset: Dataset, *, image_size: int, augment: AugmentConfig | None = None,
                 seed: int = 0) -> None:
        if image_size <= 0 or image_size % 32:
            raise ValueError(f"image_size must be a positive multiple of 32, got {image_size}")
        if not dataset.images:
            raise ValueError("the data set has no images")
        self.dataset = dataset
        self.root = dataset.root
        self.image_size = image_size
        self.augment = augment
        self.seed = seed
        self.epoch = 0

    def __len__(self) -> int:
        return len(self.dataset.images)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def sample(self, index: int) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
        """Letterboxed BGR image and ``(n, 5)`` labels ``class, x1, y1, x2, y2`` in its pixels."""
        img, rec = read_image(self.root, self.dataset.images[index])
        rng = np.random.default_rng([self.seed, self.epoch, index])
        cfg = self.augment
        if cfg is not None:
            img, rec = random_rotation(img, rec, rng, cfg)
        labels = record_labels(rec)
        img, lb = letterbox(img, (self.image_size, self.image_size))
        if labels.shape[0]:
            labels[:, 1:] = lb.to_input(labels[:, 1:])
        if cfg is not None:
            img, labels = random_affine(img, labels, rng, cfg)
            img, labels = random_flips(img, labels, rng, cfg)
            img = random_hsv(img, rng, cfg)
        return img, clip_labels(labels, self.image_size, self.image_size)

    def __getitem__(self, index: int) -> tuple[Any, Any]:
        import torch

        img, labels = self.sample(index)
        s = float(self.image_size)
        out = np.zeros((labels.shape[0], 5), dtype=np.float32)
        if labels.shape[0]:
            out[:, 0] = labels[:, 0]
            out[:, 1] = (labels[:, 1] + labels[:, 3]) / 2 / s
            out[:, 2] = (labels[:, 2] + labels[:, 4]) / 2 / s
            out[:, 3] = (labels[:, 3] - labels[:, 1]) / s
            out[:, 4] = (labels[:, 4] - labels[:, 2]) / s
        chw = np.ascontiguousarray(img[:, :, ::-1].transpose(2, 0, 1))
        return torch.from_numpy(chw), torch.from_numpy(out)


def collate(batch: list[tuple[Any, Any]]) -> tuple[Any, Any]:
    """uint8 images stacked to float ``[0, 1]``; targets ``(n, 6)`` with the image index first."""
    import torch

    images = torch.stack([b[0] for b in batch]).float() / 255.0
    rows = [torch.cat((torch.full((b[1].shape[0], 1), float(i)), b[1]), 1) for i, b in enumerate(batch)]
    return images, torch.cat(rows) if rows else torch.zeros((0, 6))
