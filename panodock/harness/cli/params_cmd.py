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


def unit_of(name: str) -> str:
    """The unit whose prefix ``name`` has (PDA_ air, PDG_ ground), or CliError."""
    for unit in TABLES:
        if name.upper().startswith(table_for(unit).prefix):
            return unit
    prefixes = ", ".join(f"{table_for(u).prefix}* ({u})" for u in sorted(TABLES))
    raise CliError(f"unknown parameter {name!r}: names start with {prefixes}")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("params", help="list, get and set unit parameters", description=__doc__)
    actions = p.add_subparsers(dest="action", metavar="ACTION")
    actions.required = True
    for action, help_text in (("list", "print every parameter with its value and range (both units without --unit)"),
                              ("get", "print one parameter's value (the unit follows from the name's prefix)"),
                              ("set", "set one parameter (validated with the rules between parameters, saved "
                                      "atomically)"),
                              ("doc", "print the parameter reference as markdown")):
        a = actions.add_parser(action, help=help_text)
        a.add_argument("--unit", choices=sorted(TABLES), default=None,
                       help="air or ground (get/set: taken from the name's prefix when left out)")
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


def _open(unit: str, path: Path | None) -> ParamStore:
    """The unit's store from its file; an unreadable file is an error (reported, never touched)."""
    store, report = ParamStore.open(table_for(unit), path or default_file(unit))
    if report.unreadable:
        raise CliError(report.problems[0])
    for problem in report.problems:
        print(f"warning: {problem}", file=sys.stderr)
    return store


def run(args: argparse.Namespace) -> int:
    if args.action == "doc":
        from panodock.harness.params_reference import REFERENCE_PATH, reference_markdown

        if args.write:
            REFERENCE_PATH.write_text(reference_markdown())
            print(f"wrote {REFERENCE_PATH}")
        else:
            print(reference_markdown())
        return 0
    if args.action == "list":
        units = [args.unit] if args.unit else sorted(TABLES)
        if args.file is not None and len(units) > 1:
            raise CliError("--file needs --unit (one file holds one unit's parameters)")
        stores = {unit: _open(unit, args.file) for unit in units}
        if args.json:
            body = {u: s.snapshot() for u, s in stores.items()}
            print(json.dumps(body[units[0]] if len(units) == 1 else body, indent=2))
            return 0
        for unit, store in stores.items():
            values = store.snapshot()
            for spec in table_for(unit):
                note = " (restart)" if spec.reboot_required else ""
                print(f"{spec.name:<16} {values[spec.name]!s:>10}  {spec.range_text():<22} {spec.description}{note}")
        return 0
    name = args.name.upper()
    unit = unit_of(name)
    if args.unit is not None and args.unit != unit:
        raise CliError(f"{name} is a {unit} unit parameter, not {args.unit}")
    table: ParamTable = table_for(unit)
    try:
        spec = table[name]
        store = _open(unit, args.file)
        if args.action == "get":
            print(store.get(spec.name))
        elif args.action == "set":
            value = store.set(spec.name, args.value)
            note = "; takes effect after a restart of the unit" if spec.reboot_required else \
                "; a running unit applies it at once"
            print(f"{spec.name} = {value} (saved to {store.path}{note})")
    except ParamError as exc:
        raise CliError(str(exc)) from None
    return 0
