"""``panodock air``: the air unit (see ``air.cli``)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    from air import cli

    p = sub.add_parser("air", help="run the air unit (PX4 offboard companion)", description=cli.__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    cli.add_arguments(p)
    p.set_defaults(func=cli.run)
