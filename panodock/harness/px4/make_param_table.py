"""Regenerate ``px4_sitl_params.json``: every parameter a fresh real PX4 SITL vehicle serves.

Starts a factory-fresh PX4 SITL instance (:func:`panodock.harness.px4_sitl.start_instance`), reads
all its parameters over MAVLink (PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for any that
did not arrive; int32 values travel bytewise in the float field), merges PX4's own parameter
metadata (``etc/extras/parameters.json.xz`` of the build: type, range, short description) and
writes the table the simulated PX4 serves, in PX4's ``param_index`` order::

    python -m panodock.harness.px4.make_param_table [--instance N] [--out PATH]

The live value is what the SIH airframe leaves after start-up (it differs from the metadata
default for some parameters, e.g. COM_LOW_BAT_ACT, RTL_RETURN_ALT).
"""

from __future__ import annotations

import argparse
import json
import lzma
import os
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

from panodock.params.wire import decode_param_id, decode_value  # noqa: E402

OUT = Path(__file__).with_name("px4_sitl_params.json")
METADATA = Path("etc") / "extras" / "parameters.json.xz"
GCS_COMPID = 190


def read_all(url: str, *, timeout_s: float = 60.0) -> tuple[list[dict], dict]:
    """Every PARAM_VALUE of the vehicle at ``url``, by index, plus facts about the listing order."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(url, source_system=255, source_component=GCS_COMPID)
    hb = conn.wait_heartbeat(timeout=30)
    if hb is None:
        raise RuntimeError(f"no heartbeat on {url}")
    target = (hb.get_srcSystem(), hb.get_srcComponent())
    got: dict[int, dict] = {}
    arrival: list[int] = []
    count = None
    hash_check: dict | None = None
    conn.mav.param_request_list_send(*target)
    deadline = time.monotonic() + timeout_s
    quiet_since = time.monotonic()
    while time.monotonic() < deadline:
        msg = conn.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.2)
        if msg is None:
            if count is not None and time.monotonic() - quiet_since > 2.0:
                missing = [i for i in range(count) if i not in got]
                if not missing:
                    break
                for i in missing[:20]:
                    conn.mav.param_request_read_send(*target, b"", i)
                quiet_since = time.monotonic()
            continue
        quiet_since = time.monotonic()
        count = msg.param_count
        name = decode_param_id(msg.param_id)
        if name == "_HASH_CHECK":
            hash_check = {"param_index": msg.param_index, "param_type": msg.param_type}
            continue
        if msg.param_index not in got and 0 <= msg.param_index < 0xFFFF:
            arrival.append(msg.param_index)
            got[msg.param_index] = {"name": name, "param_type": msg.param_type,
                                    "value": decode_value(msg.param_value, msg.param_type)}
    conn.close()
    if count is None:
        raise RuntimeError("the vehicle sent no PARAM_VALUE")
    names = [got[i]["name"] for i in sorted(got)]
    facts = {"param_count": count, "received": len(got),
             "index_order_is_sorted_by_name": names == sorted(names),
             "list_arrival_in_index_order": arrival == sorted(arrival), "hash_check": hash_check}
    return [got[i] for i in sorted(got)], facts


def load_metadata(tree: Path) -> dict[str, dict]:
    with lzma.open(tree / METADATA, "rt") as f:
        return {p["name"]: p for p in json.load(f)["parameters"]}


def merge(values: list[dict], meta: dict[str, dict]) -> list[dict]:
    rows = []
    for index, v in enumerate(values):
        md = meta.get(v["name"], {})
        value = v["value"]
        if v["name"] == "MAV_SYS_ID":
            value = 1  # instance i has sysid i + 1; the table is instance 0's
        rows.append({
            "index": index,
            "name": v["name"],
            "type": "Int32" if v["param_type"] == 6 else "Float",
            "value": int(value) if v["param_type"] == 6 else float(value),
            "default": md.get("default"),
            "min": md.get("min"),
            "max": md.get("max"),
            "description": md.get("shortDesc", ""),
        })
    return rows


def main(argv: list[str] | None = None) -> int:
    from panodock.harness import px4_sitl

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", type=int, default=0)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    tree = px4_sitl.runnable_tree(px4_sitl.find_px4_sitl())
    sitl = px4_sitl.start_instance(args.instance)
    try:
        time.sleep(4.0)  # let the airframe finish setting its defaults
        values, facts = read_all(sitl.fcu_url)
    finally:
        px4_sitl.stop_instance(sitl)
    rows = merge(values, load_metadata(tree))
    doc = {"source": "PX4 SITL (SIH quadrotor, airframe 10040), PX4 main 02e73e3b6f, fresh instance; "
                     "metadata from etc/extras/parameters.json.xz",
           "facts": facts, "parameters": rows}
    args.out.write_text(json.dumps(doc, indent=0, sort_keys=False) + "\n")
    print(f"{len(rows)} parameters -> {args.out} ({facts})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
