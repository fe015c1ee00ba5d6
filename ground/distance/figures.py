"""Figures of the distance comparison: predicted against true distance on the held-out recording."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ground.distance.training import SAFE_RANGE_M, regression_metrics
from panodock.figures import pyplot, save_figure


def plot_predictions(truth: NDArray[np.float64], predictions: Mapping[str, NDArray[np.float64]],
                     path: str | Path, *, title: str = "") -> Path:
    """One panel per estimator: predicted vs true ground distance, the identity line and r_s."""
    plt = pyplot()

    names = list(predictions)
    if not names:
        raise ValueError("nothing to plot")
    top = float(max(truth.max(), *(p.max() for p in predictions.values()))) * 1.05
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3.6), squeeze=False)
    for ax, name in zip(axes[0], names):
        pred = predictions[name]
        m = regression_metrics(truth, pred)
        ax.scatter(truth, pred, s=6, alpha=0.6)
        ax.plot([0, top], [0, top], "k--", lw=0.8)
        ax.axvline(SAFE_RANGE_M, color="tab:red", lw=0.6, alpha=0.6)
        ax.axhline(SAFE_RANGE_M, color="tab:red", lw=0.6, alpha=0.6)
        ax.set_xlim(0, top)
        ax.set_ylim(0, top)
        ax.set_aspect("equal")
        ax.set_xlabel("true distance (m)")
        ax.set_title(f"{name}\nMAE {m.mae:.3f} m, ExpVar {m.expvar:.3f}", fontsize=9)
    axes[0][0].set_ylabel("predicted distance (m)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)
