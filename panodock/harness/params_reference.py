"""The generated parameter reference (docs/parameters.md) of both units, from their tables."""

from __future__ import annotations

from pathlib import Path

REFERENCE_PATH = Path(__file__).resolve().parents[2] / "docs" / "parameters.md"


def reference_markdown() -> str:
    from air.parameters import AIR_COMPONENT_ID, AIR_PARAMS
    from ground.parameters import GROUND_COMPONENT_ID, GROUND_PARAMS

    parts = ["# Parameter reference\n",
             "Generated from the units' parameter tables (`air/parameters.py`, `ground/parameters.py`) by "
             "`panodock params doc --write`; do not edit by hand. Each unit serves these over the MAVLink "
             "parameter protocol (QGroundControl: Vehicle Setup > Parameters, component "
             f"{AIR_COMPONENT_ID} for the air unit, {GROUND_COMPONENT_ID} for the ground unit), keeps them in "
             "a JSON file written atomically, and `panodock params list|get|set --unit air|ground` edits "
             "that file. Values are range-checked; a refused value keeps the old one.\n"]
    for title, table in (("Air unit", AIR_PARAMS), ("Ground unit", GROUND_PARAMS)):
        parts.append(f"## {title} (`{table.prefix}*`)\n")
        parts.append(table.markdown())
    return "\n".join(parts)
