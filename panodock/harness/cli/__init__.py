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

from panodock.errors import CliError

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
)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="panodock", description="Safe PX4 landings around people (no ROS).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CliError as exc:
        print(f"panodock {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
