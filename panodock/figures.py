"""Figures without a display: headless pyplot on first use, and saving a figure to a file.

matplotlib is imported only when a figure is made (it is not part of the air unit's install).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | Path, *, dpi: float | None = 110) -> Path:
    """Write ``fig`` to ``path`` (its folder made if missing), close it, and return the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    pyplot().close(fig)
    return out


# One colour per mission state, the same in every figure (names, so that the core imports no unit).
STATE_COLOURS = {
    "INIT": "#9e9e9e", "TAKEOFF": "#1f77b4", "MISSION": "#17becf", "PRELANDING": "#bcbd22",
    "RETREAT": "#ff7f0e", "HOVER": "#d62728", "EMERGENCY_LANDING": "#9467bd", "LANDING": "#2ca02c",
    "LANDED": "#006400", "HOLD": "#8c564b", "PILOT": "#e377c2", "ABORTED": "#000000",
}
_SPARE = ("#7f7f7f", "#aec7e8", "#ffbb78", "#98df8a", "#ff9896", "#c5b0d5")


def state_colour(state: str) -> str:
    """The colour of ``state`` in every figure (an unknown name gets a fixed spare colour)."""
    return STATE_COLOURS.get(state, _SPARE[sum(map(ord, state)) % len(_SPARE)])


def state_segments(times, states) -> list[tuple[float, float, str]]:
    """(start, end, state) spans: each ends where the next begins, so a state of a single sample
    (0.05 s at 20 Hz) still has a width."""
    segments: list[list] = []
    for t, state in zip(times, states):
        if not segments or segments[-1][2] != state:
            if segments:
                segments[-1][1] = t
            segments.append([t, t, state])
        else:
            segments[-1][1] = t
    return [(t0, t1, s) for t0, t1, s in segments]


def draw_states(ax, times, states, *, min_width_s: float = 0.0) -> None:
    """Shade each state's span in its colour (at least ``min_width_s`` wide, so none is invisible),
    mark every hand-over from one state to the next with a vertical line, and add a legend entry per
    state that occurs."""
    segments = state_segments(times, states)
    if not segments:
        return
    span = max(segments[-1][1] - segments[0][0], 1e-9)
    least = max(min_width_s, span / 400.0)  # about one pixel column of a 400-px-wide axis
    for i, (t0, t1, state) in enumerate(segments):
        ax.axvspan(t0, max(t1, t0 + least), color=state_colour(state), alpha=0.3, lw=0)
        if i:
            ax.axvline(t0, color=state_colour(state), lw=0.8, ls="--", alpha=0.9)
    for state in dict.fromkeys(s for _, _, s in segments):
        ax.plot([], [], lw=8, alpha=0.5, color=state_colour(state), label=state)
    ax.plot([], [], color="k", lw=0.8, ls="--", label="hand-over")
