"""Trajectory and distance-training tables.

- **Trajectories** (CSV ``t,id,x,y``): time in seconds, track id, pad-frame position in metres with
  ``x`` north and ``y`` east. Readers also accept the column names a UWB or motion-capture export
  tends to use (``time``/``timestamp``, ``track_id``/``tag``, ``north``/``east``), or no header at all
  (then the columns are ``t, id, x, y``).
- **Distance tables** (CSV, or Parquet when pyarrow is installed): ``recording, frame, t, track_id,
  cx, cy, w, h, distance``: the normalised box the distance regressor reads and the 2-D ground
  distance it learns.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from dataclasses import astuple, dataclass, fields
from pathlib import Path

from ground.datasets.records import LabelFormatError, reported_by_path


@dataclass(frozen=True)
class TrajectoryPoint:
    """Where track ``track_id`` was at time ``t`` (pad frame, metres)."""

    t: float
    track_id: int
    north: float
    east: float


@dataclass(frozen=True)
class DistanceRow:
    """One training example of the distance regressor."""

    recording: str
    frame: int
    t: float
    track_id: int
    cx: float
    cy: float
    w: float
    h: float
    distance: float


DISTANCE_COLUMNS = tuple(f.name for f in fields(DistanceRow))
_ALIASES = {
    "t": ("t", "time", "timestamp", "time_s", "stamp"),
    "id": ("id", "track_id", "track", "tag", "tag_id", "person", "person_id"),
    "x": ("x", "north", "n", "x_m", "pos_x"),
    "y": ("y", "east", "e", "y_m", "pos_y"),
}


def write_trajectories(path: str | Path, points: Iterable[TrajectoryPoint]) -> Path:
    """Write ``t,id,x,y`` rows sorted by time then id."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    rows = sorted(points, key=lambda q: (q.t, q.track_id))
    with p.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "id", "x", "y"])
        for q in rows:
            w.writerow([f"{q.t:.6f}", q.track_id, f"{q.north:.6f}", f"{q.east:.6f}"])
    return p


@reported_by_path
def read_trajectories(path: str | Path) -> list[TrajectoryPoint]:
    """Read a trajectory CSV (see module doc); errors name the file and line."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such trajectory file")
    with p.open(newline="", encoding="utf-8-sig") as fh:
        rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    if not rows:
        return []
    header = [c.strip().lower() for c in rows[0]]
    cols: dict[str, int] = {}
    for key, names in _ALIASES.items():
        for name in names:
            if name in header:
                cols[key] = header.index(name)
                break
    if len(cols) == 4:
        body, start = rows[1:], 2
    elif _is_number(rows[0][0]):
        cols, body, start = {"t": 0, "id": 1, "x": 2, "y": 3}, rows, 1
    else:
        missing = sorted(set(_ALIASES) - set(cols))
        raise LabelFormatError(p, f"header lacks column(s) {missing} (want t, id, x, y)", 1)
    out = []
    for number, row in enumerate(body, start=start):
        try:
            t = float(row[cols["t"]])
            track = _as_int(row[cols["id"]])
            x = float(row[cols["x"]])
            y = float(row[cols["y"]])
        except (IndexError, ValueError):
            raise LabelFormatError(p, f"expected numbers for t, id, x, y, got {row}", number) from None
        if not all(math.isfinite(v) for v in (t, x, y)):
            raise LabelFormatError(p, f"non-finite value in {row}", number)
        out.append(TrajectoryPoint(t, track, x, y))
    return out


def write_distance_table(path: str | Path, rows: Iterable[DistanceRow]) -> Path:
    """Write a distance table; ``.parquet`` needs pyarrow, anything else is CSV."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    rows = list(rows)
    if p.suffix == ".parquet":
        pa, pq = _pyarrow(p)
        table = pa.table({name: [getattr(r, name) for r in rows] for name in DISTANCE_COLUMNS})
        pq.write_table(table, p)
        return p
    with p.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(DISTANCE_COLUMNS)
        for r in rows:
            w.writerow([
                r.recording, r.frame, f"{r.t:.6f}", r.track_id,
                f"{r.cx:.8f}", f"{r.cy:.8f}", f"{r.w:.8f}", f"{r.h:.8f}", f"{r.distance:.6f}",
            ])
    return p


@reported_by_path
def read_distance_table(path: str | Path) -> list[DistanceRow]:
    """Read a distance table written by :func:`write_distance_table` (or by hand, same columns)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such distance table")
    if p.suffix == ".parquet":
        _, pq = _pyarrow(p)
        data = pq.read_table(p).to_pydict()
        missing = [c for c in DISTANCE_COLUMNS if c not in data]
        if missing:
            raise LabelFormatError(p, f"missing column(s) {missing}")
        n = len(data[DISTANCE_COLUMNS[0]])
        return [_row(p, [data[c][i] for c in DISTANCE_COLUMNS], i + 1) for i in range(n)]
    with p.open(newline="", encoding="utf-8-sig") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is None:
            return []
        header = [h.strip() for h in header]
        missing = [c for c in DISTANCE_COLUMNS if c not in header]
        if missing:
            raise LabelFormatError(p, f"header lacks column(s) {missing}", 1)
        idx = [header.index(c) for c in DISTANCE_COLUMNS]
        out = []
        for number, row in enumerate(reader, start=2):
            if not row:
                continue
            try:
                values = [row[i] for i in idx]
            except IndexError:
                raise LabelFormatError(p, f"expected {len(header)} columns, got {len(row)}", number) from None
            out.append(_row(p, values, number))
    return out


def _row(path: Path, values: Sequence[object], number: int) -> DistanceRow:
    try:
        row = DistanceRow(
            str(values[0]), _as_int(values[1]), float(values[2]), _as_int(values[3]),  # type: ignore[arg-type]
            *(float(v) for v in values[4:9]),  # type: ignore[arg-type]
        )
    except ValueError:
        raise LabelFormatError(path, f"not numbers where numbers belong: {list(values)}", number) from None
    if not all(math.isfinite(v) for v in astuple(row)[4:]):
        raise LabelFormatError(path, "non-finite box or distance", number)
    return row


def _as_int(value: object) -> int:
    f = float(value)  # type: ignore[arg-type]
    if f != int(f):
        raise ValueError(f"{value!r} is not an integer")
    return int(f)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _pyarrow(path: Path):  # type: ignore[no-untyped-def]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ValueError(
            f"{path}: writing or reading Parquet needs pyarrow, which is not installed; use .csv"
        ) from None
    return pa, pq
