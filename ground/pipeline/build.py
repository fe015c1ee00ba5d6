"""Assembling a pipeline from a configuration: source, calibration, detector, distance model, links.

Problems that leave the pad able to run but not to see (no detector weights, an unreadable distance
model, an invalid calibration file) do not stop it: they are reported, and the pad status carries
them (unhealthy or degraded) so the drone treats the feed as unknown. Problems that make running
pointless (a camera that cannot be opened, a link that cannot be bound, signing without a key) raise
:class:`BuildError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ground.broadcaster import PadBroadcaster
from ground.drone_fix.fixer import DroneFixer
from ground.calibration import Calibration, read_calibration
from ground.distance.geometric import HeightPriorEstimator
from ground.parameters import GROUND_COMPONENT_ID
from ground.pipeline.annotate import AnnotatedVideo
from ground.pipeline.detectors import DetectorUnavailable, OracleDetector, build_yolo_detector
from ground.pipeline.runner import GroundPipeline, PipelineParts
from ground.pipeline.settings import PipelineSettings
from ground.pipeline.sources import FrameSource, SourceError, SyntheticSource, open_source
from ground.pipeline.stages import FrameProcessor
from ground.pipeline.types import DistanceEstimator, FrameDetector
from ground.tracking import PersonTracker
from panodock.clock import Clock
from panodock.fisheye import FisheyeCamera
from panodock.link import LinkError, MavLink
from panodock.params import ParamStore
from panodock.signing import SigningConfig

DETECTORS = ("auto", "yolo", "oracle", "none")


class BuildError(RuntimeError):
    """The pipeline cannot run with this configuration (the message says why)."""


@dataclass(frozen=True)
class GroundConfig:
    source: str = "synthetic"
    link_url: str | None = None
    key: bytes | None = None
    detector: str = "auto"
    weights: Path | None = None
    backend: str = "onnx"
    device: str = "cpu"
    threads: int | None = None
    distance_model: Path | None = None  # None: the shipped model
    calibration: Path | None = None
    mqtt_url: str | None = None
    video: Path | None = None
    trajectory: Path | None = None
    realtime: bool = True
    fps: float | None = None
    size: tuple[int, int] | None = None
    oracle_miss_rate: float = 0.0
    oracle_box_noise: float = 0.0
    seed: int = 0
    extra_problems: tuple[str, ...] = field(default_factory=tuple)


def load_distance(path: Path | None, settings: PipelineSettings) -> tuple[DistanceEstimator, str | None]:
    """The distance model, or the height prior and the reason the model could not be used."""
    from ground.distance.model import DEFAULT_MODEL, DistanceModel, DistanceModelError

    try:
        return DistanceModel.load(path or DEFAULT_MODEL), None
    except (DistanceModelError, ImportError, OSError) as exc:
        return HeightPriorEstimator(camera_height_m=settings.camera_height_m), f"distance model: {exc}"


def build_pipeline(config: GroundConfig, store: ParamStore, *, clock: Clock | None = None) -> GroundPipeline:
    problems: list[str] = list(config.extra_problems)
    settings = PipelineSettings.from_store(store)
    if config.detector not in DETECTORS:
        raise BuildError(f"unknown detector {config.detector!r}; expected one of {DETECTORS}")
    if config.link_url and settings.signing and config.key is None:
        raise BuildError("PDG_SIGNING = 1 needs a signing key (--key FILE), or set it to 0 for testing")
    try:
        source = open_source(config.source, clock=clock, realtime=config.realtime, fps=config.fps, size=config.size)
    except (SourceError, ValueError) as exc:
        raise BuildError(str(exc)) from None
    base, calibration_ok = _base_camera(config, source, problems)
    width, height = (base.width, base.height) if base is not None else source.size
    if width <= 0 or height <= 0:
        raise BuildError(f"{source.name}: the frame size is unknown; give a calibration file or --size")
    if base is not None:
        store.set("PDG_CAM_YAW", round(math.degrees(base.yaw_rad), 4), persist=False)
        settings = PipelineSettings.from_store(store)
    try:
        camera = settings.camera(width, height, base)
    except ValueError as exc:
        raise BuildError(str(exc)) from None

    kind = config.detector
    if kind == "auto":
        kind = "yolo" if config.weights is not None else ("oracle" if isinstance(source, SyntheticSource) else "none")
    detector = _detector(kind, config, settings, camera, source, problems)
    distance, distance_problem = load_distance(config.distance_model, settings)
    if distance_problem:
        problems.append(distance_problem + " (height prior in use)")
    processor = FrameProcessor(detector, distance, camera, PersonTracker(settings.tracker_config),
                               conf_threshold=settings.conf_threshold, base_camera=base)
    link, broadcaster = _pad_link(config, store, settings, processor.calibration)
    mqtt = None
    if config.mqtt_url:
        from ground.mqtt import MqttBridge

        try:
            mqtt = MqttBridge(config.mqtt_url, settings.pad_id).start()
        except ValueError as exc:
            raise BuildError(str(exc)) from None
    video = AnnotatedVideo(config.video, fps=config.fps or 15.0) if config.video else None
    parts = PipelineParts(source, processor, store, link, broadcaster, mqtt, video, config.trajectory,
                          detector is not None, distance_problem is None, calibration_ok, kind == "oracle",
                          tuple(problems), DroneFixer(settings.fixer_config))
    return GroundPipeline(parts, clock=clock)


def _base_camera(config: GroundConfig, source: FrameSource,
                 problems: list[str]) -> tuple[FisheyeCamera | None, bool]:
    """The calibration the parameters override (the file's, else the source's), and whether the
    calibration file (if one was given) could be used."""
    if config.calibration is None:
        return source.camera, True
    try:
        return read_calibration(config.calibration), True
    except ValueError as exc:
        problems.append(f"calibration: {exc}; defaults in use")
        return source.camera, False


def _detector(kind: str, config: GroundConfig, settings: PipelineSettings, camera: FisheyeCamera,
              source: FrameSource, problems: list[str]) -> FrameDetector | None:
    """The detector of ``kind`` (auto resolved), or None with the reason added to ``problems``."""
    if kind == "oracle":
        if not isinstance(source, SyntheticSource):
            raise BuildError("the oracle detector needs the synthetic source (it reads the renderer's labels)")
        return OracleDetector(miss_rate=config.oracle_miss_rate, box_noise=config.oracle_box_noise, seed=config.seed)
    if kind != "yolo":
        problems.append("detector: none configured")
        return None
    if config.weights is None:
        problems.append("detector: no weights given (--weights)")
        return None
    try:
        return build_yolo_detector(config.weights, backend=config.backend, input_size=settings.input_size,
                                   conf_threshold=settings.conf_threshold, iou_threshold=settings.iou_threshold,
                                   camera=camera, device=config.device, threads=config.threads)
    except DetectorUnavailable as exc:
        problems.append(f"detector: {exc}")
        return None


def _pad_link(config: GroundConfig, store: ParamStore, settings: PipelineSettings,
              calibration: Calibration) -> tuple[MavLink | None, PadBroadcaster | None]:
    """The pad link and its sender (none without ``link_url``)."""
    if not config.link_url:
        return None, None
    signing = SigningConfig(config.key) if settings.signing and config.key is not None else None
    try:
        link = MavLink(config.link_url, source_system=int(store.get("PDG_SYSID")),
                       source_component=GROUND_COMPONENT_ID, signing=signing)
    except LinkError as exc:
        raise BuildError(str(exc)) from None
    broadcaster = PadBroadcaster(link, pad_id=settings.pad_id, budget_bytes_per_s=settings.link_budget,
                                 max_rate_hz=settings.pub_rate_hz, calibration=calibration, range_m=settings.range_m)
    return link, broadcaster
