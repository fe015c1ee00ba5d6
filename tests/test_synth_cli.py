"""``panodock synth``: the data set it writes, split by recording, deterministic, clear errors."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from ground.datasets.coco import read_coco
from ground.datasets.tables import read_distance_table, read_trajectories
from ground.datasets.yolo import read_yolo
from panodock.harness.cli import main

ARGS = ["--frames", "12", "--size", "160", "--recordings", "3", "--test-recordings", "1", "--quiet"]


def _run(out: Path, *extra: str) -> int:
    return main(["synth", "--out", str(out), *ARGS, *extra])


def _digests(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*")) if p.is_file() and p.name != "data.yaml"  # data.yaml holds its path
    }


def test_writes_every_format_split_by_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ds"
    assert _run(out, "--seed", "3", "--people", "3") == 0
    assert "train: 8 images" in capsys.readouterr().out
    yolo = read_yolo(out)
    train = {r.file_name.split("/")[-1].split("_")[0] for r in yolo.split("train")}
    test = {r.file_name.split("/")[-1].split("_")[0] for r in yolo.split("test")}
    assert train == {"rec0000", "rec0001"} and test == {"rec0002"}
    coco = {s: read_coco(out / "annotations" / f"{s}.json", split=s) for s in ("train", "test")}
    assert {r.recording for r in coco["train"].images}.isdisjoint({r.recording for r in coco["test"].images})
    boxes_yolo = {r.file_name: [o.box.as_tuple() for o in r.objects] for r in yolo.images}
    n_boxes = 0
    for split, ds in coco.items():
        rows = read_distance_table(out / "distances" / f"{split}.csv")
        assert len(rows) == sum(len(r.objects) for r in ds.images)
        for rec in ds.images:
            got = [v for o in rec.objects for v in o.box.as_tuple()]
            assert got == pytest.approx([v for b in boxes_yolo[rec.file_name] for v in b], abs=1e-8)
            for obj in rec.objects:
                assert obj.distance == pytest.approx((obj.north**2 + obj.east**2) ** 0.5)
                assert obj.pose in ("standing", "walking", "crouching", "sitting")
                assert 1.5 <= obj.height_m <= 1.95 and 0.2 <= obj.visibility <= 1.0
                n_boxes += 1
    assert n_boxes > 0
    traj = read_trajectories(out / "trajectories" / "rec0002.csv")
    assert len(traj) == 4 * 3  # 4 frames x 3 people, seen or not
    info = json.loads((out / "recordings" / "rec0000.json").read_text())
    assert info["split"] == "train" and info["camera"]["width"] == 160


def test_same_seed_same_bytes_other_seed_other_images(tmp_path: Path) -> None:
    assert _run(tmp_path / "a", "--seed", "5") == 0
    assert _run(tmp_path / "b", "--seed", "5") == 0
    assert _run(tmp_path / "c", "--seed", "6") == 0
    a, b, c = (_digests(tmp_path / n) for n in "abc")
    assert a == b
    assert a["images/train/rec0000_000000.jpg"] != c["images/train/rec0000_000000.jpg"]


def test_user_errors_exit_2_with_a_message(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ds"
    assert _run(out, "--scene", "indoor") == 0
    capsys.readouterr()
    assert _run(out) == 2
    assert "is not empty" in capsys.readouterr().err
    assert _run(out, "--force", "--scene", "outdoor") == 0
    (out / "mine.txt").write_text("keep me")
    assert _run(out, "--force") == 2
    assert "did not write" in capsys.readouterr().err and (out / "mine.txt").exists()
    assert main(["synth", "--out", str(tmp_path / "x"), "--frames", "4", "--people", "5-2", "--quiet"]) == 2
    assert "--people" in capsys.readouterr().err
    assert main(["synth", "--out", str(tmp_path / "y"), "--frames", "2", "--recordings", "3", "--quiet"]) == 2
    assert "cannot fill 3 recordings" in capsys.readouterr().err
    assert main(["synth", "--out", str(tmp_path / "z"), "--frames", "4", "--size", "10x", "--quiet"]) == 2


def test_bench_and_figures_run(tmp_path: Path) -> None:
    import argparse

    import cv2

    from panodock.harness.bench.render import run as bench
    from ground.synth.figures import contact_sheet

    result = bench(argparse.Namespace(quick=True, seed=1))
    assert result["fps_640"] > 0 and result["frames"] == 38 and result["size"] == 640
    sheet = cv2.imread(str(contact_sheet(tmp_path / "sheet.png", cols=2, rows=1, tile=64)))
    assert sheet.shape == (64, 128, 3)
