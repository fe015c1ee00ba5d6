"""Figures: one colour per state everywhere, every state visible (a single 0.05 s sample too), hand-overs marked."""

from __future__ import annotations

import pytest

from air.mission_types import State
from panodock.figures import STATE_COLOURS, draw_states, state_colour, state_segments


def test_every_mission_state_has_its_own_colour():
    assert {s.value for s in State} <= set(STATE_COLOURS)
    colours = [state_colour(s.value) for s in State]
    assert len(set(colours)) == len(colours)


def test_a_state_of_one_sample_has_a_width_and_hand_overs_are_marked():
    pytest.importorskip("matplotlib")
    from panodock.figures import pyplot

    times = [i * 0.05 for i in range(200)]
    states = ["TAKEOFF"] * 100 + ["RETREAT"] + ["HOVER"] * 99
    segments = state_segments(times, states)
    assert [s for *_, s in segments] == ["TAKEOFF", "RETREAT", "HOVER"]
    assert segments[1][1] - segments[1][0] == pytest.approx(0.05)
    fig, ax = pyplot().subplots()
    draw_states(ax, times, states)
    spans = [p for p in ax.patches]
    assert len(spans) == 3 and all(p.get_width() > 0 for p in spans if hasattr(p, "get_width"))
    assert len(ax.lines) >= 2  # two hand-over lines (plus legend entries)
    labels = ax.get_legend_handles_labels()[1]
    assert labels[:3] == ["TAKEOFF", "RETREAT", "HOVER"] and "hand-over" in labels
    pyplot().close(fig)
