"""Mission waypoints from a file: CSV of north,east,down offsets from the pad, or a QGC .plan.

A QGC plan's NAV_WAYPOINT items (command 16) are read in order; with frame MAV_FRAME_LOCAL_NED (1)
or LOCAL_OFFSET_NED (7) their params 5..7 are the N/E/D offsets. Global-frame plans need a
geodetic origin, which the air unit does not assume: they are refused with that reason.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path


class WaypointError(ValueError):
    """A waypoint file that cannot be used (the message names the file and line)."""


def load_waypoints(path: str | Path) -> tuple[tuple[float, float, float], ...]:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise WaypointError(f"{p}: cannot read waypoints: {exc}") from exc
    if p.suffix == ".plan":
        return _from_plan(p, text)
    points = []
    for number, row in enumerate(csv.reader(text.splitlines()), 1):
        if not row or row[0].strip().startswith("#") or row[0].strip().lower() == "north":
            continue
        try:
            values = tuple(float(v) for v in row[:3])
        except ValueError:
            raise WaypointError(f"{p}:{number}: expected north,east,down numbers, got {row}") from None
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise WaypointError(f"{p}:{number}: expected three finite numbers north,east,down")
        points.append(values)
    return tuple(points)


def _from_plan(p: Path, text: str) -> tuple[tuple[float, float, float], ...]:
    try:
        items = json.loads(text)["mission"]["items"]
    except (ValueError, KeyError, TypeError) as exc:
        raise WaypointError(f"{p}: not a QGC plan file ({exc})") from None
    points = []
    for index, item in enumerate(items):
        if item.get("command") != 16:
            continue
        if item.get("frame") not in (1, 7):
            raise WaypointError(f"{p}: item {index} uses frame {item.get('frame')}: only local NED "
                                "(1) or local offset NED (7) waypoints are supported")
        params = item.get("params", [])
        try:
            points.append((float(params[4]), float(params[5]), float(params[6])))
        except (IndexError, TypeError, ValueError):
            raise WaypointError(f"{p}: item {index} lacks N/E/D in params 5-7") from None
    return tuple(points)
