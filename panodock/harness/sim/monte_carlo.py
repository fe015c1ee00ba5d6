"""``panodock sim --monte-carlo N``: N randomized runs on simulated time, judged by the independent
safety judge (:mod:`panodock.harness.sim.judge`).

Each run draws a scenario from its own seed (``--world easy``: the original distribution, the same
scenarios for the same seeds as always; ``--world realistic``: estimate drift, wind, occlusion,
per-person bias, id churn, persistent phantoms, runners, people at the spot, crowds) and flies it
with the lockstep loop; runs are spread over processes. The paper's algorithm as written
(message-count timeout, no watching after the spot is chosen, no stale-feed rule) goes through the
same harness with the same scenarios, for comparison.

Held-out seeds: ``--seeds dev`` (the default) uses base seeds ``0 <= S < EVAL_BASE``, for
development and fixing; ``--seeds eval`` uses base seed ``EVAL_BASE + S``, a range that is only
for the final evaluation of a change and never used while fixing (report both, fix on dev only).
The run seed of run ``i`` is ``(base * 1_000_003 + i) & 0x7FFFFFFF``.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import random
import time
from collections import Counter
from dataclasses import replace
from typing import Any

from panodock.harness.sim.judge import LIVENESS_RULES, is_safety, rule_of

ALGORITHMS = ("ours", "paper")
SEED_SETS = ("dev", "eval")
EVAL_BASE = 1_000_000


def _factory(algorithm: str):
    if algorithm == "ours":
        from air.mission import Mission

        return Mission
    from air.paper_mission import PaperMission

    return PaperMission


def base_seed(seed: int, seeds: str = "dev") -> int:
    """The base seed of a development or evaluation seed number."""
    if seeds not in SEED_SETS:
        raise ValueError(f"--seeds must be one of {', '.join(SEED_SETS)}")
    if not 0 <= seed < EVAL_BASE:
        raise ValueError(f"--seed must be in 0..{EVAL_BASE - 1} (eval seeds are chosen with --seeds eval)")
    return seed if seeds == "dev" else EVAL_BASE + seed


def upper95(failures: int, runs: int) -> float:
    """One-sided exact (Clopper-Pearson) 95 % upper bound on a failure rate; 1 - 0.05^(1/n) (about
    3/n, the rule of three) with no failure."""
    if runs <= 0:
        return 1.0
    if failures >= runs:
        return 1.0
    if failures == 0:
        return 1.0 - 0.05 ** (1.0 / runs)

    def cdf(p: float) -> float:
        lp, lq = math.log(p), math.log1p(-p)
        return sum(math.exp(math.lgamma(runs + 1) - math.lgamma(k + 1) - math.lgamma(runs - k + 1) + k * lp
                            + (runs - k) * lq) for k in range(failures + 1))

    lo, hi = failures / runs, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cdf(mid) > 0.05 else (lo, mid)
    return hi


Job = tuple[int, int, str, str, bool]  # base seed, run index, algorithm, world, pad fix on


def _run_one(job: Job) -> dict[str, Any]:
    from panodock.harness.sim.lockstep_loop import run_lockstep
    from panodock.harness.sim.random_scenarios import WORLDS

    seed, index, algorithm, world, pad_fix = job
    run_seed = (seed * 1_000_003 + index) & 0x7FFFFFFF
    scenario = WORLDS[world](random.Random(run_seed), index)
    if not pad_fix:
        scenario = replace(scenario, params={**scenario.params, "PDA_FIX_EN": 0})
    started = time.perf_counter()
    try:
        result = run_lockstep(scenario, seed=run_seed, mission_factory=_factory(algorithm))
    except Exception as exc:  # a crash is a finding, never a lost run
        return {"index": index, "outcome": "crashed", "violations": [f"crash: {type(exc).__name__}: {exc}"],
                "sim_s": 0.0, "wall_s": time.perf_counter() - started, "states": []}
    return {"index": index, "outcome": result.outcome, "violations": result.violations,
            "advisories": result.advisories, "sim_s": result.sim_s,
            "wall_s": time.perf_counter() - started, "states": result.states,
            "touchdown_error_m": result.truth_touchdown_error_m,
            "touchdown_estimate_error_m": result.touchdown_estimate_error_m}


def violation_kind(text: str) -> str:
    return rule_of(text)


def error_stats(values: list[float]) -> dict[str, Any]:
    """p50, p95 and max of touchdown errors (m), and how many there were."""
    if not values:
        return {"p50": None, "p95": None, "max": None, "n": 0}
    ordered = sorted(values)

    def pct(q: float) -> float:
        k = (len(ordered) - 1) * q
        lo, hi = math.floor(k), math.ceil(k)
        return ordered[lo] + (ordered[hi] - ordered[lo]) * (k - lo)

    return {"p50": round(pct(0.5), 3), "p95": round(pct(0.95), 3), "max": round(ordered[-1], 3), "n": len(ordered)}


def _summary(rows: list[dict[str, Any]], wall_s: float) -> dict[str, Any]:
    outcomes = Counter(r["outcome"] for r in rows)
    rules = [{rule_of(v) for v in r["violations"]} for r in rows]
    unsafe = [r for r, keys in zip(rows, rules) if any(is_safety(k) for k in keys)]
    slow = [r for r, keys in zip(rows, rules) if any(k in LIVENESS_RULES for k in keys)]
    by_rule = Counter(k for keys in rules for k in keys)
    flight = [{rule_of(v) for v in r["violations"] if "[take-off]" not in v and is_safety(rule_of(v))} for r in rows]
    sim_s = sum(r["sim_s"] for r in rows)
    return {
        "runs": len(rows),
        "safety_violations": len(unsafe),
        "safety_rate_upper95": round(upper95(len(unsafe), len(rows)), 5),
        "liveness_failures": len(slow),
        "landed": outcomes.get("landed", 0),
        "holding": outcomes.get("holding", 0),
        "pilot": outcomes.get("pilot", 0),
        "by_rule": dict(sorted(by_rule.items())),
        "safety_violations_after_takeoff": sum(bool(keys) for keys in flight),
        "by_rule_after_takeoff": dict(sorted(Counter(k for keys in flight for k in keys).items())),
        "runs_by_rule": {k: [r["index"] for r, keys in zip(rows, rules) if k in keys][:10] for k in sorted(by_rule)},
        "safety_runs": [r["index"] for r in unsafe],
        # runs whose every safety breach came after PX4 (a failsafe) or a pilot took the vehicle over
        "safety_violations_after_handover": sum(all("after the hand-over" in v for v in r["violations"]
                                                    if is_safety(rule_of(v))) for r in unsafe),
        # landings the air unit flew to their end (not PX4's failsafe's nor a pilot's)
        "touchdown_error_true_m": error_stats([r["touchdown_error_m"] for r in rows if r["outcome"] == "landed"
                                               and r.get("touchdown_error_m") is not None]),
        "touchdown_estimate_error_m": error_stats([r["touchdown_estimate_error_m"] for r in rows
                                                   if r["outcome"] == "landed"
                                                   and r.get("touchdown_estimate_error_m") is not None]),
        "advisories_by_rule": dict(sorted(Counter(rule_of(a) for r in rows for a in r.get("advisories", ())).items())),
        "wall_s": round(wall_s, 2),
        "violations": sum(bool(r["violations"]) for r in rows),
        "aborted": outcomes.get("aborted", 0),
        "crashed": outcomes.get("crashed", 0),
        "sim_s": round(sim_s, 1),
        "realtime_factor": round(sim_s / wall_s, 1) if wall_s > 0 else None,
        "violation_kinds": dict(sorted(by_rule.items())),
        "violation_examples": [{"run": r["index"], "violations": r["violations"][:3], "states": r["states"]}
                               for r in unsafe[:5]],
    }


def _rows(jobs: list[Job], workers: int, progress: bool, label: str) -> list[dict[str, Any]]:
    if workers == 1:
        return [_run_one(j) for j in jobs]
    rows = []
    with multiprocessing.get_context("fork").Pool(workers) as pool:
        for k, row in enumerate(pool.imap_unordered(_run_one, jobs, chunksize=16), 1):
            rows.append(row)
            if progress and k % max(1, len(jobs) // 20) == 0:
                print(f"  {label}: {k}/{len(jobs)} runs", flush=True)
    return rows


def run_monte_carlo(n: int, *, seed: int = 0, algorithm: str = "both", workers: int = 0,
                    progress: bool = False, world: str = "easy", seeds: str = "dev",
                    without_pad_fix: int | None = None) -> dict[str, Any]:
    """``without_pad_fix``: how many of the same runs to fly again with the pad fix off (PDA_FIX_EN 0),
    reported under that key (default: all ``n``; 0: none)."""
    from panodock.harness.sim.random_scenarios import WORLDS

    if n < 1:
        raise ValueError("--monte-carlo needs N >= 1")
    if world not in WORLDS:
        raise ValueError(f"--world must be one of {', '.join(WORLDS)}")
    base = base_seed(seed, seeds)
    algorithms = ALGORITHMS if algorithm == "both" else (algorithm,)
    workers = workers or os.cpu_count() or 1
    report: dict[str, Any] = {"seed": seed, "seeds": seeds, "base_seed": base, "world": world, "workers": workers}
    for algo in algorithms:
        started = time.perf_counter()
        # the paper's algorithm as written has no pad fix (its experiments had motion capture)
        rows = _rows([(base, i, algo, world, algo == "ours") for i in range(n)], workers, progress, algo)
        summary = _summary(sorted(rows, key=lambda r: r["index"]), time.perf_counter() - started)
        if algo == "ours":
            report.update(summary)
            m = n if without_pad_fix is None else max(0, min(n, without_pad_fix))
            if m:
                started = time.perf_counter()
                rows = _rows([(base, i, algo, world, False) for i in range(m)], workers, progress, "without pad fix")
                report["without_pad_fix"] = _summary(sorted(rows, key=lambda r: r["index"]),
                                                     time.perf_counter() - started)
        else:
            report["paper"] = summary
            report["paper_algorithm"] = summary  # the old key
    return report
