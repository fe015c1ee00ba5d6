"""``panodock dialect generate|check``: regenerate the dialect bindings or check them for drift."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("dialect", help="regenerate or check the MAVLink dialect bindings",
                       description=__doc__)
    p.add_argument("action", choices=("generate", "check"))
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from mavlink_dialect.generate import main

    return main(["--check"] if args.action == "check" else [])
