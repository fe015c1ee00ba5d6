"""The pad's parameters on the page: listed with their ranges and documentation, and set through
the same :class:`~panodock.params.ParamStore` rules as a MAVLink PARAM_SET (type, range, the rules
between parameters, the atomic file), so a refusal carries the same reason (pure but for the store).

A change is a JSON object ``{"value": NUMBER}``; anything else, an unknown name or a refused value
is answered with ``{"ok": false, "reason": ...}`` and changes nothing.
"""

from __future__ import annotations

import math
from typing import Any

from panodock.params import ParamError, ParamStore


def listing(store: ParamStore) -> list[dict[str, Any]]:
    """Every parameter of the store's table with its value, default, range, unit and description."""
    values = store.snapshot()
    return [{"name": s.name, "type": s.type, "value": values[s.name],
             "default": int(s.default) if s.type == "int32" else s.default,
             "min": int(s.min) if s.type == "int32" else s.min, "max": int(s.max) if s.type == "int32" else s.max,
             "unit": s.unit, "description": s.description, "range": s.range_text(),
             "values": [[v, label] for v, label in s.values],
             "applies": "after restart" if s.reboot_required else "at once"} for s in store.table]


def apply_change(store: ParamStore, name: str, body: Any) -> tuple[int, dict[str, Any]]:
    """Set ``name`` from a decoded JSON ``body``: (HTTP status, answer). Nothing changes on a refusal."""
    if name not in store.table:
        return 404, {"ok": False, "name": name, "reason": f"{name}: unknown parameter of the {store.table.unit} unit"}
    spec = store.table[name]
    if not isinstance(body, dict) or set(body) != {"value"}:
        return 400, {"ok": False, "name": name, "reason": 'the body must be the JSON object {"value": NUMBER}'}
    value = body["value"]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return 400, {"ok": False, "name": name,
                     "reason": f"{name}: {value!r} is not a number; allowed {spec.range_text()}"}
    if isinstance(value, float) and not math.isfinite(value):
        return 400, {"ok": False, "name": name, "reason": f"{name}: not a finite number"}
    try:
        new = store.set(name, value)
    except ParamError as exc:
        return 400, {"ok": False, "name": name, "reason": str(exc)}
    note = " (applies after a restart)" if spec.reboot_required else ""
    return 200, {"ok": True, "name": name, "value": new, "reason": f"{name} = {new:g}{note}"}
