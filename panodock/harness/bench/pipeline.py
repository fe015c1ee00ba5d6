"""``panodock bench pipeline``: the whole pipeline's rate against the raw detector's, same run.

The detector is YOLOv7-tiny (freshly initialised: the benchmark is about speed, and untrained
weights cost exactly what trained ones do) exported to ONNX and run by ONNX Runtime on the CPU,
letterbox and NMS included. In the pipeline it runs on every frame, and the boxes passed on are
the synthetic frame's labelled people (an untrained network finds nobody, which would leave the
distance, localization and tracking stages idle). The camera is the synthetic renderer with its
frames rendered beforehand and played at a rate well above the detector's, so capture costs what
a camera's DMA does and the detector never waits long for a new frame; every processed frame is
signed and sent over real UDP. The drone fix runs as deployed, in its most expensive steady state:
the vehicle reports itself 3 m above the pad every frame (a PANODOCK_LANDING_STATE) and is never
seen there, so every frame is searched in the full window around the report
(``drone_fix_pixels_per_frame``).

``detector_fps`` is the same ``detect`` call in a tight loop on the same frames and
``pipeline_fps`` the frames sent per second by the running pipeline, measured in alternating
windows (the pipeline's detector waits while the raw loop runs) so that a drifting machine load
hits both alike; ``ratio`` is their quotient; with ``--web`` every round adds a window with the
operator page served and one viewer connected (:mod:`panodock.harness.bench.web_viewer`; the order
of the two pipeline windows alternates between rounds): ``pipeline_fps_web`` and ``web_ratio``
(``pipeline_fps_web / pipeline_fps``), ``web_ratio_per_cpu_second`` (the same per second of the
process's CPU time) and what the viewer got; latencies run from capture to the send call returning,
for frames captured inside the pipeline windows. ``ratio_per_cpu_second`` compares frames per
second of the process's CPU time instead, which a busy shared machine disturbs less (what the
pipeline costs beyond the detector, per frame).
"""

from __future__ import annotations

import argparse
import socket
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from ground.pipeline.types import CameraFrame, DetectedBox


class _GatedNetworkThenLabels:
    """Runs the real detector on the frame, then reports the frame's labelled people.

    While the gate is closed it waits before starting (the benchmark measures the raw detector then).
    """

    name = "yolo+labels"

    def __init__(self, yolo: Any) -> None:
        from ground.pipeline.detectors import OracleDetector

        self.yolo = yolo
        self.oracle = OracleDetector()
        self.gate = threading.Event()
        self.gate.set()
        self.idle = threading.Event()

    def detect(self, frame: CameraFrame) -> list[DetectedBox]:
        if not self.gate.is_set():
            self.idle.set()
            self.gate.wait()
            self.idle.clear()
        self.yolo.detect(frame)
        return self.oracle.detect(frame)


def _raw_for(yolo: Any, frames: list[CameraFrame], seconds: float) -> tuple[int, float, float]:
    """(calls, elapsed, process CPU seconds) of ``detect`` in a tight loop for about ``seconds``."""
    t0, c0 = time.perf_counter(), time.process_time()
    n = 0
    while True:
        yolo.detect(frames[n % len(frames)])
        n += 1
        elapsed = time.perf_counter() - t0
        if elapsed >= seconds:
            return n, elapsed, time.process_time() - c0


def _rate_in(sent: list[tuple[float, float]], windows: list[tuple[float, float]]) -> tuple[float, list[float]]:
    """Frames sent per second inside ``windows`` (all together, and per window)."""
    rounds = [sum(1 for _c, t in sent if b <= t < e) / (e - b) for b, e in windows]
    total = sum(e - b for b, e in windows)
    return (sum(r * (e - b) for r, (b, e) in zip(rounds, windows)) / total if total else 0.0), rounds


