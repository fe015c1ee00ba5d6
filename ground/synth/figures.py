"""Figures of a generated set: a contact sheet of labelled frames, and distance versus box area.

``python -m ground.synth.figures --out docs`` writes ``synth_contact_sheet.png`` and
``synth_distance_vs_area.png`` (the paper's "distarearel" relation on synthetic data).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from ground.synth.labels import RenderedFrame
from panodock.figures import pyplot, save_figure
from ground.synth.renderer import RecordingRenderer
from ground.synth.scene import plan_recording

NEAR_FAR_AREA = 0.0135  # the paper's near/far split of normalised box area
POSE_COLOURS = {"standing": "tab:blue", "walking": "tab:green", "crouching": "tab:orange", "sitting": "tab:red"}


def draw_labels(frame: RenderedFrame, size: int) -> np.ndarray:
    """The frame scaled to ``size`` pixels square with each person's box, id, distance and pose."""
    img = cv2.resize(frame.image, (size, size), interpolation=cv2.INTER_AREA)
    for p in frame.people:
        if p.box is None:
            continue
        cx, cy, w, h = p.box
        x0, y0 = int(round((cx - w / 2) * size)), int(round((cy - h / 2) * size))
        x1, y1 = int(round((cx + w / 2) * size)), int(round((cy + h / 2) * size))
        colour = (60, 230, 60) if p.visibility >= 0.2 else (0, 200, 255)
        cv2.rectangle(img, (x0, y0), (x1, y1), colour, 1, cv2.LINE_AA)
        text = f"{p.track_id} {p.distance:.1f}m {p.pose[:4]}"
        ty = y0 - 3 if y0 > 12 else y1 + 10
        cv2.putText(img, text, (x0, ty), cv2.FONT_HERSHEY_SIMPLEX, 0.32, (0, 0, 0), 2, cv2.LINE_AA)
        cv2.putText(img, text, (x0, ty), cv2.FONT_HERSHEY_SIMPLEX, 0.32, colour, 1, cv2.LINE_AA)
    return img


def contact_sheet(path: str | Path, *, seed: int = 0, cols: int = 4, rows: int = 3, tile: int = 240) -> Path:
    """A grid of labelled frames from indoor and outdoor recordings, written as PNG."""
    tiles = []
    for i in range(cols * rows):
        kind = ("indoor", "outdoor")[i % 2]
        plan = plan_recording(f"sheet{i}", seed * 100 + i, 40, kind=kind, people=(2, 5))
        frame = RecordingRenderer(plan).render(int(np.random.default_rng(seed + i).integers(40)))
        img = draw_labels(frame, tile)
        cv2.putText(img, f"{kind}  yaw {np.degrees(plan.camera.yaw_rad):.0f} deg", (6, tile - 8),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.38, (255, 255, 255), 1, cv2.LINE_AA)
        tiles.append(img)
    grid = np.vstack([np.hstack(tiles[r * cols:(r + 1) * cols]) for r in range(rows)])
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), grid, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return out


def distance_area_samples(*, seed: int = 0, recordings: int = 10, frames: int = 60,
                          fps: float = 1.0) -> dict[str, np.ndarray]:
    """Distance, normalised box area and pose of every labelled person in a generated set."""
    dist, area, pose = [], [], []
    for i in range(recordings):
        plan = plan_recording(f"da{i}", seed * 1000 + i, frames, kind=("indoor", "outdoor")[i % 2],
                              people=(2, 5), fps=fps)
        renderer = RecordingRenderer(plan)
        for index in range(frames):
            for p in renderer.render(index).people:
                if p.box is not None and p.visibility >= 0.2:
                    dist.append(p.distance)
                    area.append(p.box[2] * p.box[3])
                    pose.append(p.pose)
    return {"distance": np.array(dist), "area": np.array(area), "pose": np.array(pose)}


def distance_vs_area(path: str | Path, *, seed: int = 0) -> Path:
    """Scatter of ground distance against normalised box area, coloured by pose (PNG)."""
    plt = pyplot()

    data = distance_area_samples(seed=seed)
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=110)
    for pose, colour in POSE_COLOURS.items():
        sel = data["pose"] == pose
        ax.scatter(data["area"][sel], data["distance"][sel], s=5, alpha=0.45, c=colour, label=f"{pose} ({sel.sum()})")
    ax.set_xscale("log")
    ax.axvline(NEAR_FAR_AREA, color="k", lw=1, ls="--", label="area 0.0135 (near/far split)")
    ax.axhline(3.0, color="grey", lw=1, ls=":", label="3 m (scan radius)")
    ax.set_xlabel("normalised bounding-box area (w h)")
    ax.set_ylabel("ground distance to the camera (m)")
    ax.set_title(f"Synthetic set: {len(data['distance'])} labelled people, 220 deg equidistant fisheye, 640 px")
    ax.legend(fontsize=7, markerscale=2, loc="upper right")
    ax.grid(True, which="both", alpha=0.25)
    fig.tight_layout()
    return save_figure(fig, path, dpi=None)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("docs"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(contact_sheet(args.out / "synth_contact_sheet.png", seed=args.seed))
    print(distance_vs_area(args.out / "synth_distance_vs_area.png", seed=args.seed))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
