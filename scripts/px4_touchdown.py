"""True touchdown error on fresh real PX4 SITLs (two at a time), with the pad fix and its
pad-relative velocity loop, with the fix but PX4 holding the corrected position (PDA_FIX_XY_P 0),
and without the fix (PDA_FIX_EN 0): per variant the errors of every flight (SIH's truth: the first
true ground contact against the spot the descent aimed at) and their p50 / p95 / max.

    PYTHONPATH=. python scripts/px4_touchdown.py --scenarios clear,person_stays --seeds 1,2,3 [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from panodock.harness.sim.closed_loop import RunOptions
from panodock.harness.sim.monte_carlo import error_stats
from panodock.harness.sim.real_px4 import FlightPool, run_before_batch_work
from panodock.harness.sim.scenario import BUILTIN_DIR

VARIANTS = {"fix_velocity_loop": {}, "fix_px4_hold": {"PDA_FIX_XY_P": 0.0}, "without_pad_fix": {"PDA_FIX_EN": 0}}


def variant_file(folder: Path, name: str, variant: str) -> str:
    """A copy of built-in scenario ``name`` with the variant's parameters."""
    body = json.loads((BUILTIN_DIR / f"{name}.json").read_text())
    body["params"] = body.get("params", {}) | VARIANTS[variant]
    path = folder / f"{name}__{variant}.json"
    path.write_text(json.dumps(body))
    return str(path)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenarios", default="clear,person_stays")
    parser.add_argument("--seeds", default="1,2,3")
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--instances", default="15,16", help="PX4 SITL instances to fly on (11..19)")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    names, seeds = args.scenarios.split(","), [int(s) for s in args.seeds.split(",")]
    variants = args.variants.split(",")
    run_before_batch_work()
    t0 = time.monotonic()
    flights: dict[str, list[dict]] = {v: [] for v in variants}
    with tempfile.TemporaryDirectory() as folder:
        pool = FlightPool(tuple(int(i) for i in args.instances.split(",")))
        futures = [(v, name, seed, pool.submit(variant_file(Path(folder), name, v), RunOptions(seed=seed)))
                   for seed in seeds for name in names for v in variants]
        for v, name, seed, future in futures:
            body = future.result().to_json()
            flight = {"scenario": name, "seed": seed, "outcome": body["outcome"],
                      "error_m": body["truth_touchdown_error_m"], "violations": len(body["violations"])}
            flights[v].append(flight)
            print(v, json.dumps(flight), flush=True)
        pool.close()
    report = {"variants": {v: {"flights": f, "touchdown_error_true_m": error_stats(
        [x["error_m"] for x in f if x["error_m"] is not None])} for v, f in flights.items()},
        "elapsed_s": round(time.monotonic() - t0, 1)}
    for v in variants:
        print(v, json.dumps(report["variants"][v]["touchdown_error_true_m"]))
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
