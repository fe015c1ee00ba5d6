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

SUBCOMMANDS = (
    "panodock.cli.params_cmd",
    "panodock.cli.keygen_cmd",
    "panodock.cli.dialect_cmd",
    "panodock.cli.bench_cmd",
    "panodock.cli.sim_cmd",
    "panodock.cli.air_cmd",
    "panodock.cli.synth_cmd",
    "panodock.cli.record_cmd",
    "panodock.cli.ground_cmds",
    "panodock.cli.ground_cmd",
    "panodock.cli.log_cmd",
)


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="panodock", description="Safe PX4 landings around people (no ROS).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # a subcommand not built yet
                continue
            raise
        module.register(sub)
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
