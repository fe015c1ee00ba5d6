"""``panodock sim --monte-carlo N``: N randomized runs on simulated time, judged by the safety rules.

Each run draws a scenario (people, paths, timing, battery, perception errors, pad faults, pilots)
from its own seed and flies it with the lockstep loop; runs are spread over processes. The paper's
algorithm as written (message-count timeout, no watching after the spot is chosen, no stale-feed
rule) goes through the same harness with the same scenarios, for comparison.
"""

from __future__ import annotations

import multiprocessing
import os
import random
import time
from collections import Counter
from typing import Any

ALGORITHMS = ("ours", "paper")


def _factory(algorithm: str):
    if algorithm == "ours":
        from air.mission import Mission

        return Mission
    from air.paper_mission import PaperMission

    return PaperMission


def _run_one(job: tuple[int, int, str]) -> dict[str, Any]:
    from panodock.harness.sim.lockstep_loop import run_lockstep
    from panodock.harness.sim.random_scenarios import random_scenario

    seed, index, algorithm = job
    run_seed = (seed * 1_000_003 + index) & 0x7FFFFFFF
    scenario = random_scenario(random.Random(run_seed), index)
    started = time.perf_counter()
    try:
        result = run_lockstep(scenario, seed=run_seed, mission_factory=_factory(algorithm))
    except Exception as exc:  # a crash is a finding, never a lost run
        return {"index": index, "outcome": "crashed", "violations": [f"crash: {type(exc).__name__}: {exc}"],
                "sim_s": 0.0, "wall_s": time.perf_counter() - started, "states": []}
    return {"index": index, "outcome": result.outcome, "violations": result.violations, "sim_s": result.sim_s,
            "wall_s": time.perf_counter() - started, "states": result.states}


VIOLATION_KINDS = (("crash", "crash"), ("touchdown", "touchdown_near_person"),
                   ("inside r_s", "descent_in_scan_zone"), ("unknown feed", "descent_on_unknown_feed"),
                   ("without a decision", "no_decision"), ("aborted", "aborted"))


def violation_kind(text: str) -> str:
    return next((kind for key, kind in VIOLATION_KINDS if key in text), "other")


def _summary(rows: list[dict[str, Any]], wall_s: float) -> dict[str, Any]:
    outcomes = Counter(r["outcome"] for r in rows)
    bad = [r for r in rows if r["violations"]]
    kinds = Counter(violation_kind(v) for r in bad for v in r["violations"])
    sim_s = sum(r["sim_s"] for r in rows)
    return {
        "runs": len(rows),
        "violations": len(bad),
        "landed": outcomes.get("landed", 0),
        "holding": outcomes.get("holding", 0),
        "pilot": outcomes.get("pilot", 0),
        "aborted": outcomes.get("aborted", 0),
        "crashed": outcomes.get("crashed", 0),
        "wall_s": round(wall_s, 2),
        "sim_s": round(sim_s, 1),
        "realtime_factor": round(sim_s / wall_s, 1) if wall_s > 0 else None,
        "violation_kinds": dict(kinds),
        "violation_examples": [{"run": r["index"], "violations": r["violations"][:2], "states": r["states"]}
                               for r in bad[:5]],
    }


def run_monte_carlo(n: int, *, seed: int = 0, algorithm: str = "both", workers: int = 0,
                    progress: bool = False) -> dict[str, Any]:
    if n < 1:
        raise ValueError("--monte-carlo needs N >= 1")
    algorithms = ALGORITHMS if algorithm == "both" else (algorithm,)
    workers = workers or os.cpu_count() or 1
    report: dict[str, Any] = {"seed": seed, "workers": workers}
    for algo in algorithms:
        jobs = [(seed, i, algo) for i in range(n)]
        started = time.perf_counter()
        if workers == 1:
            rows = [_run_one(j) for j in jobs]
        else:
            with multiprocessing.get_context("fork").Pool(workers) as pool:
                rows = []
                for k, row in enumerate(pool.imap_unordered(_run_one, jobs, chunksize=16), 1):
                    rows.append(row)
                    if progress and k % max(1, n // 20) == 0:
                        print(f"  {algo}: {k}/{n} runs", flush=True)
        summary = _summary(sorted(rows, key=lambda r: r["index"]), time.perf_counter() - started)
        if algo == "ours":
            report.update(summary)
        else:
            report["paper_algorithm"] = summary
    return report
