"""``panodock synth``: generate a labelled synthetic panoramic data set (YOLO, COCO, CSV tables)."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from panodock.errors import CliError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "synth",
        help="generate synthetic fisheye frames of people around the pad, with labels",
        description=(
            "Render recordings of people walking around an upward-looking fisheye camera and write "
            "them as a YOLO data set (images/, labels/, data.yaml), COCO JSON, distance tables and "
            "trajectory CSVs. Splits are whole recordings, so train and test never share one. "
            "The same arguments and seed give the same files."
        ),
    )
    p.add_argument("--out", required=True, type=Path, help="output folder (must be empty, or use --force)")
    p.add_argument("--frames", type=int, required=True, help="total number of frames over all recordings")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--scene", choices=("indoor", "outdoor", "mixed"), default="mixed",
                   help="kind of place (default: recordings alternate indoor and outdoor)")
    p.add_argument("--people", default="1-4", help="people per recording, K or MIN-MAX (default 1-4)")
    p.add_argument("--recordings", type=int, default=None,
                   help="number of recordings (default: about one per 100 frames, 2 to 8)")
    p.add_argument("--test-recordings", type=int, default=None,
                   help="recordings held out for the test split (default: a quarter, at least 1)")
    p.add_argument("--val-recordings", type=int, default=0, help="recordings for a validation split (default 0)")
    p.add_argument("--size", default="640", help="image size, N or WxH (default 640)")
    p.add_argument("--fps", type=float, default=10.0, help="frames per second within a recording (default 10)")
    p.add_argument("--fov", type=float, default=None, help="lens field of view in degrees (default 220)")
    p.add_argument("--model", choices=("equidistant", "kannala_brandt"), default="equidistant",
                   help="fisheye lens model (default equidistant)")
    p.add_argument("--no-distractors", action="store_true", help="no poles, tables, stools or bins")
    p.add_argument("--min-visibility", type=float, default=0.2,
                   help="label a person only if at least this fraction of them shows (default 0.2)")
    p.add_argument("--force", action="store_true", help="replace a data set already in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def parse_people(text: str) -> tuple[int, int]:
    """``"3"`` -> (3, 3); ``"1-4"`` -> (1, 4)."""
    try:
        if "-" in text:
            lo_s, hi_s = text.split("-", 1)
            lo, hi = int(lo_s), int(hi_s)
        else:
            lo = hi = int(text)
    except ValueError:
        raise CliError(f"--people must be K or MIN-MAX, got {text!r}") from None
    if not 0 <= lo <= hi <= 250:
        raise CliError(f"--people must satisfy 0 <= MIN <= MAX <= 250, got {text!r}")
    return lo, hi


def parse_size(text: str) -> tuple[int, int]:
    """``"640"`` -> (640, 640); ``"800x600"`` -> (800, 600)."""
    try:
        if "x" in text.lower():
            w_s, h_s = text.lower().split("x", 1)
            w, h = int(w_s), int(h_s)
        else:
            w = h = int(text)
    except ValueError:
        raise CliError(f"--size must be N or WxH, got {text!r}") from None
    if not (32 <= w <= 8192 and 32 <= h <= 8192):
        raise CliError(f"--size must be within 32..8192 pixels, got {text!r}")
    return w, h


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ground.synth.generate import OUTPUTS, SynthConfig, generate
    from panodock.fisheye import DEFAULT_FOV_DEG

    if args.frames < 1:
        raise CliError(f"--frames must be at least 1, got {args.frames}")
    recordings = args.recordings
    if recordings is None:
        recordings = 1 if args.frames < 2 else max(2, min(8, args.frames // 100))
    test = args.test_recordings
    if test is None:
        test = 0 if recordings < 2 else max(1, recordings // 4)
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        if not args.force:
            raise CliError(f"--out {out} is not empty (use --force to replace a data set there)")
        foreign = [p.name for p in out.iterdir() if p.name not in OUTPUTS]
        if foreign:
            listed = ", ".join(sorted(foreign)[:3])
            raise CliError(f"--out {out} holds files this command did not write ({listed}); refusing")
        for name in OUTPUTS:
            target = out / name
            if target.is_dir():
                shutil.rmtree(target)
            elif target.exists():
                target.unlink()
    try:
        config = SynthConfig(
            frames=args.frames, seed=args.seed, recordings=recordings, test_recordings=test,
            val_recordings=args.val_recordings, scene=None if args.scene == "mixed" else args.scene,
            people=parse_people(args.people), size=parse_size(args.size), fps=args.fps,
            fov_deg=DEFAULT_FOV_DEG if args.fov is None else args.fov, model=args.model,
            distractors=not args.no_distractors, min_visibility=args.min_visibility,
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None
    with tqdm(total=config.frames, unit="frame", desc="synth", disable=args.quiet) as bar:
        try:
            summary = generate(config, out, progress=bar.update)
        except ValueError as exc:
            raise CliError(str(exc)) from None
    for split in ("train", "val", "test"):
        if split in summary.images:
            print(f"{split}: {summary.images[split]} images, {summary.boxes[split]} boxes, "
                  f"recordings {', '.join(summary.recordings[split])}")
    print(f"wrote {out / 'data.yaml'}")
    return 0
