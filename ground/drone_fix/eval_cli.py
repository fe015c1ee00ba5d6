"""Evaluate the drone fix on rendered frames: recall and ray / horizontal error by height and light.

    panodock eval drone-fix [--recordings 6] [--frames 20] [--seed 0] [--markdown docs/drone_fix.md] [--json]

Renders recordings with the drone's beacon at 1-5 m above the ground under three conditions
(``plain``; ``sun``: the sun 4-12 degrees from the drone with lens glare; ``low``: 10-30 degrees
above the horizon, partly hidden), runs the pad's fixer on every frame with the vehicle's drifted
reports at 2 Hz, and prints one row per height and condition (:mod:`ground.drone_fix.evaluate`).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--recordings", type=int, default=6, help="recordings per height and condition")
    p.add_argument("--frames", type=int, default=20, help="frames per recording")
    p.add_argument("--seed", type=int, default=0, help="seed of the rendered scenes")
    p.add_argument("--size", type=int, default=640, help="image size (square)")
    p.add_argument("--height-sd", type=float, default=0.1, help="error of the vehicle's reported height (m)")
    p.add_argument("--markdown", type=Path, default=None, help="write the table into this file's marked block")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


BEGIN, END = "<!-- drone-fix-table:begin -->", "<!-- drone-fix-table:end -->"


def run(args: argparse.Namespace) -> int:
    from ground.drone_fix.evaluate import evaluate, markdown_table

    cells = evaluate(recordings=args.recordings, frames=args.frames, seed=args.seed, size=args.size,
                     height_sd=args.height_sd)
    table = markdown_table(cells)
    if args.markdown is not None:
        text = args.markdown.read_text() if args.markdown.exists() else f"{BEGIN}\n{END}\n"
        if BEGIN not in text or END not in text:
            text = text.rstrip("\n") + f"\n\n{BEGIN}\n{END}\n"
        head, rest = text.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
        args.markdown.write_text(f"{head}{BEGIN}\n{table}\n{END}{tail}")
    if args.json:
        print(json.dumps([asdict(c) | {"recall": c.recall} for c in cells], indent=2))
    else:
        print(table)
    return 0
