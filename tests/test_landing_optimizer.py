"""Tests of the emergency landing optimizer on small synthetic scenes with exact expectations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from air.landing_optimizer import (
    FEASIBILITY_TOL_M,
    LandingProblem,
    LandingSolution,
    choose_landing_spot,
    constraint_violation,
    dense_grid_optimum,
    objective,
    paper_single_start,
)

FINE_STEP_M = 0.002  # grid for agreement checks: its optimum is within 0.1 % of the true one here


def problem(
    persons: tuple[tuple[float, float], ...],
    *,
    centre: tuple[float, float] = (0.0, 0.0),
    r_search: float = 1.0,
    r_danger: float = 0.5,
    r_scan: float = 3.0,
    alpha: float = 1.0,
) -> LandingProblem:
    return LandingProblem(persons, centre, r_search, r_danger, r_scan, alpha)


def rim_reference(p: LandingProblem, samples: int = 200_000) -> tuple[float, float]:
    """Best safe rim point by a very fine angular scan (valid where the optimum lies on the rim)."""
    angle = np.linspace(0.0, 2.0 * math.pi, samples, endpoint=False)
    pts = np.stack([p.centre[0] + p.r_search * np.cos(angle), p.centre[1] + p.r_search * np.sin(angle)], 1)
    values = np.array([objective(p, (float(a), float(b))) for a, b in pts[:: samples // 2000]])
    coarse = int(np.argmax(values)) * (samples // 2000)
    window = np.arange(coarse - samples // 1000, coarse + samples // 1000) % samples
    fine = np.array([objective(p, (float(pts[i, 0]), float(pts[i, 1]))) for i in window])
    best = pts[window[int(np.argmax(fine))]]
    return float(best[0]), float(best[1])


def assert_safe(p: LandingProblem, s: LandingSolution) -> None:
    assert s.feasible and s.spot is not None and s.objective is not None
    assert constraint_violation(p, s.spot) <= FEASIBILITY_TOL_M
    assert s.objective == pytest.approx(objective(p, s.spot), rel=1e-12)


RING = tuple(
    (r * math.cos(math.radians(a)), r * math.sin(math.radians(a)))
    for r, a in zip((0.95, 1.0, 1.05, 0.98, 1.02, 0.97, 1.0, 1.04), range(0, 360, 45))
)
SCENES = {
    "two people": ((0.9, 0.0), (0.0, 2.5)),
    "four people": ((-1.46, 0.66), (0.05, -0.29), (-0.82, 0.56), (0.66, 0.86)),
    "rim blocked, pocket inside": RING + ((2.5, 0.3),),
    "narrow gap on the rim": ((1.0, 0.505), (1.0, -0.505), (-0.3, 0.0), (-0.3, 1.2), (-0.3, -1.2)),
    "two people at the same place": ((0.6, 0.2), (0.6, 0.2), (-1.0, 1.5)),
    "twelve people": tuple(
        (float(3 * math.sqrt(u) * math.cos(t)), float(3 * math.sqrt(u) * math.sin(t)))
        for u, t in np.random.default_rng(7).uniform([0.0, 0.0], [1.0, 2 * math.pi], (12, 2))
    ),
}


@pytest.mark.parametrize("name", sorted(SCENES))
@pytest.mark.parametrize("alpha", [0.0, 1.0, 2.0])
def test_agrees_with_dense_grid(name: str, alpha: float) -> None:
    p = problem(SCENES[name], alpha=alpha)
    s = choose_landing_spot(p)
    grid = dense_grid_optimum(p, step=FINE_STEP_M)
    assert grid is not None
    assert_safe(p, s)
    # Every grid point is safe, so the optimum is at least the grid's best; and at most 0.1 % above it.
    assert s.objective >= grid[0] * (1.0 - 1e-12)
    assert s.objective <= grid[0] * 1.001


def test_pocket_optimum_is_a_corner_between_danger_zones() -> None:
    p = problem(SCENES["rim blocked, pocket inside"])
    s = choose_landing_spot(p)
    assert s.reason == "optimum inside the search disc where danger zones meet"
    assert s.spot is not None and math.hypot(*s.spot) < 0.99
    assert s.min_person_distance == pytest.approx(0.5, abs=1e-6)


def test_narrow_gap_on_the_rim_is_found() -> None:
    # The gap between the two people in the north is about 1 cm of rim wide; its middle is the optimum.
    p = problem(SCENES["narrow gap on the rim"], alpha=2.0)
    s = choose_landing_spot(p)
    assert_safe(p, s)
    assert s.spot == pytest.approx((1.0, 0.0), abs=1e-6)
    assert s.reason == "optimum on the search rim"


def test_one_person_spot_is_diametrically_opposite() -> None:
    p = problem(((10.5, -4.7),), centre=(10.0, -5.0))
    s = choose_landing_spot(p)
    assert_safe(p, s)
    unit = np.array([-0.5, -0.3]) / math.hypot(0.5, 0.3)
    assert s.spot == pytest.approx((10.0 + unit[0], -5.0 + unit[1]), abs=1e-6)
    assert s.objective == pytest.approx((1.0 + math.hypot(0.5, 0.3)) / math.hypot(0.5, 0.3), rel=1e-9)
    assert s.reason == "optimum on the search rim"
    assert 1 <= s.starts <= 16


@pytest.mark.parametrize("alpha", [0.0, 1.0, 1.5, 2.0])
def test_safeland_alpha_spot_matches_fine_rim_scan(alpha: float) -> None:
    p = problem(SCENES["two people"], alpha=alpha)
    s = choose_landing_spot(p)
    assert s.spot == pytest.approx(rim_reference(p), abs=1e-4)


def test_safeland_larger_alpha_moves_away_from_person_nearest_the_pad() -> None:
    near = SCENES["two people"][0]
    distances = []
    for alpha in (0.0, 1.0, 1.5, 2.0):
        s = choose_landing_spot(problem(SCENES["two people"], alpha=alpha))
        assert s.spot is not None
        distances.append(math.dist(s.spot, near))
    assert distances == pytest.approx([1.6906, 1.8338, 1.8698, 1.8874], abs=1e-4)
    assert all(a < b for a, b in zip(distances, distances[1:]))


def test_multi_start_beats_the_paper_single_start_local_optimum() -> None:
    p = problem(SCENES["four people"])
    ours, paper = choose_landing_spot(p), paper_single_start(p)
    assert_safe(p, ours)
    assert_safe(p, paper)
    assert paper.starts == 1
    assert paper.objective is not None and ours.objective is not None
    assert paper.objective < 0.95 * ours.objective


def test_paper_single_start_finds_the_one_person_optimum() -> None:
    p = problem(((0.5, 0.0),))
    s = paper_single_start(p)
    assert_safe(p, s)
    assert s.spot == pytest.approx((-1.0, 0.0), abs=1e-4)


def test_infeasible_when_one_danger_zone_covers_the_disc() -> None:
    p = problem(((0.0, 0.0),), r_danger=1.5)
    s = choose_landing_spot(p)
    assert s == LandingSolution(
        False, None, None, None, "infeasible: every point of the search disc lies within r_danger of a person", 0
    )
    assert dense_grid_optimum(p) is None
    assert paper_single_start(p).feasible is False


def test_infeasible_when_several_danger_zones_cover_the_disc() -> None:
    ring = tuple((0.8 * math.cos(k * math.pi / 3), 0.8 * math.sin(k * math.pi / 3)) for k in range(6))
    p = problem(((0.0, 0.0),) + ring, r_danger=0.55)
    assert dense_grid_optimum(p, step=FINE_STEP_M) is None
    s = choose_landing_spot(p)
    assert not s.feasible and s.spot is None and s.reason.startswith("infeasible: ")


@pytest.mark.parametrize(("alpha", "d_floor", "weight"), [(2.0, 0.1, 100.0), (1.0, 0.5, 2.0), (0.0, 0.1, 1.0)])
def test_person_at_pad_centre_gives_finite_result(alpha: float, d_floor: float, weight: float) -> None:
    p = problem(((0.0, 0.0),), alpha=alpha)
    s = choose_landing_spot(p, d_floor=d_floor)
    assert s.feasible and s.spot is not None
    assert math.hypot(*s.spot) == pytest.approx(1.0, abs=1e-9)
    assert s.objective == pytest.approx(weight, rel=1e-9)
    assert objective(p, (0.0, 0.0), d_floor=d_floor) == 0.0


def test_no_person_in_scan_zone_returns_centre() -> None:
    p = problem(((5.0, 0.0), (0.0, -3.01)), centre=(2.0, 1.0))
    expected = LandingSolution(True, (2.0, 1.0), 0.0, math.hypot(3.0, 1.0), "no person in scan zone", 0)
    assert choose_landing_spot(p) == expected
    empty = choose_landing_spot(problem(()))
    assert empty == LandingSolution(True, (0.0, 0.0), 0.0, None, "no person in scan zone", 0)


def test_no_person_in_scan_zone_but_centre_unsafe_goes_to_nearest_safe_point() -> None:
    p = problem(((3.2, 0.0),), r_danger=3.5)
    s = choose_landing_spot(p)
    assert s.feasible and s.spot == pytest.approx((-0.3, 0.0), abs=1e-12)
    assert s.objective == 0.0 and s.reason.startswith("no person in scan zone; centre in a danger zone")


def test_person_outside_scan_zone_constrains_but_does_not_weigh() -> None:
    p = problem(((0.0, -0.5), (0.0, 1.3)), r_scan=1.2)
    s = choose_landing_spot(p)
    assert_safe(p, s)
    assert s.objective == pytest.approx(math.dist(s.spot, (0.0, -0.5)) / 0.5, rel=1e-12)
    assert math.dist(s.spot, (0.0, 1.3)) == pytest.approx(0.5, abs=1e-6)  # pushed to its danger circle
    grid = dense_grid_optimum(p, step=FINE_STEP_M)
    assert grid is not None and grid[0] <= s.objective <= grid[0] * 1.001


def test_objective_by_hand() -> None:
    p = problem(((3.0, 0.0), (0.0, 1.0), (3.5, 0.0)))
    assert objective(p, (0.0, -1.0)) == pytest.approx(math.sqrt(10.0) / 3.0 + 2.0, rel=1e-15)
    assert objective(problem(((3.0, 0.0), (0.0, 1.0)), alpha=0.0), (0.0, -1.0)) == pytest.approx(math.sqrt(10.0) + 2.0)


def test_dense_grid_by_hand() -> None:
    grid = dense_grid_optimum(problem(((0.0, 0.5),)), step=0.25)
    assert grid == (pytest.approx(3.0), (0.0, -1.0))


def test_problem_normalises_inputs_to_float_tuples() -> None:
    p = LandingProblem(np.array([[1, 2]]), [0, 0], 1, 0, 3, 1)
    assert p.persons == ((1.0, 2.0),) and p.centre == (0.0, 0.0)
    assert all(type(v) is float for v in (*p.persons[0], *p.centre, p.r_search, p.alpha))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"persons": ((float("nan"), 0.0),)}, "persons\\[0\\] must be finite"),
        ({"persons": ((1.0, 2.0, 3.0),)}, "must have 2 coordinates"),
        ({"persons": (("a", 1.0),)}, "must be a number"),
        ({"persons": 5}, "sequence of"),
        ({"centre": (0.0, float("inf"))}, "centre must be finite"),
        ({"r_danger": -0.1}, "r_danger must be >= 0"),
        ({"r_search": -1.0}, "r_search must be >= 0"),
        ({"r_scan": float("nan")}, "r_scan must be finite"),
        ({"alpha": -1.0}, "alpha must be >= 0"),
        ({"r_search": 4.0}, "must not exceed r_scan"),
    ],
)
def test_invalid_problem_is_rejected(kwargs: dict[str, object], message: str) -> None:
    args: dict[str, object] = {
        "persons": ((1.0, 0.0),),
        "centre": (0.0, 0.0),
        "r_search": 1.0,
        "r_danger": 0.5,
        "r_scan": 3.0,
        "alpha": 1.0,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        LandingProblem(**args)  # type: ignore[arg-type]


def test_invalid_solver_arguments_are_rejected() -> None:
    p = problem(((1.0, 0.0),))
    with pytest.raises(ValueError, match="starts must be an integer >= 1"):
        choose_landing_spot(p, starts=0)
    with pytest.raises(ValueError, match="d_floor must be > 0"):
        choose_landing_spot(p, d_floor=0.0)
    with pytest.raises(ValueError, match="step must be > 0"):
        dense_grid_optimum(p, step=0.0)
    with pytest.raises(ValueError, match="spot must be finite"):
        objective(p, (float("nan"), 0.0))


def test_zero_search_radius_keeps_the_centre() -> None:
    s = choose_landing_spot(problem(((2.0, 0.0),), r_search=0.0))
    assert s.feasible and s.spot == (0.0, 0.0) and s.objective == pytest.approx(1.0)
    assert not choose_landing_spot(problem(((0.2, 0.0),), r_search=0.0)).feasible
