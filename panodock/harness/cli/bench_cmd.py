"""``panodock bench TARGET --json``: measured speed, size and memory, printed as one JSON object."""

from __future__ import annotations

import argparse
import importlib
import json

# target -> "module:function"; the function takes the parsed arguments and returns a dict.
TARGETS = {
    "link": "panodock.harness.bench.link:run",
    "landing": "panodock.harness.bench.landing:run",
    "air": "panodock.harness.bench.air:run",
    "render": "panodock.harness.bench.render:run",
    "pipeline": "panodock.harness.bench.pipeline:run",
    "detector": "panodock.harness.bench.detector:run",
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="run a benchmark and print JSON", description=__doc__)
    p.add_argument("target", choices=sorted(TARGETS), help="what to measure")
    p.add_argument("--json", action="store_true", help="print the result as JSON (the default)")
    p.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    p.add_argument("--seed", type=int, default=0, help="random seed for generated inputs")
    p.add_argument("--web", action="store_true",
                   help="pipeline: also measure with the operator page served and one viewer connected (same run)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    module_name, func_name = TARGETS[args.target].split(":")
    func = getattr(importlib.import_module(module_name), func_name)
    result = func(args)
    print(json.dumps(result, indent=2, sort_keys=True))
    return 0
