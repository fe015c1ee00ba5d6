"""Fine-tune YOLOv7-tiny / YOLOv7 on a labelled data set (YOLO txt layout or COCO JSON).

Examples::

    panodock train detector --data synth/ --out runs/tiny --epochs 30 --img 416
    panodock train detector --data synth/ --out runs/tiny --weights yolov7-tiny_state.pth --person-from-coco
    panodock train detector --data synth/ --out runs/tiny --resume

``--weights`` takes a plain state dict dumped from an official checkpoint (see
``ground/detector/model/convert.py``), or with ``--official-pickle`` the official ``.pt`` itself.
"""

from __future__ import annotations

import argparse


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", required=True, help="data set root, data YAML or COCO JSON")
    p.add_argument("--out", required=True, help="output folder (checkpoints, weights, plots)")
    p.add_argument("--model", default="yolov7-tiny", choices=("yolov7-tiny", "yolov7"))
    p.add_argument("--weights", default=None, help="pretrained weights to start from (default: scratch)")
    p.add_argument("--official-pickle", action="store_true",
                   help="--weights is an official .pt (unpickled with stand-in classes)")
    p.add_argument("--person-from-coco", action="store_true",
                   help="cut an 80-class COCO head down to its person class")
    p.add_argument("--img", type=int, default=640, help="base input size (multiple of 32, default 640)")
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--optimizer", choices=("sgd", "adam"), default="sgd")
    p.add_argument("--lr0", type=float, default=None, help="initial learning rate (sgd 0.01, adam 0.001)")
    p.add_argument("--weight-decay", type=float, default=5e-4, help="on convolution weights (default 5e-4)")
    p.add_argument("--precise-bn", type=int, default=0,
                   help="re-estimate batch-norm statistics over this many batches at the end (default 0)")
    p.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N")
    p.add_argument("--no-amp", action="store_true", help="no mixed precision on CUDA")
    p.add_argument("--no-ema", action="store_true", help="no moving average of the weights")
    p.add_argument("--rotate", choices=("any", "quarter", "none"), default="any",
                   help="rotational augmentation about the fisheye centre (default any angle)")
    p.add_argument("--multi-res", type=float, default=0.5,
                   help="multi-resolution factor: sizes within base x (1 +- f); 0 = off (default 0.5)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=0, help="data loader processes (default 0)")
    p.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    p.add_argument("--max-steps", type=int, default=None, help="stop after this many steps")
    p.add_argument("--resume", action="store_true", help="continue from OUT/last.pt")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from ground.detector.model.convert import WeightsError
    from ground.detector.training.augment import AugmentConfig
    from ground.detector.training.train import TrainConfig, train
    from panodock.errors import CliError

    aug = AugmentConfig(multi_resolution=args.multi_res)
    if args.rotate == "none":
        aug = replace(aug, rotate_p=0.0)
    elif args.rotate == "quarter":
        aug = replace(aug, rotate_quarter_turns_only=True)
    lr0 = args.lr0 if args.lr0 is not None else (0.001 if args.optimizer == "adam" else 0.01)
    try:
        cfg = TrainConfig(data=args.data, out_dir=args.out, model=args.model, weights=args.weights,
                          official_pickle=args.official_pickle,
                          keep_classes=(0,) if args.person_from_coco else None, image_size=args.img,
                          epochs=args.epochs, batch_size=args.batch, optimizer=args.optimizer, lr0=lr0,
                          device=args.device, amp=not args.no_amp, ema=not args.no_ema, seed=args.seed,
                          workers=args.workers, threads=args.threads, max_steps=args.max_steps,
                          weight_decay=args.weight_decay, precise_bn_batches=args.precise_bn,
                          progress=not args.quiet, augment=aug)
        result = train(cfg, resume=args.resume)
    except (ValueError, FileNotFoundError, WeightsError) as exc:
        raise CliError(str(exc)) from exc
    last = result.history[-1] if result.history else {}
    print(f"trained {result.steps} steps, {len(result.history)} epochs; last loss {last.get('loss', float('nan')):.4f}")
    print(f"weights: {result.weights}")
    return 0
