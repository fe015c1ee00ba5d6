"""``panodock params list|get|set|doc --unit air|ground [--file F]``: the units' parameters."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path

from panodock.errors import CliError
from panodock.params import ParamError, ParamStore, ParamTable

TABLES = {"air": ("air.parameters", "AIR_PARAMS"), "ground": ("ground.parameters", "GROUND_PARAMS")}
DEFAULT_FILES = {"air": Path("~/.config/panodock/air_params.json"),
                 "ground": Path("~/.config/panodock/ground_params.json")}


def table_for(unit: str) -> ParamTable:
    module, name = TABLES[unit]
    return getattr(importlib.import_module(module), name)


def default_file(unit: str) -> Path:
    return DEFAULT_FILES[unit].expanduser()


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("params", help="list, get and set unit parameters", description=__doc__)
    actions = p.add_subparsers(dest="action", metavar="ACTION")
    actions.required = True
    for action, help_text in (("list", "print every parameter with its value and range"),
                              ("get", "print one parameter's value"),
                              ("set", "set one parameter (validated, saved atomically)"),
                              ("doc", "print the parameter reference as markdown")):
        a = actions.add_parser(action, help=help_text)
        a.add_argument("--unit", choices=sorted(TABLES), required=action != "doc")
        a.add_argument("--file", type=Path, default=None,
                       help="parameter file (default ~/.config/panodock/<unit>_params.json)")
        if action in ("get", "set"):
            a.add_argument("name")
        if action == "set":
            a.add_argument("value")
        if action == "list":
            a.add_argument("--json", action="store_true")
        if action == "doc":
            a.add_argument("--write", action="store_true", help="write docs/parameters.md")
        a.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.action == "doc":
        from panodock.harness.params_reference import REFERENCE_PATH, reference_markdown

        if args.write:
            REFERENCE_PATH.write_text(reference_markdown())
            print(f"wrote {REFERENCE_PATH}")
        else:
            print(reference_markdown())
        return 0
    table = table_for(args.unit)
    store, report = ParamStore.open(table, args.file or default_file(args.unit))
    for problem in report.problems:
        print(f"warning: {problem}", file=sys.stderr)
    try:
        if args.action == "list":
            values = store.snapshot()
            if args.json:
                print(json.dumps(values, indent=2))
            else:
                for spec in table:
                    print(f"{spec.name:<16} {values[spec.name]!s:>10}  {spec.range_text():<22} {spec.description}")
        elif args.action == "get":
            print(store.get(table[args.name.upper()].name))
        elif args.action == "set":
            value = store.set(args.name.upper(), args.value)
            print(f"{args.name.upper()} = {value}")
    except ParamError as exc:
        raise CliError(str(exc)) from None
    return 0
