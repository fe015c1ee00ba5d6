"""The ``panodock`` command: one umbrella, one module per subcommand.

Each module in :data:`SUBCOMMANDS` has ``register(subparsers)`` that adds its parser and sets
``func`` (called with the parsed arguments, returning an exit code). Modules import their heavy
dependencies inside ``func`` so that ``panodock --help`` and the air unit stay light.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from panodock.errors import OneLineParser, run_guarded, version  # noqa: F401  (the units' CLIs use them)

SUBCOMMANDS = (
    "panodock.harness.cli.params_cmd",
    "panodock.harness.cli.keygen_cmd",
    "panodock.harness.cli.dialect_cmd",
    "panodock.harness.cli.bench_cmd",
    "panodock.harness.cli.sim_cmd",
    "panodock.harness.cli.air_cmd",
    "panodock.harness.cli.synth_cmd",
    "panodock.harness.cli.record_cmd",
    "panodock.harness.cli.models_cmd",
    "panodock.harness.cli.ground_unit_cmd",
    "panodock.harness.cli.log_cmd",
    "panodock.harness.cli.view_cmd",
)


_Parser = OneLineParser


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="panodock", description="Safe PX4 landings around people (no ROS).")
    parser.add_argument("--version", action="version", version=f"panodock {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return run_guarded(f"panodock {args.command}", args.func, args)


if __name__ == "__main__":
    sys.exit(main())
