"""The differential suite: one scripted client flown against real PX4 SITL and the simulated PX4.

Every row of :func:`panodock.harness.px4_differential.compare` must hold within its stated
tolerance. Needs the real PX4 SITL build (skipped with the reason otherwise); writes the report
table to ``docs/px4_differential.md``.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from panodock.harness import px4_differential as diff
from panodock.harness import px4_sitl

REPORT = Path(__file__).resolve().parents[1] / "docs" / "px4_differential.md"
INSTANCE = 14  # apart from the scenario pool's 11 and 12 and the air-process test's 13


def _real_px4_or_skip() -> None:
    if os.environ.get("PANODOCK_FCU") != "px4-sitl":
        pytest.skip("the differential suite flies real PX4 in real time: run it with PANODOCK_FCU=px4-sitl")
    try:
        px4_sitl.find_px4_sitl()
    except px4_sitl.Px4SitlMissing as exc:
        pytest.skip(str(exc))


def write_report(px4: diff.Timeline, sim: diff.Timeline, rows: list[dict], path: Path = REPORT) -> None:
    lines = [
        "# Simulated PX4 against real PX4 SITL (differential suite)",
        "",
        "Written by `sitl_tests/test_px4_differential.py` from one flight of the same scripted pymavlink",
        "client against a fresh PX4 SITL (SIH) instance and against the simulated PX4 (estimate error on,",
        "no RC). Times in seconds; tolerances and their reasons in `px4_differential.TOLERANCES`.",
        "",
        diff.markdown_table(rows),
        f"PX4 ended: {px4.ended}; simulated ended: {sim.ended}. Boot z estimate: PX4 {px4.boot_z_estimate}, "
        f"simulated {sim.boot_z_estimate}. PX4's distance to the ground on the ground (ALTITUDE.bottom_clearance): "
        f"{'valid' if px4.range_valid_on_ground else 'not valid'} (its land detector's stage times "
        f"{'as set' if px4.range_valid_on_ground else 'tripled'}); the simulated PX4 flew the same case.",
        "",
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))


def test_simulated_px4_matches_real_px4_sitl() -> None:
    _real_px4_or_skip()
    px4 = diff.fly_real_px4(INSTANCE)
    # the simulated PX4 flies the land detector's case PX4 was in (its range reading valid on the
    # ground or not: PX4's height estimate decides, which the simulated one does not model)
    sim = diff.fly_simulated_px4(seed=1, range_valid_on_ground=bool(px4.range_valid_on_ground))
    rows = diff.compare(px4, sim)
    write_report(px4, sim, rows)
    bad = [r for r in rows if not r["ok"]]
    assert not bad, diff.markdown_table(rows)
