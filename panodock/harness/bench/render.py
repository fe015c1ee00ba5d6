"""``panodock bench render``: how fast synthetic 640x640 frames render on this machine.

Measures the renderer alone (labels included, no disk writes) over indoor and outdoor recordings
with four people each; the background of a recording is built once and timed apart.
"""

from __future__ import annotations

import argparse
import time

from ground.synth.renderer import RecordingRenderer
from ground.synth.scene import plan_recording


def run(args: argparse.Namespace) -> dict[str, object]:
    """``{"fps_640": ..., ...}`` for ``args.quick`` (a smoke run) and ``args.seed``."""
    quick = bool(getattr(args, "quick", False))
    seed = int(getattr(args, "seed", 0))
    frames = 20 if quick else 150
    people = 4
    rendered = 0
    render_s = 0.0
    setup_s = 0.0
    for i, kind in enumerate(("indoor", "outdoor")):
        plan = plan_recording(f"bench{i}", seed * 2 + i, frames, kind=kind, people=(people, people))
        t0 = time.perf_counter()
        renderer = RecordingRenderer(plan)
        t1 = time.perf_counter()
        renderer.render(0)  # warm up
        t2 = time.perf_counter()
        for index in range(1, frames):
            renderer.render(index)
        t3 = time.perf_counter()
        setup_s += t1 - t0
        render_s += t3 - t2
        rendered += frames - 1
    return {
        "fps_640": rendered / render_s,
        "ms_per_frame": 1000.0 * render_s / rendered,
        "background_ms": 1000.0 * setup_s / 2,
        "frames": rendered,
        "people": people,
        "size": 640,
        "quick": quick,
    }
