"""``panodock ground``: the ground unit's pipeline (see ``ground.cli``), its operator page drawing the
air unit's zones (r_s, r_l, r_d) from the air unit's parameters."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(sub: argparse._SubParsersAction) -> None:
    from ground import cli

    p = sub.add_parser("ground", help="run the pad's camera pipeline and broadcast persons and status",
                       description=cli.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    cli.add_arguments(p)
    p.add_argument("--air-params", type=Path, default=None, metavar="FILE",
                   help="the air unit's parameter file, for the zones the page draws (default: the air defaults)")
    p.set_defaults(func=_run)


def air_zones(path: Path | None):
    """The air unit's r_s, r_l, r_d (``PDA_R_SCAN``, ``PDA_R_SEARCH``, ``PDA_R_DANGER``) as the
    page's :class:`~ground.web.view_model.Zones`: from ``path`` when it can be read, else the defaults."""
    from air.parameters import AIR_PARAMS
    from ground.web.view_model import Zones
    from panodock.params import ParamStore

    store, _report = ParamStore.open(AIR_PARAMS, path)
    return Zones(r_scan=float(store.get("PDA_R_SCAN")), r_search=float(store.get("PDA_R_SEARCH")),
                 r_danger=float(store.get("PDA_R_DANGER")))


def _run(args: argparse.Namespace) -> int:
    from ground import cli

    if args.web is not None:
        args.web_zones = air_zones(args.air_params)
    return cli.run(args)
