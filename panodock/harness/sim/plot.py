"""The figure of a closed-loop run, like the paper's: vehicle and people tracks, the scan, search
and danger zones, and the landing spot (left); height above the pad over time by state (right)."""

from __future__ import annotations

from pathlib import Path

from panodock.figures import draw_states, pyplot, save_figure
from panodock.harness.sim.result import SimResult


def plot_run(result: SimResult, path: str | Path) -> Path:
    plt = pyplot()
    from matplotlib.patches import Circle

    track, pad = result.track, result.pad
    fig, (ax, ax_h) = plt.subplots(1, 2, figsize=(12, 5.5), gridspec_kw={"width_ratios": [1.1, 1]})
    # local NED drawn as a map: east to the right, north up
    ax.add_patch(Circle((pad[1], pad[0]), result.r_scan, fill=False, ls="--", color="tab:orange",
                        label=f"scan zone r_s = {result.r_scan:g} m"))
    ax.add_patch(Circle((pad[1], pad[0]), result.r_search, fill=False, ls=":", color="tab:green",
                        label=f"search zone r_l = {result.r_search:g} m"))
    ax.plot([pad[1]], [pad[0]], "ks", ms=8, label="pad / camera")
    if track.vehicle:
        ax.plot([p[1] for p in track.vehicle], [p[0] for p in track.vehicle], "-", color="tab:blue",
                lw=1.5, label="vehicle")
    ids = sorted({pid for frame in track.people for pid, _, _ in frame})
    for k, pid in enumerate(ids):
        pts = [(n, e) for frame in track.people for i, n, e in frame if i == pid]
        ax.plot([e for _, e in pts], [n for n, _ in pts], "-", color="tab:red", alpha=0.6,
                label="people" if k == 0 else None)
        n_last, e_last = pts[-1]
        ax.plot([e_last], [n_last], "o", color="tab:red")
        ax.add_patch(Circle((e_last, n_last), result.r_danger, color="tab:red", alpha=0.15,
                            label=f"danger zone r_d = {result.r_danger:g} m" if k == 0 else None))
    if result.target_spot is not None:
        ax.plot([result.target_spot[1]], [result.target_spot[0]], "*", color="gold", mec="k", ms=16,
                label="chosen landing spot")
    if result.touchdown is not None:
        ax.plot([result.touchdown[1]], [result.touchdown[0]], "x", color="k", ms=10, mew=2, label="touchdown")
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    span = max(result.r_scan + 1.0, 4.0)
    ax.set_xlim(pad[1] - span, pad[1] + span)
    ax.set_ylim(pad[0] - span, pad[0] + span)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=7)
    dist = result.min_person_distance_at_touchdown
    ax.set_title(f"{result.scenario}: {result.outcome}"
                 + (f", nearest person {dist:.2f} m at touchdown" if dist is not None else "")
                 + f" (alpha {result.alpha:g})", fontsize=10)

    heights = [pad[2] - p[2] for p in track.vehicle]
    ax_h.plot(track.t, heights, color="tab:blue")
    draw_states(ax_h, track.t, track.state)
    ax_h.set_xlabel("time [s]")
    ax_h.set_ylabel("height above pad [m]")
    ax_h.grid(alpha=0.3)
    ax_h.legend(fontsize=7, loc="upper right")
    ax_h.set_title("violations: " + ("none" if not result.violations else "; ".join(result.violations))[:90],
                   fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)