def run(args: argparse.Namespace) -> dict[str, Any]:
    from ground.broadcaster import PadBroadcaster
    from ground.drone_fix.fixer import DroneFixer
    from ground.detector.inference.backends import BackendDetector, OnnxBackend
    from ground.detector.inference.export import export_onnx
    from ground.detector.model.model import build_model
    from ground.distance import load_default_model
    from ground.parameters import GROUND_COMPONENT_ID, GROUND_PARAMS
    from ground.pipeline.detectors import CircleCrop, YoloDetector
    from ground.pipeline.runner import GroundPipeline, PipelineParts
    from ground.pipeline.sources import SyntheticSource
    from ground.pipeline.stages import FrameProcessor
    from ground.tracking import PersonTracker
    from panodock.link import MavLink
    from panodock.params import ParamStore
    from panodock.signing import SigningConfig

    quick = bool(getattr(args, "quick", False))
    with_web = bool(getattr(args, "web", False))
    seed = int(getattr(args, "seed", 0))
    size = 320 if quick else 640
    rounds, raw_s, pipe_s, settle_s = (3, 1.5, 2.0, 0.3) if quick else (6, 3.0, 4.0, 0.5)

    import torch

    torch.manual_seed(seed)
    model = build_model("yolov7-tiny", num_classes=1)
    folder = Path(tempfile.mkdtemp(prefix="panodock-bench-"))
    onnx_path = export_onnx(model, folder / "yolov7-tiny.onnx", image_size=size)
    bank = SyntheticSource(seed=seed, size=(size, size), people=(2, 4), prerender=24, realtime=False, loop=True)
    frames = [bank.read() for _ in range(24)]
    camera = bank.camera
    yolo = YoloDetector(BackendDetector(OnnxBackend(onnx_path), input_size=size),
                        crop=CircleCrop.for_camera(camera), name="yolo/onnx")
    _raw_for(yolo, frames, 0.5)  # warm up
    n, elapsed, _ = _raw_for(yolo, frames, 1.0)
    first_rate = n / elapsed

    store = ParamStore(GROUND_PARAMS)
    store.set("PDG_PUB_RATE", 60.0, persist=False)
    store.set("PDG_LINK_BUDGET", 100000.0, persist=False)
    store.set("PDG_CAM_YAW", float(np.degrees(camera.yaw_rad)), persist=False)
    raw_calls, raw_time, raw_cpu, pipe_cpu = 0, 0.0, 0.0, 0.0
    raw_rounds: list[float] = []
    pipe_frames, pipe_time = 0, 0.0
    latencies: list[float] = []
    persons: list[int] = []
    windows: list[tuple[float, float]] = []
    web_windows: list[tuple[float, float]] = []
    viewer = None
    web_cpu = 0.0
    sent: list[tuple[float, float]] = []  # (capture time, sent time)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sink:
        sink.bind(("127.0.0.1", 0))
        port = sink.getsockname()[1]
        link = MavLink(f"udpout:127.0.0.1:{port}", source_system=200, source_component=GROUND_COMPONENT_ID,
                       signing=SigningConfig(bytes(range(32))))
        camera_fps = min(1000.0, max(120.0, 16.0 * first_rate))
        source = SyntheticSource(seed=seed, size=(size, size), people=(2, 4), prerender=24, fps=camera_fps,
                                 realtime=True, loop=True)
        broadcaster = PadBroadcaster(link, pad_id=1, budget_bytes_per_s=100000.0, max_rate_hz=60.0)
        gated = _GatedNetworkThenLabels(yolo)
        processor = FrameProcessor(gated, load_default_model(), camera, PersonTracker(), base_camera=camera)
        fixer = DroneFixer()
        pipeline = GroundPipeline(PipelineParts(source, processor, store, link, broadcaster, drone_fixer=fixer))

        def on_frame(pf: Any) -> None:
            fixer.observe_vehicle(0.5, -0.5, -3.0, time.monotonic())  # reported, never seen: searched each frame
            sent.append((pf.capture_time, time.monotonic()))
            persons.append(len(pf.persons))

        pipeline.on_frame.append(on_frame)
        if with_web:
            from panodock.harness.bench.web_viewer import BenchViewer

            viewer = BenchViewer(pipeline)
        pipeline.start()
        try:
            for k in range(rounds):
                gated.gate.clear()
                gated.idle.wait(5.0)
                calls, took, cpu = _raw_for(yolo, frames, raw_s)
                raw_calls, raw_time, raw_cpu = raw_calls + calls, raw_time + took, raw_cpu + cpu
                raw_rounds.append(calls / took)
                gated.gate.set()
                for web_on in ((False, True) if k % 2 == 0 else (True, False)) if viewer else (False,):
                    if viewer is not None and web_on:
                        viewer.on()
                    elif viewer is not None:
                        viewer.off()
                    time.sleep(settle_s)
                    begin, cpu0 = time.monotonic(), time.process_time()
                    time.sleep(pipe_s)
                    (web_windows if web_on else windows).append((begin, time.monotonic()))
                    if web_on:
                        web_cpu += time.process_time() - cpu0
                    else:
                        pipe_cpu += time.process_time() - cpu0
                if viewer is not None:
                    viewer.off()  # the raw detector's window runs without the page
        finally:
            pipeline.stop()
            if viewer is not None:
                viewer.close()
            link.close()
    web_fps, web_rounds = _rate_in(sent, web_windows)
    pipe_rounds: list[float] = []
    for begin, end in windows:
        inside = [(c, t) for c, t in sent if begin <= t < end]
        pipe_rounds.append(len(inside) / (end - begin))
        pipe_frames += len(inside)
        pipe_time += end - begin
        latencies.extend(t - c for c, t in inside if c >= begin - settle_s)
    detector_fps = raw_calls / raw_time if raw_time else 0.0
    pipeline_fps = pipe_frames / pipe_time if pipe_time else 0.0
    lat = np.array(latencies) * 1000.0
    per_cpu_raw = raw_calls / raw_cpu if raw_cpu else 0.0
    per_cpu_pipe = pipe_frames / pipe_cpu if pipe_cpu else 0.0
    web = {} if viewer is None else {
        "pipeline_fps_web": web_fps, "web_ratio": web_fps / pipeline_fps if pipeline_fps else 0.0,
        # frames per second of the process's CPU time, with the page against without it
        "web_ratio_per_cpu_second": (web_fps * sum(e - b for b, e in web_windows) / web_cpu) / per_cpu_pipe
        if web_cpu and per_cpu_pipe else 0.0,
        "pipeline_fps_web_per_round": [round(r, 2) for r in web_rounds],
        "web_viewer": {"pictures": viewer.pictures, "states": viewer.states, "picture_bytes": viewer.picture_bytes,
                       "pictures_per_s": viewer.pictures / sum(e - b for b, e in web_windows) if web_windows else 0.0,
                       "view_hz": 10.0, "lingered": viewer.lingered, "encoded": next(iter(viewer.server.feeds.values())).frames_encoded}}
    return {
        **web,
        "pipeline_fps": pipeline_fps,
        "detector_fps": detector_fps,
        "ratio": pipeline_fps / detector_fps if detector_fps else 0.0,
        "latency_p50_ms": float(np.percentile(lat, 50)) if lat.size else None,
        "latency_p99_ms": float(np.percentile(lat, 99)) if lat.size else None,
        "ratio_per_cpu_second": per_cpu_pipe / per_cpu_raw if per_cpu_raw else 0.0,
        "rounds": rounds,
        "detector_fps_per_round": [round(r, 2) for r in raw_rounds],
        "pipeline_fps_per_round": [round(r, 2) for r in pipe_rounds],
        "frames_sent": broadcaster.frames_sent,
        "frames_replaced": pipeline.stats.replaced,
        "handoff_dropped": pipeline.stats.handoff_dropped,
        "persons_per_frame": float(np.mean(persons)) if persons else 0.0,
        "drone_fix_searches": fixer.stats.searched,
        "drone_fix_pixels_per_frame": fixer.stats.searched_pixels / max(fixer.stats.frames, 1),
        "camera_fps": camera_fps,
        "model": "yolov7-tiny (untrained weights)",
        "backend": "onnxruntime-cpu",
        "input_size": size,
        "quick": quick,
    }
