"""Benchmark of the emergency landing optimizer: speed and optimality on random scenes.

Scenes: for each person count (1, 5, 10, 20), ``scenes`` random scenes with the persons drawn
independently and uniformly over the area of the scan disc (radius ``r_s * sqrt(U)``, angle uniform in
``[0, 2 pi)``) around a pad at the origin; ``r_s = 3 m``, ``r_l = 1 m``, ``r_d = 0.5 m``, ``alpha = 1``.
Each count has its own generator seeded with ``(seed, count)``, so counts are reproducible apart.

Per solver (multi-start :func:`choose_landing_spot` and the paper's :func:`paper_single_start`):
wall time per call (``time.perf_counter``, after one warm-up call) and optimality = objective of the
returned spot / best safe point of a 0.01 m grid, over the scenes where the grid has a safe point. A
result that is infeasible there, or breaks a constraint by more than ``FEASIBILITY_TOL_M``, scores 0.
Scenes without a safe grid point are counted as ``infeasible``; ``feasible_claims_there`` counts how
many of them the solver still called feasible (its spot then was checked against the constraints).
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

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

PERSON_COUNTS = (1, 5, 10, 20)
R_SCAN_M = 3.0
R_SEARCH_M = 1.0
R_DANGER_M = 0.5
ALPHA = 1.0
GRID_STEP_M = 0.01
FULL_SCENES = 1000
QUICK_SCENES = 50

Solver = Callable[[LandingProblem], LandingSolution]


def random_scene(rng: np.random.Generator, count: int) -> LandingProblem:
    """``count`` persons uniform over the scan disc around a pad at the origin."""
    radius = R_SCAN_M * np.sqrt(rng.uniform(size=count))
    angle = rng.uniform(0.0, 2.0 * math.pi, size=count)
    persons = tuple(zip((radius * np.cos(angle)).tolist(), (radius * np.sin(angle)).tolist()))
    return LandingProblem(persons, (0.0, 0.0), R_SEARCH_M, R_DANGER_M, R_SCAN_M, ALPHA)


def _score(problem: LandingProblem, solution: LandingSolution, grid_best: float) -> float:
    if not solution.feasible or solution.spot is None:
        return 0.0
    if constraint_violation(problem, solution.spot) > FEASIBILITY_TOL_M:
        return 0.0
    value = objective(problem, solution.spot)
    if grid_best <= 0.0:
        return 1.0 if value >= grid_best else 0.0
    return value / grid_best


def _summary(
    times_s: list[float], scores: list[float], infeasible: int, claims: int, starts: list[int]
) -> dict[str, Any]:
    times_ms = np.asarray(times_s) * 1e3
    optimality = np.asarray(scores) if scores else np.asarray([math.nan])
    return {
        "p50_ms": float(np.percentile(times_ms, 50)),
        "p99_ms": float(np.percentile(times_ms, 99)),
        "max_ms": float(np.max(times_ms)),
        "mean_ms": float(np.mean(times_ms)),
        "optimality_min": float(np.min(optimality)),
        "optimality_p1": float(np.percentile(optimality, 1)),
        "optimality_mean": float(np.mean(optimality)),
        "below_0999": int(np.sum(optimality < 0.999)),
        "scenes": len(times_s),
        "infeasible": infeasible,
        "feasible_claims_there": claims,
        "starts_mean": float(np.mean(starts)),
    }


def _measure(count: int, scenes: int, seed: int) -> tuple[dict[str, Any], dict[str, Any]]:
    rng = np.random.default_rng([seed, count])
    solvers: dict[str, Solver] = {"multi": choose_landing_spot, "paper": paper_single_start}
    times: dict[str, list[float]] = {name: [] for name in solvers}
    scores: dict[str, list[float]] = {name: [] for name in solvers}
    starts: dict[str, list[int]] = {name: [] for name in solvers}
    claims = dict.fromkeys(solvers, 0)
    infeasible = 0
    warm = random_scene(np.random.default_rng([seed, count, 1]), count)
    for solve in solvers.values():
        solve(warm)
    for _ in range(scenes):
        problem = random_scene(rng, count)
        results: dict[str, LandingSolution] = {}
        for name, solve in solvers.items():
            began = time.perf_counter()
            results[name] = solve(problem)
            times[name].append(time.perf_counter() - began)
            starts[name].append(results[name].starts)
        grid = dense_grid_optimum(problem, step=GRID_STEP_M)
        if grid is None:
            infeasible += 1
            for name, result in results.items():
                if result.feasible and result.spot is not None:
                    claims[name] += 1
                    if constraint_violation(problem, result.spot) > FEASIBILITY_TOL_M:
                        scores[name].append(0.0)  # claims a spot that breaks a constraint
            continue
        for name, result in results.items():
            scores[name].append(_score(problem, result, grid[0]))
    multi, paper = (_summary(times[n], scores[n], infeasible, claims[n], starts[n]) for n in solvers)
    return multi, paper


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Time and score both solvers; ``args.quick`` uses 50 scenes per count instead of 1000."""
    scenes = QUICK_SCENES if getattr(args, "quick", False) else FULL_SCENES
    seed = int(getattr(args, "seed", 0))
    multi: dict[str, Any] = {}
    paper: dict[str, Any] = {}
    began = time.perf_counter()
    for count in PERSON_COUNTS:
        multi[str(count)], paper[str(count)] = _measure(count, scenes, seed)
    return {
        "n_people": multi,
        "paper_single_start": paper,
        "scenes_per_count": scenes,
        "seed": seed,
        "grid_step_m": GRID_STEP_M,
        "scene": {"r_scan_m": R_SCAN_M, "r_search_m": R_SEARCH_M, "r_danger_m": R_DANGER_M, "alpha": ALPHA},
        "wall_s": time.perf_counter() - began,
    }


def main() -> None:
    import json

    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n", 1)[0] or None)
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_SCENES} scenes per count")
    parser.add_argument("--seed", type=int, default=0)
    print(json.dumps(run(parser.parse_args()), indent=2, sort_keys=True))


if __name__ == "__main__":
    main()
