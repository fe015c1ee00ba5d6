"""Localization metrics against a ground-truth trajectory, and the trajectory plots.

Metrics as the paper reports them (its Fig. "vislocperf"): the average positioning error (APE,
mean Euclidean distance between predicted and true positions) and the cosine similarity of the
predicted and true directions from the camera, each over the frames in which the person was
detected: missed frames, and frames without ground truth, are left out (and counted). The true
positions come from the ground-truth tracks interpolated at each predicted time
(:class:`ground.datasets.gt_join.TruthTracks`). The positions themselves are computed by
:mod:`ground.localization.locate`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ground.datasets.gt_join import TruthTracks
from ground.datasets.tables import TrajectoryPoint
from ground.tracking import assign
from panodock.figures import pyplot, save_figure

FloatArray = NDArray[np.float64]


def average_positioning_error(predicted: ArrayLike, truth: ArrayLike) -> float:
    """Mean Euclidean distance between matched ``(N, 2)`` positions."""
    p, q = _pairs(predicted, truth)
    return float(np.mean(np.hypot(p[:, 0] - q[:, 0], p[:, 1] - q[:, 1])))


def cosine_similarity(predicted: ArrayLike, truth: ArrayLike, camera_ne: tuple[float, float] = (0.0, 0.0)) -> float:
    """Mean cosine of the angle between predicted and true directions from the camera."""
    p, q = _pairs(predicted, truth)
    p, q = p - np.asarray(camera_ne), q - np.asarray(camera_ne)
    norms = np.linalg.norm(p, axis=1) * np.linalg.norm(q, axis=1)
    if np.any(norms == 0):
        raise ValueError("a position at the camera has no direction; cosine similarity is undefined")
    return float(np.mean(np.sum(p * q, axis=1) / norms))


def _pairs(predicted: ArrayLike, truth: ArrayLike) -> tuple[FloatArray, FloatArray]:
    p = np.asarray(predicted, dtype=float).reshape(-1, 2)
    q = np.asarray(truth, dtype=float).reshape(-1, 2)
    if p.shape != q.shape or p.size == 0:
        raise ValueError(f"need equally many (>0) predicted and true positions, got {len(p)} and {len(q)}")
    return p, q


@dataclass(frozen=True)
class TrackScore:
    """One ground-truth track: APE and cosine similarity over its detected frames."""

    track_id: int
    ape: float
    cossim: float
    frames: int  # frames with a matched prediction (scored)
    missed: int  # frames with ground truth but no prediction (left out)


@dataclass
class LocalizationReport:
    tracks: list[TrackScore] = field(default_factory=list)
    unmatched_predictions: int = 0
    pairs: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = field(default_factory=dict)  # id -> t, pred, truth

    @property
    def overall(self) -> TrackScore:
        """All tracks pooled (frame-weighted)."""
        if not self.pairs:
            return TrackScore(0, math.nan, math.nan, 0, sum(s.missed for s in self.tracks))
        pred = np.concatenate([v[1] for v in self.pairs.values()])
        true = np.concatenate([v[2] for v in self.pairs.values()])
        return TrackScore(0, average_positioning_error(pred, true), cosine_similarity(pred, true),
                          len(pred), sum(s.missed for s in self.tracks))

    def markdown(self) -> str:
        lines = ["| Trajectory | APE (m) | Cossim | frames scored | frames missed |", "| --- | ---: | ---: | ---: | ---: |"]
        for s in self.tracks:
            lines.append(f"| person {s.track_id} | {s.ape:.3f} | {s.cossim:.4f} | {s.frames} | {s.missed} |")
        o = self.overall
        lines.append(f"| all | {o.ape:.3f} | {o.cossim:.4f} | {o.frames} | {o.missed} |")
        return "\n".join(lines)


def evaluate(predicted: Iterable[TrajectoryPoint], truth: Sequence[TrajectoryPoint], *,
             frame_times: Sequence[float] | None = None, match: str = "id", gate_m: float = 1.5,
             max_gap_s: float = 0.5, camera_ne: tuple[float, float] = (0.0, 0.0)) -> LocalizationReport:
    """Score predicted positions against ground truth interpolated at each predicted time.

    ``match="id"``: predicted ids are ground-truth ids (boxes associated to labelled people).
    ``match="nearest"``: per frame, predictions are assigned to true positions one to one by distance,
    within ``gate_m``. ``frame_times`` are the processed frames (default: the times that hold
    predictions); a true track present at one of them with no prediction counts as missed there.
    """
    if match not in ("id", "nearest"):
        raise ValueError(f"match must be 'id' or 'nearest', got {match!r}")
    by_time: dict[float, list[TrajectoryPoint]] = {}
    for p in predicted:
        by_time.setdefault(round(p.t, 6), []).append(p)
    times = sorted({round(t, 6) for t in frame_times} if frame_times is not None else by_time)
    tracks = TruthTracks(truth)
    hits: dict[int, list[tuple[float, float, float, float, float]]] = {}
    missed: dict[int, int] = {}
    unmatched = 0
    for t in times:
        here = tracks.at(t, max_gap_s)
        ids = sorted(here)
        pairs, left = _pair_frame(by_time.get(t, []), here, match, gate_m)
        unmatched += left
        seen = set()
        for tid, p in pairs:
            if tid in seen:  # two predictions claim one person: the second is a false positive
                unmatched += 1
                continue
            seen.add(tid)
            hits.setdefault(tid, []).append((t, p.north, p.east, *here[tid]))
        for tid in ids:
            if tid not in seen:
                missed[tid] = missed.get(tid, 0) + 1
    report = LocalizationReport(unmatched_predictions=unmatched)
    for tid in sorted(set(hits) | set(missed)):
        rows = np.array(hits.get(tid, []), dtype=float).reshape(-1, 5)
        if len(rows):
            pred, true = rows[:, 1:3], rows[:, 3:5]
            report.pairs[tid] = (rows[:, 0], pred, true)
            report.tracks.append(TrackScore(tid, average_positioning_error(pred, true),
                                            cosine_similarity(pred, true, camera_ne), len(rows), missed.get(tid, 0)))
        else:
            report.tracks.append(TrackScore(tid, math.nan, math.nan, 0, missed.get(tid, 0)))
    return report


def _pair_frame(preds: list[TrajectoryPoint], here: Mapping[int, tuple[float, float]], match: str,
                gate_m: float) -> tuple[list[tuple[int, TrajectoryPoint]], int]:
    """One frame's predictions paired with the true tracks present (by id, or nearest within
    ``gate_m``), and how many predictions were left without a true track."""
    if match == "id":
        pairs = [(p.track_id, p) for p in preds if p.track_id in here]
        return pairs, len(preds) - len(pairs)
    ids = sorted(here)
    cost = np.array([[math.hypot(p.north - here[i][0], p.east - here[i][1]) for i in ids] for p in preds])
    chosen = assign(cost.reshape(len(preds), len(ids)), gate_m)
    return [(ids[c], preds[r]) for r, c in chosen], len(preds) - len(chosen)


def plot_trajectories(reports: Mapping[str, LocalizationReport], path: str, *, title: str = "",
                      range_m: float | None = None) -> None:
    """Predicted against true trajectories, one panel per person of each report, in the pad frame
    (the paper's Fig. "vislocal"; missed frames are left out)."""
    plt = pyplot()

    panels = [(label, s) for label, rep in reports.items() for s in rep.tracks if s.frames]
    if not panels:
        raise ValueError("no scored frames to plot")
    fig, axes = plt.subplots(1, len(panels), figsize=(3.8 * len(panels), 4.3), squeeze=False)
    for ax, (label, s) in zip(axes[0], panels):
        _, pred, true = reports[label].pairs[s.track_id]
        ax.plot(true[:, 1], true[:, 0], "-", color="tab:green", lw=1.2, label="ground truth")
        ax.plot(pred[:, 1], pred[:, 0], ".", color="tab:blue", ms=3, label="predicted")
        ax.plot([0], [0], "k^", ms=7, label="camera")
        lim = range_m or float(np.max(np.abs(np.concatenate([pred, true])))) * 1.1 + 0.2
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("east (m)")
        ax.set_title(f"{label} person {s.track_id}\nAPE {s.ape:.3f} m, cossim {s.cossim:.4f}", fontsize=9)
    axes[0][0].set_ylabel("north (m)")
    axes[0][0].legend(fontsize=7, loc="lower left")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
