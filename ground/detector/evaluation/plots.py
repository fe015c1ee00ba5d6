"""Training-loss and precision-recall plots (matplotlib, no display needed)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from panodock.figures import pyplot, save_figure




def plot_losses(history: Sequence[Mapping[str, float]], path: str | Path) -> Path:
    """Total, box, objectness and class loss per epoch."""
    plt = pyplot()
    epochs = [h["epoch"] for h in history]
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.2))
    for ax, key in zip(axes, ("loss", "box", "obj", "cls")):
        ax.plot(epochs, [h[key] for h in history], marker="o", ms=3)
        ax.set_title(key)
        ax.set_xlabel("epoch")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_pr_curves(curves: Mapping[str, tuple[np.ndarray, np.ndarray]], path: str | Path,
                   *, title: str = "precision-recall at IoU 0.5") -> Path:
    """One precision-recall curve per label (``{label: (recall, precision)}``)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5, 4.2))
    for label, (recall, precision) in curves.items():
        ax.plot(recall, precision, label=label)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("recall")
    ax.set_ylabel("precision")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left")
    fig.tight_layout()
    return save_figure(fig, path)
