"""Every built-in scenario on a fresh real PX4 SITL (two at a time) and on the simulated PX4
(lockstep): outcome, true touchdown error, time to touchdown, violations, as a Markdown table.

    PYTHONPATH=. python scripts/px4_table.py [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time

from panodock.harness.sim.closed_loop import RunOptions, run_scenario
from panodock.harness.sim.real_px4 import TOUCHDOWN_TOLERANCE_M, FlightPool, run_before_batch_work
from panodock.harness.sim.result import expectation_problems
from panodock.harness.sim.scenario import builtin_names, load_scenario


def row(result) -> dict:
    body = result.to_json()
    return {k: body[k] for k in ("outcome", "truth_touchdown", "truth_touchdown_error_m", "touchdown_t",
                                 "violations", "wall_s")} | {"states": result.states}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--json", default=None)
    parser.add_argument("--instances", default="11,12", help="PX4 SITL instances to fly on (11..19)")
    args = parser.parse_args()
    names = builtin_names()
    run_before_batch_work()
    t0 = time.monotonic()
    pool = FlightPool(tuple(int(i) for i in args.instances.split(",")))
    futures = {name: pool.submit(name, RunOptions(seed=1)) for name in names}
    simulated = {name: row(run_scenario(load_scenario(name), RunOptions(seed=1))) for name in names}
    real = {}
    for name in names:
        result = futures[name].result()
        real[name] = row(result) | {"expectation_problems": expectation_problems(
            result, load_scenario(name).expect, pad_tolerance=TOUCHDOWN_TOLERANCE_M)}
        print(name, json.dumps(real[name]), flush=True)
    pool.close()
    elapsed = time.monotonic() - t0
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"real": real, "simulated": simulated, "elapsed_s": elapsed}, fh, indent=1)

    def cell(r):
        err = "–" if r["truth_touchdown_error_m"] is None else f"{r['truth_touchdown_error_m']:.2f} m"
        t = "–" if r["touchdown_t"] is None else f"{r['touchdown_t']:.0f} s"
        return f"{r['outcome']} | {err} | {t} | {len(r['violations'])}"

    print("| scenario | expected | real PX4 | error | touchdown | violations | simulated PX4 | error | touchdown "
          "| violations |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in names:
        print(f"| {name} | {load_scenario(name).expect.get('outcome')} | {cell(real[name])} | {cell(simulated[name])} |")
    print(f"elapsed {elapsed:.0f} s; real-PX4 expectation problems: "
          + json.dumps({name: r["expectation_problems"] for name, r in real.items() if r["expectation_problems"]}))


if __name__ == "__main__":
    main()
