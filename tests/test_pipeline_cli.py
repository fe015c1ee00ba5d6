"""``panodock ground`` end to end as a process, and the YOLOv7 detector behind the pipeline."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from ground.pipeline.detectors import DetectorUnavailable, build_yolo_detector
from ground.pipeline.types import CameraFrame
from panodock.fisheye import FisheyeCamera

ROOT = Path(__file__).resolve().parents[1]


def _ground(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "panodock", "ground", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)


def test_yolo_detector_runs_through_the_pipeline_protocol(tmp_path):
    from ground.detector.model.convert import save_weights
    from ground.detector.model.model import build_model

    weights = save_weights(build_model("yolov7-tiny", num_classes=1), tmp_path / "tiny.pt")
    det = build_yolo_detector(weights, backend="torch", input_size=160, camera=FisheyeCamera.centred(320, 240))
    assert det.name == "yolo/torch" and (det.crop.x0, det.crop.x1) == (40, 280)
    boxes = det.detect(CameraFrame(0, 0.0, np.zeros((240, 320, 3), np.uint8)))
    assert isinstance(boxes, list) and all(0 <= b.x1 <= b.x2 <= 320 for b in boxes)
    with pytest.raises(DetectorUnavailable, match="no such"):
        build_yolo_detector(tmp_path / "missing.pt")
    (tmp_path / "w.txt").write_text("x")
    with pytest.raises(DetectorUnavailable, match="expected .onnx"):
        build_yolo_detector(tmp_path / "w.txt")
    with pytest.raises(DetectorUnavailable, match="backend"):
        build_yolo_detector(weights, backend="tflite")


def test_ground_without_detector_refuses_unless_asked_then_runs_and_says_why(tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    for k in range(5):
        cv2.imwrite(str(folder / f"{k:03d}.png"), np.zeros((120, 160, 3), np.uint8))
    refused = _ground("--source", str(folder), "--link", "none", "--params", str(tmp_path / "p.json"), "--no-realtime")
    assert refused.returncode == 2 and refused.stderr.strip().splitlines() == [
        "panodock ground: error: detector: none configured; fix it, or run with --allow-degraded"]
    out = _ground("--source", str(folder), "--link", "none", "--params", str(tmp_path / "p.json"),
                  "--no-realtime", "--allow-degraded")
    assert out.returncode == 0, out.stderr
    assert "DEGRADED: detector: none configured" in out.stdout
    stats = json.loads(out.stdout.strip().splitlines()[-1])
    # every frame is accounted for: processed, replaced by a newer one, or its result dropped at the
    # hand-off to a sender slower than the detector (the machine under load)
    assert stats["captured"] == 5 and stats["processed"] + stats["replaced"] + stats["handoff_dropped"] == 5


def test_ground_on_the_synthetic_camera_writes_video_and_trajectory(tmp_path, key_file):
    video, traj = tmp_path / "out.avi", tmp_path / "traj.csv"
    out = _ground("--source", "synthetic:2", "--size", "256x256", "--fps", "10", "--link", "udpout:127.0.0.1:9",
                  "--key", str(key_file), "--params", str(tmp_path / "p.json"), "--max-frames", "8",
                  "--video", str(video), "--trajectory", str(traj))
    assert out.returncode == 0, out.stderr
    stats = json.loads(out.stdout.strip().splitlines()[-1])
    assert stats["processed"] >= 8 and stats["frames_sent"] >= 1
    assert video.stat().st_size > 1000 and traj.read_text().startswith("t,id,x,y\n")
    cap = cv2.VideoCapture(str(video))
    assert cap.isOpened() and int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == stats["processed"]


def test_ground_refuses_what_cannot_work(tmp_path, capsys):
    from ground.cli import main

    params = str(tmp_path / "p.json")
    assert main(["--source", str(tmp_path / "nothing.mp4"), "--link", "none", "--params", params]) == 2
    assert "unknown camera source" in capsys.readouterr().err
    assert main(["--source", "synthetic", "--params", params]) == 2  # signing on, no key
    assert "PDG_SIGNING = 1 needs a signing key" in capsys.readouterr().err
    assert main(["--source", "synthetic", "--set", "PDG_PUB_RATE=500", "--params", params]) == 2
    assert "PDG_PUB_RATE" in capsys.readouterr().err
