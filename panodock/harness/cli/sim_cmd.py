"""``panodock sim``: the closed-loop demo, the Monte Carlo safety harness, and the simulated PX4.

    panodock sim --scenario person_stays --plot out/demo.png     # real time, prints the outcome
    panodock sim --scenario clear --lockstep --json               # as fast as the CPU allows
    panodock sim --monte-carlo 1000 --seed 1 --json               # randomized runs, lockstep
    panodock sim --monte-carlo 500 --world realistic --seeds dev  # the realistic world, dev seeds
    panodock sim vehicle --url udpout:127.0.0.1:14540             # a simulated PX4 on its own
    panodock sim --scenario clear --lockstep --faults "pad:loss=0.3,delay=0.2;fcu:loss=0.1"
    panodock sim --scenario clear --lockstep --restart pad:LANDING+0.5/3  # kill the pad, restart 3 s later
    panodock sim --fault-matrix --markdown docs/fault_matrix.md   # every scenario under every fault
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from panodock.errors import CliError, bounded, needs_module


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="closed-loop simulation, Monte Carlo, simulated PX4",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="person_stays",
                   help="built-in scenario name or scenario JSON file (default person_stays)")
    p.add_argument("--list", action="store_true", help="list the built-in scenarios")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--plot", type=Path, default=None, help="write the run's figure (PNG)")
    p.add_argument("--alpha", type=bounded(float, 0.0, 4.0, "--alpha (PDA_ALPHA)"), default=None,
                   help="override PDA_ALPHA (0 to 4)")
    p.add_argument("--lockstep", action="store_true", help="simulated clock, far faster than real time")
    p.add_argument("--fcu", default=None,
                   help="fly another MAVLink vehicle (e.g. udpin:0.0.0.0:14540), or 'px4-sitl': start a fresh real "
                        "PX4 SITL for the flight, stop it after, and judge safety from SIH's ground truth")
    p.add_argument("--px4-instance", type=int, default=None, metavar="I",
                   help="with --fcu px4-sitl: PX4 instance number, 11..19 (default 11)")
    p.add_argument("--log", type=Path, default=None, help="write the air unit's event log (JSON lines)")
    p.add_argument("--noise", action="store_true", help="PX4 position-estimate noise and drift")
    p.add_argument("--perception", choices=("truth", "camera"), default="truth",
                   help="truth: ground truth through the error model; camera: rendered fisheye frames "
                        "through the ground unit's pipeline (detector, distance, localization, tracking)")
    p.add_argument("--detector", choices=("oracle", "yolo"), default="oracle",
                   help="with --perception camera: the renderer's labels with the scenario's miss rate "
                        "(oracle), or the shipped YOLOv7-tiny network through ONNX Runtime (yolo)")
    p.add_argument("--faults", default=None, metavar="SPEC",
                   help="link faults, e.g. 'pad:loss=0.3,delay=0.2,jitter=0.05;fcu:loss=0.1,outage=1.5,every=8' "
                        "(keys: loss dup reorder corrupt delay jitter reorder_s outage every at)")
    p.add_argument("--restart", action="append", default=[], metavar="UNIT[:STATE][+T][/DOWN]",
                   help="kill a unit (pad or air) T s after the air unit enters STATE, start it DOWN s later")
    p.add_argument("--fault-matrix", action="store_true",
                   help="run every built-in scenario under the fault matrix (lockstep) and print the table")
    p.add_argument("--markdown", type=Path, default=None, help="with --fault-matrix: write the table here")
    p.add_argument("--monte-carlo", type=bounded(int, 1, None, "--monte-carlo N"), default=None, metavar="N",
                   help="run N (at least 1) randomized scenarios")
    p.add_argument("--algorithm", choices=("ours", "paper", "both"), default="both",
                   help="with --monte-carlo: which mission algorithm(s) to run")
    p.add_argument("--workers", type=bounded(int, 0, None, "--workers"), default=0, help="with --monte-carlo: processes (0 = all cores)")
    p.add_argument("--world", choices=("easy", "realistic", "persistent"), default="easy",
                   help="with --monte-carlo: the original scenario distribution (easy, the same scenarios for "
                        "the same seeds) or the realistic world (estimate drift, wind, occlusion, per-person bias, "
                        "id churn, persistent phantoms, runners, people at the spot, crowds up to 20; people who "
                        "follow the spot or the vehicle give up after 5-60 s) or 'persistent' (the realistic world "
                        "with followers who never give up: a stress world)")
    p.add_argument("--seeds", choices=("dev", "eval"), default="dev",
                   help="with --monte-carlo: development seeds (for fixing) or the held-out evaluation seeds "
                        "(base seed 1,000,000 + SEED; only for the final evaluation of a change)")
    p.add_argument("--without-pad-fix", type=bounded(int, 0, None, "--without-pad-fix"), default=None, metavar="M",
                   help="with --monte-carlo: fly the first M of the same runs again with the pad fix off "
                        "(PDA_FIX_EN 0) and report them under 'without_pad_fix' (default: all N; 0: none)")
    p.set_defaults(func=run)
    vehicle_sub = p.add_subparsers(dest="sim_command", metavar="vehicle")
    v = vehicle_sub.add_parser("vehicle", help="run the simulated PX4 alone for any MAVLink tool")
    try:
        from panodock.harness.cli import sim_vehicle
    except ImportError:  # the simulated PX4 is not installed
        return
    sim_vehicle.add_arguments(v)
    v.set_defaults(func=sim_vehicle.run)


def run(args: argparse.Namespace) -> int:
    from panodock.harness.sim.scenario import ScenarioError, builtin_names, load_scenario

    if args.list:
        for name in builtin_names():
            print(f"{name:<24} {load_scenario(name).description}")
        return 0
    if args.fault_matrix:
        from panodock.harness.sim.fault_matrix import matrix_markdown, run_fault_matrix

        report = run_fault_matrix(seed=args.seed, workers=args.workers, progress=not args.json)
        text = matrix_markdown(report)
        if args.markdown is not None:
            args.markdown.parent.mkdir(parents=True, exist_ok=True)
            args.markdown.write_text(text, encoding="utf-8")
        print(json.dumps(report["summary"], indent=2) if args.json else text)
        return 0 if report["summary"]["unsafe"] == 0 else 1
    if args.plot is not None:
        needs_module("matplotlib", "sim", "--plot")
    if args.monte_carlo is not None:
        from panodock.harness.sim.monte_carlo import run_monte_carlo

        try:
            report = run_monte_carlo(args.monte_carlo, seed=args.seed, algorithm=args.algorithm,
                                     workers=args.workers, progress=not args.json, world=args.world,
                                     seeds=args.seeds, without_pad_fix=args.without_pad_fix)
        except ValueError as exc:
            raise CliError(str(exc)) from None
        print(json.dumps(report, indent=2))
        return 0 if not report.get("safety_violations") else 1
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        raise CliError(str(exc)) from None
    from panodock.harness.sim.closed_loop import Restart, RunOptions, run_scenario
    from panodock.harness.sim.fault_proxy import FaultSpecError, parse_faults
    from panodock.harness.sim.result import expectation_problems

    try:
        faults = parse_faults(args.faults) if args.faults else None
        restarts = tuple(Restart.parse(text) for text in args.restart)
    except (FaultSpecError, ValueError) as exc:
        raise CliError(str(exc)) from None
    px4_instance = None
    if args.fcu == "px4-sitl":
        from panodock.harness import px4_sitl

        px4_sitl.find_px4_sitl()  # Px4SitlMissing (a CliError: exit 2) says where it looked
        px4_instance = 11 if args.px4_instance is None else args.px4_instance
        if not 11 <= px4_instance <= 19:
            raise CliError(f"--px4-instance must be 11..19 (14550, instance 10's API port, is every PX4's "
                           f"GCS port), got {px4_instance}")
        args.fcu = None
    elif args.px4_instance is not None:
        raise CliError("--px4-instance goes with --fcu px4-sitl")
    if (args.fcu or px4_instance is not None) and ((faults is not None and faults.fcu is not None) or restarts):
        raise CliError("--faults fcu:... and --restart need the simulated vehicle (leave out --fcu)")

    if not args.json:
        mode = "lockstep" if args.lockstep else "real time"
        print(f"scenario {scenario.name} ({mode}): {scenario.description}", flush=True)
        if faults is not None or restarts:
            print(f"faults: {faults.describe() if faults else 'none'}; restarts: "
                  f"{', '.join(f'{r.unit} at {r.start_on}+{r.t:g} s for {r.down_s:g} s' for r in restarts) or 'none'}",
                  flush=True)
    options = RunOptions(seed=args.seed, lockstep=args.lockstep, alpha=args.alpha, fcu_url=args.fcu,
                         px4_sitl_instance=px4_instance,
                         event_log=args.log, noise=args.noise, faults=faults, restarts=restarts,
                         perception=args.perception, detector=args.detector)
    result = run_scenario(scenario, options)
    body = result.to_json()
    body["expectation_problems"] = expectation_problems(result, scenario.expect)
    if args.plot is not None:
        from panodock.harness.sim.plot import plot_run

        body["plot"] = str(plot_run(result, args.plot))
    if args.json:
        print(json.dumps(body, indent=2))
    else:
        t0 = min((r["t"] for r in result.events if "t" in r), default=0.0)
        for record in result.events:
            if record.get("event") == "transition":
                print(f"  t={record['t'] - t0:7.2f}s  {record['from']:>17} -> {record['to']:<17} {record['reason']}")
        print(f"outcome: {result.outcome}; touchdown: {body['touchdown']} (true, pad frame: "
              f"{body['truth_touchdown']}, {body['truth_touchdown_error_m']} m from the intended spot); nearest "
              f"person at touchdown: {body['min_person_distance_at_touchdown']} m; violations: "
              f"{result.violations or 'none'}")
        if args.plot is not None:
            print(f"plot: {body['plot']}")
    return 0 if not result.violations else 1
