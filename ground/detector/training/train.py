"""Fine-tuning (or training from scratch) of YOLOv7-tiny / YOLOv7 on a labelled data set.

SGD with Nesterov momentum (or AdamW), warm-up then a cosine schedule, weight decay on
convolution weights only, the YOLOv7 loss, multi-resolution batches (``±50 %`` of the base size)
and the rotational / photometric / geometric augmentations of :mod:`ground.detector.training.augment`.
On CUDA: mixed precision (AMP). EMA of the weights everywhere unless turned off. After every epoch
``last.pt`` (everything needed to resume) is written; at the end ``weights.pth`` (the EMA weights,
fp16), ``history.json`` and ``loss.png``. The same seed and data give the same run on CPU.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from torch import nn

from ground.datasets.records import Dataset
from ground.detector.model.convert import load_weights, model_for_state_dict, save_weights, with_identity_implicit
from ground.detector.model.model import YoloModel, build_model
from ground.detector.training.augment import AugmentConfig, multi_resolution_size
from ground.detector.training.dataset import DetectionDataset, collate, load_split
from ground.detector.training.ema import ModelEMA
from ground.detector.training.loss import LossWeights, YoloV7Loss


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run depends on (written into its checkpoints)."""

    data: str
    out_dir: str
    model: str = "yolov7-tiny"
    width: float = 1.0
    weights: str | None = None
    official_pickle: bool = False
    keep_classes: tuple[int, ...] | None = None
    image_size: int = 640
    epochs: int = 30
    batch_size: int = 8
    optimizer: Literal["sgd", "adam"] = "sgd"
    lr0: float = 0.01
    lrf: float = 0.1
    momentum: float = 0.937
    weight_decay: float = 5e-4
    warmup_epochs: float = 1.0
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    loss: LossWeights = field(default_factory=LossWeights)
    device: str = "cpu"
    amp: bool = True
    ema: bool = True
    seed: int = 0
    workers: int = 0
    threads: int = 2
    max_steps: int | None = None
    progress: bool = True
    train_split: str = "train"
    checkpoint_every: int = 1
    precise_bn_batches: int = 0

    def __post_init__(self) -> None:
        if self.image_size <= 0 or self.image_size % 32:
            raise ValueError(f"image_size must be a positive multiple of 32, got {self.image_size}")
        if self.epochs < 1 or self.batch_size < 1:
            raise ValueError("epochs and batch_size must be at least 1")
        if self.optimizer not in ("sgd", "adam"):
            raise ValueError(f"optimizer must be 'sgd' or 'adam', got {self.optimizer!r}")
        if self.lr0 <= 0 or not 0 < self.lrf <= 1:
            raise ValueError("lr0 must be positive and lrf within (0, 1]")


@dataclass(frozen=True)
class TrainResult:
    """What a run produced: per-epoch history, files, steps taken."""

    history: tuple[dict[str, float], ...]
    weights: Path
    last_checkpoint: Path
    steps: int


def _initial_model(cfg: TrainConfig, num_classes: int) -> YoloModel:
    if cfg.weights:
        model = load_weights(cfg.weights, official_pickle=cfg.official_pickle, keep_classes=cfg.keep_classes)
        if model.info.bn_fused:
            raise ValueError(f"{cfg.weights}: batch norms are fused into the convolutions; fine-tune from "
                             "weights with their batch norms (any official .pt has them)")
        if model.info.layout != "training":  # deploy layout: identity implicit layers, same outputs
            model = model_for_state_dict(with_identity_implicit(model.state_dict()))
        if model.num_classes != num_classes:
            raise ValueError(f"{cfg.weights} has {model.num_classes} classes but the data has {num_classes}; "
                             "pass keep_classes (e.g. (0,) for COCO's person)")
        if model.info.config != cfg.model:
            raise ValueError(f"{cfg.weights} is a {model.info.config}, not a {cfg.model}")
        return model
    return build_model(cfg.model, num_classes=num_classes, width=cfg.width)


def _optimizer(model: nn.Module, cfg: TrainConfig) -> torch.optim.Optimizer:
    decay, no_decay = [], []
    for p in model.parameters():
        (decay if p.ndim == 4 else no_decay).append(p)
    if cfg.optimizer == "adam":  # decoupled weight decay (AdamW): L2 inside Adam shrinks idle weights fast
        opt: torch.optim.Optimizer = torch.optim.AdamW(no_decay, lr=cfg.lr0, betas=(cfg.momentum, 0.999),
                                                       weight_decay=0.0)
    else:
        opt = torch.optim.SGD(no_decay, lr=cfg.lr0, momentum=cfg.momentum, nesterov=True)
    opt.add_param_group({"params": decay, "weight_decay": cfg.weight_decay})
    return opt


def _lr_factor(epoch_float: float, cfg: TrainConfig) -> float:
    return ((1 - math.cos(epoch_float * math.pi / cfg.epochs)) / 2) * (cfg.lrf - 1) + 1


