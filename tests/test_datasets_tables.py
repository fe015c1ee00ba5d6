"""Trajectory and distance tables: round trips, tolerant headers, clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from ground.datasets.records import LabelFormatError
from ground.datasets.tables import (
    DistanceRow,
    TrajectoryPoint,
    read_distance_table,
    read_trajectories,
    write_distance_table,
    write_trajectories,
)


def test_trajectories_round_trip_sorted(tmp_path: Path) -> None:
    points = [TrajectoryPoint(0.2, 2, 1.5, -0.25), TrajectoryPoint(0.1, 7, -3.0, 2.0), TrajectoryPoint(0.1, 2, 1.0, 0.0)]
    path = write_trajectories(tmp_path / "t.csv", points)
    assert path.read_text().splitlines()[0] == "t,id,x,y"
    assert read_trajectories(path) == sorted(points, key=lambda p: (p.t, p.track_id))


def test_trajectories_accept_other_column_names_and_no_header(tmp_path: Path) -> None:
    (tmp_path / "uwb.csv").write_text("timestamp,tag,east,north,quality\n10.5,3,2.0,1.0,90\n")
    assert read_trajectories(tmp_path / "uwb.csv") == [TrajectoryPoint(10.5, 3, 1.0, 2.0)]
    (tmp_path / "bare.csv").write_text("1.0,4,0.5,0.25\n2.0,4,0.75,0.5\n")
    assert read_trajectories(tmp_path / "bare.csv")[1] == TrajectoryPoint(2.0, 4, 0.75, 0.5)


def test_bad_trajectory_files_name_file_and_line(tmp_path: Path) -> None:
    (tmp_path / "a.csv").write_text("t,id,x,y\n0.1,1,2.0,3.0\n0.2,1,oops,3.0\n")
    with pytest.raises(LabelFormatError, match=r"a\.csv:3: expected numbers"):
        read_trajectories(tmp_path / "a.csv")
    (tmp_path / "b.csv").write_text("when,who,x,y\n1,2,3,4\n")
    with pytest.raises(LabelFormatError, match=r"b\.csv:1: header lacks column\(s\) \['id', 't'\]"):
        read_trajectories(tmp_path / "b.csv")
    (tmp_path / "c.csv").write_text("t,id,x,y\n0.1,1.5,2.0,3.0\n")
    with pytest.raises(LabelFormatError, match=r"c\.csv:2"):
        read_trajectories(tmp_path / "c.csv")
    with pytest.raises(FileNotFoundError, match="no such trajectory file"):
        read_trajectories(tmp_path / "none.csv")


def test_distance_table_round_trip(tmp_path: Path) -> None:
    rows = [DistanceRow("rec0001", 3, 0.3, 2, 0.25, 0.75, 0.125, 0.0625, 2.5),
            DistanceRow("bag-7", 0, 12.0, 1, 0.5, 0.5, 0.2, 0.3, 0.75)]
    path = write_distance_table(tmp_path / "d.csv", rows)
    assert path.read_text().splitlines()[0] == "recording,frame,t,track_id,cx,cy,w,h,distance"
    assert read_distance_table(path) == rows


def test_bad_distance_tables_are_refused(tmp_path: Path) -> None:
    (tmp_path / "d.csv").write_text("recording,frame,t,track_id,cx,cy,w,h\nr,0,0,1,0.5,0.5,0.1,0.1\n")
    with pytest.raises(LabelFormatError, match=r"d\.csv:1: header lacks column\(s\) \['distance'\]"):
        read_distance_table(tmp_path / "d.csv")
    (tmp_path / "e.csv").write_text("recording,frame,t,track_id,cx,cy,w,h,distance\nr,0,0,1,0.5,0.5,0.1,0.1,far\n")
    with pytest.raises(LabelFormatError, match=r"e\.csv:2"):
        read_distance_table(tmp_path / "e.csv")


def test_parquet_needs_pyarrow(tmp_path: Path) -> None:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        with pytest.raises(ValueError, match="needs pyarrow"):
            write_distance_table(tmp_path / "d.parquet", [])
    else:
        rows = [DistanceRow("r", 1, 0.1, 2, 0.5, 0.5, 0.1, 0.2, 3.0)]
        assert read_distance_table(write_distance_table(tmp_path / "d.parquet", rows)) == rows
