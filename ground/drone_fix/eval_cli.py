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
    p.add_argument("--figure", type=Path, default=None,
                   help="write a PNG: one frame per condition, whole and around the drone, with the fix")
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
    if args.figure is not None:
        write_figure(args.figure, seed=args.seed, size=args.size)
    if args.json:
        print(json.dumps([asdict(c) | {"recall": c.recall} for c in cells], indent=2))
    else:
        print(table)
    return 0


def write_figure(path: Path, *, seed: int = 0, size: int = 640) -> None:
    """One rendered frame per condition (2-3 m): the frame and a 4x zoom around the drone, the true
    beacon pixel as a red cross and the fix's pixel as a green circle."""
    import cv2
    import numpy as np

    from ground.drone_fix.evaluate import CONDITIONS, _plan
    from ground.drone_fix.fixer import DroneFixer
    from ground.synth.renderer import RecordingRenderer

    tiles = []
    for k, condition in enumerate(CONDITIONS):
        plan = _plan(condition, 2.5, seed * 1009 + 17 + k, 1, size, 15.0)
        frame = RecordingRenderer(plan).render(0)
        d = frame.drone
        fixer = DroneFixer()
        fixer.observe_vehicle(d.north + 1.0, d.east - 0.5, d.down + fixer.config.beacon_landed_m, 0.0)
        result = fixer.process(frame.image, plan.camera, t=0.0, frame_seq=0, time_boot_ms=0, pad_id=1)
        whole = cv2.resize(frame.image, (320, 320), interpolation=cv2.INTER_AREA)
        u, v = d.beacon_pixel
        half = 30
        x0, y0 = int(min(max(u - half, 0), size - 2 * half)), int(min(max(v - half, 0), size - 2 * half))
        zoom = cv2.resize(frame.image[y0:y0 + 2 * half, x0:x0 + 2 * half], (240, 240), interpolation=cv2.INTER_NEAREST)
        scale = 240 / (2 * half)
        cv2.drawMarker(zoom, (int((u - x0) * scale), int((v - y0) * scale)), (0, 0, 255), cv2.MARKER_CROSS, 14, 1)
        if result is not None:
            cv2.circle(zoom, (int((result.blob.u - x0) * scale), int((result.blob.v - y0) * scale)), 10, (0, 255, 0), 1)
        zoom = cv2.copyMakeBorder(zoom, 40, 40, 0, 0, cv2.BORDER_CONSTANT, value=(255, 255, 255))
        cv2.putText(zoom, condition, (8, 28), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (0, 0, 0), 2)
        tiles.append(np.concatenate([whole, zoom], axis=1))
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), np.concatenate(tiles, axis=0), [cv2.IMWRITE_PNG_COMPRESSION, 9])