def _set_lr(opt: torch.optim.Optimizer, step: int, epoch: int, n_batches: int, cfg: TrainConfig) -> None:
    base = cfg.lr0 * _lr_factor(epoch, cfg)
    warm = max(1, int(round(cfg.warmup_epochs * n_batches))) if cfg.warmup_epochs > 0 else 0
    for i, g in enumerate(opt.param_groups):
        if step < warm:
            frac = step / warm
            # with SGD, biases and norms start high, as in the official runs
            start = 0.1 if i == 0 and cfg.optimizer == "sgd" else 0.0
            g["lr"] = start + (base - start) * frac if i == 0 else base * frac
            if "momentum" in g:
                g["momentum"] = 0.8 + (cfg.momentum - 0.8) * frac
        else:
            g["lr"] = base
            if "momentum" in g:
                g["momentum"] = cfg.momentum


def _config_json(cfg: TrainConfig) -> dict[str, Any]:
    return json.loads(json.dumps(asdict(cfg)))


@torch.no_grad()
def precise_batchnorm(model: nn.Module, batches: Any, device: torch.device | str = "cpu") -> int:
    """Re-estimate batch-norm statistics as plain averages over ``batches`` (images, targets).

    Short runs leave the running statistics (momentum 0.03) far from the weights' own; this puts
    the network in eval mode where it was in training mode. Returns the number of batches used.
    """
    norms = [m for m in model.modules() if isinstance(m, nn.BatchNorm2d)]
    saved = [m.momentum for m in norms]
    for m in norms:
        m.reset_running_stats()
        m.momentum = None  # cumulative average
    was_training = model.training
    model.train()
    n = 0
    for images, _ in batches:
        model(images.to(device))
        n += 1
    for m, mom in zip(norms, saved):
        m.momentum = mom
    model.train(was_training)
    return n


def _save_checkpoint(path: Path, model: nn.Module, ema: ModelEMA | None, opt: torch.optim.Optimizer,
                     scaler: torch.amp.GradScaler, epoch: int, step: int, history: list[dict[str, float]],
                     cfg: TrainConfig) -> None:
    tmp = path.with_suffix(".tmp")
    torch.save({"model": model.state_dict(), "ema": ema.module.state_dict() if ema else None,
                "ema_updates": ema.updates if ema else 0, "optimizer": opt.state_dict(),
                "scaler": scaler.state_dict(), "epoch": epoch, "step": step, "history": history,
                "config": _config_json(cfg)}, tmp)
    tmp.replace(path)


def train(cfg: TrainConfig, *, resume: bool = False,
          on_step: Callable[[int, float], None] | None = None) -> TrainResult:
    """Run (or resume from ``out_dir/last.pt``) a training; see the module docstring."""
    torch.set_flush_denormal(True)  # faster CPU convolutions; per thread, so restored on the way out
    try:
        return _train(cfg, resume=resume, on_step=on_step)
    finally:
        torch.set_flush_denormal(False)


@dataclass
class _Run:
    """The state of a training run: the network, its loss, optimizer, AMP scaler, EMA and step."""

    cfg: TrainConfig
    model: YoloModel
    loss_fn: YoloV7Loss
    opt: torch.optim.Optimizer
    scaler: torch.amp.GradScaler
    ema: ModelEMA | None
    device: torch.device
    use_amp: bool
    step: int = 0


def _train(cfg: TrainConfig, *, resume: bool, on_step: Callable[[int, float], None] | None) -> TrainResult:
    torch.set_num_threads(max(1, cfg.threads))
    torch.manual_seed(cfg.seed)
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = load_split(cfg.data, cfg.train_split)
    names = data.names or ("person",)
    run = _start(cfg, len(names))
    start_epoch, history = 0, []
    last = out / "last.pt"
    if resume:
        start_epoch, history = _resume(run, last)
    ds = DetectionDataset(data, image_size=cfg.image_size, augment=cfg.augment, seed=cfg.seed)
    n_batches = math.ceil(len(ds) / cfg.batch_size)
    for epoch in range(start_epoch, cfg.epochs):
        row, stop = _epoch(run, ds, epoch, n_batches, on_step)
        history.append(row)
        if stop or (epoch + 1) % max(1, cfg.checkpoint_every) == 0 or epoch + 1 == cfg.epochs:
            _save_checkpoint(last, run.model, run.ema, run.opt, run.scaler, epoch, run.step, history, cfg)
        if stop:
            break
    weights = _finish(run, data, names, history, out)
    return TrainResult(tuple(history), weights, last, run.step)


