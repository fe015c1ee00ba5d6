"""``panodock keygen --out FILE``: make a 32-byte MAVLink 2 signing key (hex, mode 0600)."""

from __future__ import annotations

import argparse

from panodock.errors import CliError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("keygen", help="create a MAVLink signing key file", description=__doc__)
    p.add_argument("--out", required=True, help="key file to create")
    p.add_argument("--force", action="store_true", help="replace an existing key file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from panodock.signing import KeyFileError, write_new_key

    try:
        write_new_key(args.out, overwrite=args.force)
    except KeyFileError as exc:
        raise CliError(str(exc)) from None
    print(f"wrote {args.out} (copy it to both units; keep it private)")
    return 0
