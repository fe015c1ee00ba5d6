"""The closed loop's ``camera`` perception: render the world's true people and run the pipeline on it.

:class:`CameraPerception` has the interface of :meth:`panodock.harness.sim.pad_world.PadWorld.perceive`
(``perceive(t) -> tuple[PadPerson, ...]``): for the frame captured at ``t - latency`` it places
every person of the scenario where the world says they are, renders the fisheye frame with the
synthetic renderer, and runs the real stages on it: a detector (the oracle by default, with the
scenario's miss rate and a little box noise; ``"yolo"``, the shipped YOLOv7-tiny through ONNX
Runtime; or any :class:`~ground.pipeline.types.FrameDetector`),
the circle filter, the distance model, eq. 2 through the calibration and yaw, and the tracker with
the scenario's hold time. What the drone then gets has the pipeline's own errors (box geometry,
distance regression, occlusion, people leaving the frame), not a noise model's.

Used in place of ``world.perceive`` by ``panodock sim --perception camera``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from ground.pipeline.detectors import SHIPPED_DETECTOR, SHIPPED_INPUT_SIZE, OracleDetector, build_yolo_detector
from ground.pipeline.stages import FrameProcessor
from ground.pipeline.types import CameraFrame, DistanceEstimator, FrameDetector, ProcessedFrame
from ground.synth.paths import Track
from ground.synth.renderer import RecordingRenderer
from ground.synth.scene import plan_recording
from ground.tracking import PersonTracker, TrackerConfig
from panodock.persons_codec import PadPerson

_WALKING_SPEED = 0.15  # m/s: slower than this the person is drawn standing
_STRIDE_HZ = 1.8


class CameraPerception:
    """``perceive(t)`` through rendered frames and the ground pipeline's stages (see module doc).

    Parameters
    ----------
    world
        A :class:`panodock.harness.sim.pad_world.PadWorld` (its ``truth``, ``perception`` and scenario).
    size
        Rendered frame size; smaller renders faster (the features are scale-free).
    detector
        ``"oracle"`` (the default: an :class:`OracleDetector` with the scenario's miss rate),
        ``"yolo"`` (the shipped network, :data:`~ground.pipeline.detectors.SHIPPED_DETECTOR`), or a
        :class:`~ground.pipeline.types.FrameDetector`.
    distance
        Defaults to the shipped distance model.
    rate_hz
        Process at most this many frames per second of world time; calls in between return the
        newest result again (a pipeline slower than the loop asks). None: every call.
    """

    def __init__(self, world: Any, *, seed: int = 0, size: tuple[int, int] = (480, 480), kind: str = "outdoor",
                 detector: FrameDetector | str = "oracle", distance: DistanceEstimator | None = None,
                 box_noise: float = 0.02, gate_m: float = 1.5, rate_hz: float | None = None) -> None:
        if rate_hz is not None and rate_hz <= 0:
            raise ValueError(f"rate must be positive, got {rate_hz}")
        self.period = 0.0 if rate_hz is None else 1.0 / rate_hz
        self.world = world
        cfg = world.perception
        people = list(world.scenario.people)
        self.plan = plan_recording(f"sim-camera{seed}", seed, 1, size=size, kind=kind,
                                   people=(len(people), len(people)), distractors=False)
        self.camera = self.plan.camera
        self._renderer = RecordingRenderer(self.plan)
        self._ids = [p.id for p in people]
        self._heading = [0.0] * len(people)
        self._travelled = [0.0] * len(people)
        self._last_t: float | None = None
        self._seq = 0
        if distance is None:
            from ground.distance import load_default_model

            distance = load_default_model()
        if detector == "oracle":
            detector = OracleDetector(miss_rate=cfg.miss_rate, box_noise=box_noise, seed=seed)
        elif detector == "yolo":
            detector = build_yolo_detector(SHIPPED_DETECTOR, backend="onnx", input_size=SHIPPED_INPUT_SIZE,
                                           camera=self.camera, threads=1)
        elif isinstance(detector, str):
            raise ValueError(f"detector must be 'oracle', 'yolo' or a FrameDetector, not {detector!r}")
        self.processor = FrameProcessor(
            detector, distance, self.camera,
            PersonTracker(TrackerConfig(hold_s=cfg.track_hold_s, gate_m=gate_m)), conf_threshold=0.0)
        self.last: ProcessedFrame | None = None

    def _tracks(self, t: float) -> tuple[Track, ...]:
        world = self.world
        dt = 0.0 if self._last_t is None else max(0.0, t - self._last_t)
        self._last_t = t
        truth = {pid: (n, e) for pid, n, e in world.truth(t)}
        out = []
        for k, person in enumerate(world.scenario.people):
            north, east = truth[person.id]
            start = world.trigger_time(person.start_on)
            vn, ve = person.velocity(None if start is None else t - start)
            speed = math.hypot(vn, ve)
            if speed > 1e-6:
                self._heading[k] = math.atan2(ve, vn)
            self._travelled[k] += speed * dt
            walking = speed >= _WALKING_SPEED
            phase = 2 * math.pi * self._travelled[k] * _STRIDE_HZ / max(speed, 1.0) if walking else 0.0
            spec_id = self.plan.people[k].track_id
            out.append(Track(spec_id, np.array([t]), np.array([north]), np.array([east]),
                             np.array([self._heading[k]]), ("walking" if walking else "standing",),
                             np.array([phase]), np.array([speed])))
        return tuple(out)

    def render(self, t: float) -> CameraFrame:
        """The frame the pad's camera takes at world time ``t``."""
        self._renderer.plan = replace(self.plan, tracks=self._tracks(t), times=np.array([t]))
        rendered = self._renderer.render(0)
        frame = CameraFrame(self._seq, t, rendered.image, rendered.people, self.camera)
        self._seq += 1
        return frame

    def perceive(self, t: float) -> tuple[PadPerson, ...]:
        """What the pad reports for the frame captured at ``t - latency`` (as ``PadWorld.perceive``)."""
        if self.last is not None and self.period and t - self.last.done_time < self.period - 1e-9:
            return self.last.persons
        captured = t - self.world.perception.latency_s
        frame = self.render(captured)
        boxes = self.processor.detect(frame)
        self.last = self.processor.localize(frame, boxes, detected_time=t, now=t)
        return self.last.persons