def _start(cfg: TrainConfig, num_classes: int) -> _Run:
    device = torch.device(cfg.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError("device cuda was asked for but torch sees no GPU")
    model = _initial_model(cfg, num_classes).to(device)
    model.train()
    loss_fn = YoloV7Loss(model.head, cfg.loss.scaled(levels=model.head.nl, num_classes=model.num_classes,
                                                        image_size=cfg.image_size))
    opt = _optimizer(model, cfg)
    use_amp = cfg.amp and device.type == "cuda"
    scaler = torch.amp.GradScaler("cuda", enabled=use_amp)
    ema = ModelEMA(model) if cfg.ema else None
    return _Run(cfg, model, loss_fn, opt, scaler, ema, device, use_amp)


def _resume(run: _Run, last: Path) -> tuple[int, list[dict[str, float]]]:
    """Load ``last.pt`` into ``run``; the epoch to go on with and the history so far."""
    if not last.is_file():
        raise FileNotFoundError(f"{last}: nothing to resume")
    ck = torch.load(last, map_location=run.device, weights_only=True)
    run.model.load_state_dict(ck["model"], strict=True)
    run.opt.load_state_dict(ck["optimizer"])
    run.scaler.load_state_dict(ck["scaler"])
    if run.ema is not None and ck.get("ema") is not None:
        run.ema.module.load_state_dict(ck["ema"], strict=True)
        run.ema.updates = int(ck["ema_updates"])
    run.step = int(ck["step"])
    return int(ck["epoch"]) + 1, list(ck["history"])


def _epoch(run: _Run, ds: DetectionDataset, epoch: int, n_batches: int,
           on_step: Callable[[int, float], None] | None) -> tuple[dict[str, float], bool]:
    """One pass over the data (or up to ``max_steps``): its history row, and whether to stop."""
    from tqdm import tqdm

    cfg = run.cfg
    ds.set_epoch(epoch)
    gen = torch.Generator().manual_seed(cfg.seed * 1000 + epoch)
    loader = torch.utils.data.DataLoader(ds, batch_size=cfg.batch_size, shuffle=True, generator=gen,
                                         num_workers=cfg.workers, collate_fn=collate, drop_last=False)
    res_rng = np.random.default_rng([cfg.seed, epoch, 7])
    sums = np.zeros(4)
    count = 0
    stop = False
    t0 = time.monotonic()
    bar = tqdm(loader, desc=f"epoch {epoch + 1}/{cfg.epochs}", disable=not cfg.progress, leave=False)
    for images, targets in bar:
        _set_lr(run.opt, run.step, epoch, n_batches, cfg)
        loss, parts, size = _step(run, images, targets, res_rng)
        run.step += 1
        sums += np.array([float(loss.detach()), *parts.cpu().tolist()])
        count += 1
        bar.set_postfix(loss=f"{sums[0] / count:.4f}", size=size)
        if on_step is not None:
            on_step(run.step, float(loss))
        if cfg.max_steps is not None and run.step >= cfg.max_steps:
            stop = True
            break
    mean = sums / max(1, count)
    row = {"epoch": epoch + 1, "loss": float(mean[0]), "box": float(mean[1]), "obj": float(mean[2]),
           "cls": float(mean[3]), "lr": float(run.opt.param_groups[-1]["lr"]),
           "seconds": time.monotonic() - t0, "steps": run.step}
    return row, stop


def _step(run: _Run, images: torch.Tensor, targets: torch.Tensor,
          res_rng: np.random.Generator) -> tuple[torch.Tensor, torch.Tensor, int]:
    """One optimizer step on a batch at a random resolution: the loss, its parts and the size."""
    cfg, model = run.cfg, run.model
    images = images.to(run.device, non_blocking=True)
    size = multi_resolution_size(cfg.image_size, res_rng, cfg.augment.multi_resolution, model.max_stride)
    if size != images.shape[-1]:
        images = nn.functional.interpolate(images, size=(size, size), mode="bilinear", align_corners=False)
    with torch.autocast(device_type=run.device.type, enabled=run.use_amp):
        maps = model(images)
    loss, parts = run.loss_fn([m.float() for m in maps], targets.to(run.device), (size, size))
    run.opt.zero_grad(set_to_none=True)
    run.scaler.scale(loss).backward()
    run.scaler.unscale_(run.opt)
    nn.utils.clip_grad_norm_(model.parameters(), 10.0)
    run.scaler.step(run.opt)
    run.scaler.update()
    if run.ema is not None:
        run.ema.update(model)
    return loss, parts, size


def _finish(run: _Run, data: Dataset, names: Sequence[str], history: list[dict[str, float]], out: Path) -> Path:
    """Precise batch norms, then ``weights.pth``, ``history.json`` and ``loss.png``; the weights file."""
    cfg = run.cfg
    final = run.ema.module if run.ema is not None else run.model
    if cfg.precise_bn_batches > 0:
        loader = torch.utils.data.DataLoader(DetectionDataset(data, image_size=cfg.image_size, seed=cfg.seed),
                                             batch_size=cfg.batch_size, shuffle=False, collate_fn=collate)
        precise_batchnorm(final, (b for b, _ in zip(loader, range(cfg.precise_bn_batches))), run.device)
    weights = save_weights(final, out / "weights.pth", names=names, image_size=cfg.image_size,
                           extra={"epochs": len(history), "steps": run.step, "seed": cfg.seed})
    (out / "history.json").write_text(json.dumps({"config": _config_json(cfg), "history": history}, indent=2))
    try:
        from ground.detector.evaluation.plots import plot_losses

        plot_losses(history, out / "loss.png")
    except ImportError:
        pass
    return weights
