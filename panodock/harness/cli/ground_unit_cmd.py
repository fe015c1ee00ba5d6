"""``panodock ground``: the ground unit's pipeline (see ``ground.cli``)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    from ground import cli

    p = sub.add_parser("ground", help="run the pad's camera pipeline and broadcast persons and status",
                       description=cli.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    cli.add_arguments(p)
    p.set_defaults(func=cli.run)
