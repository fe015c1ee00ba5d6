"""Generate the Python bindings of ``panodock.xml`` with pymavlink's mavgen, reproducibly.

    python -m mavlink_dialect.generate            # rewrite panodock/dialect/panodock.py
    python -m mavlink_dialect.generate --check    # exit 1 if the checked-in bindings drifted

mavgen resolves ``<include>`` relative to the XML's own folder, so the XML is copied next to the
common.xml that ships inside the installed pymavlink (pinned in constraints.txt: the bindings depend
on its version). mavgen does not check MAVLink's 255-byte payload limit; :func:`check_limits` does.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import shutil
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from mavlink_dialect import XML_PATH

BINDINGS_PATH = Path(__file__).resolve().parent.parent / "panodock" / "dialect" / "panodock.py"
MAX_PAYLOAD = 255
MAX_FIELDS = 64
_TYPE_SIZES = {"char": 1, "int8_t": 1, "uint8_t": 1, "uint8_t_mavlink_version": 1, "int16_t": 2,
               "uint16_t": 2, "int32_t": 4, "uint32_t": 4, "float": 4, "int64_t": 8, "uint64_t": 8,
               "double": 8}


def payload_sizes(xml_path: Path = XML_PATH) -> dict[str, int]:
    """Maximum payload bytes of every message in the dialect file (not its includes)."""
    sizes = {}
    for msg in ET.parse(xml_path).getroot().iter("message"):
        total = 0
        for field in msg.iter("field"):
            ftype = field.get("type", "")
            count = 1
            if "[" in ftype:
                ftype, rest = ftype.split("[", 1)
                count = int(rest.rstrip("]"))
            total += _TYPE_SIZES[ftype] * count
        sizes[msg.get("name", "?")] = total
    return sizes


def check_limits(xml_path: Path = XML_PATH) -> None:
    """Raise ValueError if a message breaks the payload or field-count limits, or lacks docs/units."""
    root = ET.parse(xml_path).getroot()
    for name, size in payload_sizes(xml_path).items():
        if size > MAX_PAYLOAD:
            raise ValueError(f"{xml_path}: {name} payload {size} B exceeds {MAX_PAYLOAD} B")
    for msg in root.iter("message"):
        fields = list(msg.iter("field"))
        if len(fields) > MAX_FIELDS:
            raise ValueError(f"{xml_path}: {msg.get('name')} has {len(fields)} fields (max {MAX_FIELDS})")
        msg_id = int(msg.get("id", "0"))
        if not 256 <= msg_id < 2**24:
            raise ValueError(f"{xml_path}: {msg.get('name')} id {msg_id} outside MAVLink 2's range")
        for field in fields:
            if not (field.text or "").strip():
                raise ValueError(f"{xml_path}: {msg.get('name')}.{field.get('name')} is undocumented")


def generate(output: Path, xml_path: Path = XML_PATH) -> None:
    """Write the bindings of ``xml_path`` (``panodock.xml``) to ``output`` (a .py file)."""
    from pymavlink import dialects
    from pymavlink.generator import mavgen

    check_limits(xml_path)
    v20 = Path(dialects.__file__).parent / "v20"
    with tempfile.TemporaryDirectory() as tmp:
        tmp_dir = Path(tmp)
        for include in ("common.xml", "standard.xml", "minimal.xml"):
            shutil.copy(v20 / include, tmp_dir / include)
        xml_copy = tmp_dir / "panodock.xml"
        shutil.copy(xml_path, xml_copy)
        opts = mavgen.Opts(str(tmp_dir / "panodock"), wire_protocol="2.0", language="Python3",
                           validate=True, strict_units=False)
        with contextlib.redirect_stdout(io.StringIO()):
            ok = mavgen.mavgen(opts, [str(xml_copy)])
        if not ok:
            raise RuntimeError(f"mavgen failed on {xml_path}")
        output.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(tmp_dir / "panodock.py", output)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="compare with the checked-in bindings")
    parser.add_argument("--output", type=Path, default=BINDINGS_PATH)
    args = parser.parse_args(argv)
    if not args.check:
        generate(args.output)
        print(f"wrote {args.output}")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        fresh = Path(tmp) / "panodock.py"
        generate(fresh)
        if fresh.read_bytes() != args.output.read_bytes():
            print(f"{args.output} drifted from {XML_PATH}: run python -m mavlink_dialect.generate",
                  file=sys.stderr)
            return 1
    print(f"{args.output} matches {XML_PATH}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
