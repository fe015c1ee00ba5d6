"""The running pipeline: three threads that overlap capture, inference and sending.

::

    capture thread ──LatestSlot──► detect thread ──BoundedHandoff(4)──► send thread
    (source.read, stamps             (circle crop, detector,             (distance, eq. 2, tracking,
     capture time)                    confidence and circle filter)       broadcast, MQTT, status and
                                                                           heartbeat at 1 Hz and on
                                                                           change, parameters, landing
                                                                           state, drone fix, video)

The detect thread always takes the newest frame (older unread ones are replaced and counted); the
send thread gets every detection result unless it falls four behind (then the oldest is dropped and
counted). Nothing queues without bound. The drone fix (:mod:`ground.drone_fix.fixer`) runs on the
send thread after the persons are sent: a beacon search in a window around where the vehicle's
PANODOCK_LANDING_STATE puts it, sent as PANODOCK_DRONE_FIX stamped with the frame's capture time. Every processed frame is broadcast, an empty one too; the
status is judged by :mod:`ground.pipeline.health` from what the threads observe, so a camera that
stops delivering turns the status unhealthy within the stall timeout even while the capture thread
is stuck in a read.
"""

from __future__ import annotations

import csv
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ground.broadcaster import PadBroadcaster, PadHealth
from ground.drone_fix.fixer import DroneFixer
from ground.pipeline.annotate import AnnotatedVideo
from ground.pipeline.health import Observation, RateMeter, judge
from ground.pipeline.settings import PipelineSettings
from ground.pipeline.slots import BoundedHandoff, LatestSlot
from ground.pipeline.sources import FrameSource
from ground.pipeline.stages import FrameProcessor
from ground.pipeline.types import CameraFrame, DetectedBox, ProcessedFrame
from panodock.clock import Clock, RealClock
from panodock.dialect import mavlink
from panodock.drone_fix_codec import FLAG_SIMULATED
from panodock.link import MavLink
from panodock.params import ParamStore
from panodock.params.protocol import ParamProtocol

STATUS_PERIOD_S = 1.0
_CONSECUTIVE_DETECTOR_ERRORS = 10


@dataclass
class PipelineStats:
    captured: int = 0
    replaced: int = 0  # frames the detector never saw because a newer one came
    processed: int = 0
    handoff_dropped: int = 0
    source_errors: int = 0
    detector_errors: int = 0
    last_error: str = ""
    statuses_sent: int = 0
    latencies_s: deque[float] = field(default_factory=lambda: deque(maxlen=20000))  # capture -> sent

    def as_dict(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k != "latencies_s"}


@dataclass
class PipelineParts:
    """What the pipeline runs with (assembled by :func:`ground.pipeline.build.build_pipeline`)."""

    source: FrameSource
    processor: FrameProcessor
    store: ParamStore
    link: MavLink | None = None
    broadcaster: PadBroadcaster | None = None
    mqtt: Any = None  # ground.mqtt.MqttBridge
    video: AnnotatedVideo | None = None
    trajectory_path: Path | None = None
    detector_ok: bool = True
    distance_ok: bool = True
    calibration_ok: bool = True
    simulated: bool = False
    problems: tuple[str, ...] = ()
    drone_fixer: DroneFixer | None = None


class GroundPipeline:
    def __init__(self, parts: PipelineParts, *, clock: Clock | None = None) -> None:
        self.parts = parts
        self.clock = clock or RealClock()
        self.stats = PipelineStats()
        self.settings = PipelineSettings.from_store(parts.store)
        self.health = PadHealth(health=mavlink.PANODOCK_PAD_HEALTH_UNKNOWN)
        self.on_frame: list[Callable[[ProcessedFrame], None]] = []
        self.on_status: list[Callable[[PadHealth], None]] = []
        # the frame with its result (e.g. for a picture); called on the send thread: must only hand off
        self.on_camera: list[Callable[[CameraFrame, ProcessedFrame], None]] = []
        self.on_landing_state: list[Callable[[Any], None]] = []  # each PANODOCK_LANDING_STATE received
        self.landing_state: Any = None
        self.source_ended = threading.Event()
        self._frames: LatestSlot[CameraFrame] = LatestSlot()
        self._results: BoundedHandoff[tuple[CameraFrame, list[DetectedBox], float]] = BoundedHandoff(4)
        self._stop = threading.Event()
        self._dirty = threading.Event()
        self._rate = RateMeter(1.0)
        self._started_at = 0.0
        self._last_frame_at: float | None = None
        self._first_processed_at: float | None = None
        self._last_latency_s = 0.0
        self._consecutive_errors = 0
        self._protocol = (ParamProtocol(parts.store, system_id=parts.link.source_system,
                                        component_id=parts.link.source_component) if parts.link else None)
        self._traj_file = None
        self._traj = None
        parts.store.on_change.append(lambda _name, _value: self._dirty.set())
        self._threads = [threading.Thread(target=self._capture_loop, name="ground-capture", daemon=True),
                         threading.Thread(target=self._detect_loop, name="ground-detect", daemon=True),
                         threading.Thread(target=self._send_loop, name="ground-send", daemon=True)]

    # -- lifecycle -------------------------------------------------------------------------------
    def start(self) -> GroundPipeline:
        self._started_at = self.clock.now()
        self._apply_settings()
        if self.parts.trajectory_path is not None:
            self.parts.trajectory_path.parent.mkdir(parents=True, exist_ok=True)
            self._traj_file = self.parts.trajectory_path.open("w", newline="")
            self._traj = csv.writer(self._traj_file)
            self._traj.writerow(["t", "id", "x", "y"])
        for thread in self._threads:
            thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._frames.close()
        self._results.close()
        for thread in self._threads[1:]:
            thread.join(timeout=5.0)
        self._threads[0].join(timeout=1.0)  # a capture thread stuck in a read is a daemon
        try:
            self.parts.source.close()
        except Exception:  # noqa: BLE001 - closing a broken device must not mask the stop
            pass
        if self.parts.video is not None:
            self.parts.video.close()
        if self._traj_file is not None:
            self._traj_file.close()

    def run(self, *, duration_s: float | None = None, max_frames: int | None = None,
            stop_requested: Callable[[], bool] = lambda: False) -> PipelineStats:
        """Start, run until the source ends (and is drained), a limit is reached or a stop is asked."""
        self.start()
        try:
            while not stop_requested():
                if duration_s is not None and self.clock.now() - self._started_at >= duration_s:
                    break
                if max_frames is not None and self.stats.processed >= max_frames:
                    break
                if self.source_ended.is_set() and self._frames_idle():
                    break
                time.sleep(0.02)
        finally:
            self.stop()
        return self.stats

    def _frames_idle(self) -> bool:
        return self.stats.processed + self.stats.replaced + self.stats.handoff_dropped + \
            self.stats.detector_errors >= self.stats.captured and len(self._results) == 0

    # -- settings --------------------------------------------------------------------------------
    def _apply_settings(self) -> None:
        """Read the ``PDG_*`` parameters again; the stages and the sender each take what they use."""
        self.settings = PipelineSettings.from_store(self.parts.store)
        self.parts.processor.apply(self.settings)
        if self.parts.drone_fixer is not None:
            self.parts.drone_fixer.config = self.settings.fixer_config
        if self.parts.broadcaster is not None:
            self.parts.broadcaster.apply(self.settings, calibration=self.parts.processor.calibration)

    # -- threads ---------------------------------------------------------------------------------
    def _capture_loop(self) -> None:
        source = self.parts.source
        while not self._stop.is_set():
            try:
                frame = source.read()
            except Exception as exc:  # noqa: BLE001 - a camera error is a health fault, not a crash
                self.stats.source_errors += 1
                self.stats.last_error = f"camera: {exc}"
                time.sleep(0.1)
                continue
            if frame is None:
                self.source_ended.set()
                return
            self._last_frame_at = frame.capture_time
            self.stats.captured += 1
            self._frames.put(frame)
            self.stats.replaced = self._frames.replaced

    def _detect_loop(self) -> None:
        proc = self.parts.processor
        while not self._stop.is_set():
            frame = self._frames.get(timeout=0.1)
            if frame is None:
                continue
            try:
                boxes = proc.detect(frame)
            except Exception as exc:  # noqa: BLE001 - counted; many in a row = model unusable
                self.stats.detector_errors += 1
                self.stats.last_error = f"detector: {exc}"
                self._consecutive_errors += 1
                continue
            self._consecutive_errors = 0
            before = self._results.dropped
            self._results.put((frame, boxes, self.clock.now()))
            self.stats.handoff_dropped += self._results.dropped - before

    def _send_loop(self) -> None:
        next_status = self.clock.now()
        last_health = None
        while not self._stop.is_set():
            item = self._results.get(timeout=0.02)
            if self._dirty.is_set():
                self._dirty.clear()
                self._apply_settings()
            if item is not None:
                self._publish(*item)
            self._read_link()
            now = self.clock.now()
            health = self._judge(now)
            if now >= next_status or health.health != last_health:
                self._send_status(health, now)
                last_health = health.health
                next_status = now + STATUS_PERIOD_S

    def _publish(self, frame: CameraFrame, boxes: list[DetectedBox], detected_time: float) -> None:
        proc = self.parts.processor
        done = self.clock.now()
        processed = proc.localize(frame, boxes, detected_time=detected_time, now=done)
        b = self.parts.broadcaster
        boot_ms = int((done - self._started_at) * 1000)
        if b is not None:
            b.publish(processed.persons, now=done, capture_time=frame.capture_time, time_boot_ms=boot_ms)
        self._fix_drone(frame)
        sent = self.clock.now()
        self.stats.processed += 1
        self.stats.latencies_s.append(sent - frame.capture_time)
        self._last_latency_s = sent - frame.capture_time
        self._rate.add(sent)
        if self._first_processed_at is None:
            self._first_processed_at = sent
        if self.parts.mqtt is not None:
            from ground.mqtt import persons_payload

            self.parts.mqtt.publish_persons(persons_payload(self.settings.pad_id, processed.persons,
                                                            frame_seq=processed.seq,
                                                            latency_ms=int(processed.latency_s * 1000)))
        if self._traj is not None:
            t = frame.capture_time - self._started_at
            for person in processed.persons:
                self._traj.writerow([f"{t:.4f}", person.track_id, f"{person.north:.4f}", f"{person.east:.4f}"])
        if self.parts.video is not None:
            self.parts.video.write(frame.image, processed, proc.camera)
        for callback in list(self.on_frame):
            callback(processed)
        for view in list(self.on_camera):
            view(frame, processed)

    def _fix_drone(self, frame: CameraFrame) -> None:
        fixer, b = self.parts.drone_fixer, self.parts.broadcaster
        if fixer is None or not self.settings.fix_enabled:
            return
        result = fixer.process(frame.image, self.parts.processor.camera, t=frame.capture_time, frame_seq=frame.seq,
                               time_boot_ms=int((frame.capture_time - self._started_at) * 1000),
                               pad_id=self.settings.pad_id, flags=FLAG_SIMULATED if self.parts.simulated else 0)
        if result is not None and b is not None:
            b.publish_fix(result.fix, now=self.clock.now(), capture_time=frame.capture_time)

    def _read_link(self) -> None:
        link = self.parts.link
        if link is None:
            return
        for msg in link.poll():
            kind = msg.get_type()
            if kind == "TIMESYNC" and self.parts.broadcaster is not None:
                self.parts.broadcaster.answer_timesync(msg, pad_time_s=self.clock.now() - self._started_at)
            elif kind == "PANODOCK_LANDING_STATE":
                self.landing_state = msg
                for callback in list(self.on_landing_state):
                    callback(msg)
                if self.parts.drone_fixer is not None:
                    self.parts.drone_fixer.observe_vehicle(msg.vehicle_north, msg.vehicle_east, msg.vehicle_down,
                                                           self.clock.now())
                if self.parts.mqtt is not None:
                    from ground.mqtt import landing_state_payload

                    self.parts.mqtt.publish_landing_state(landing_state_payload(self.settings.pad_id, msg))
            elif self._protocol is not None and kind.startswith("PARAM_"):
                for reply in self._protocol.handle(msg):
                    link.send(reply)

    def _judge(self, now: float) -> PadHealth:
        s = self.settings
        detector_ok = self.parts.detector_ok and self._consecutive_errors < _CONSECUTIVE_DETECTOR_ERRORS
        return judge(Observation(now, self._started_at, self._last_frame_at, self._first_processed_at,
                                 self._rate.rate(now), self._last_latency_s, detector_ok, self.parts.distance_ok,
                                 self.parts.calibration_ok, self.parts.simulated), s.health_limits)

    def _send_status(self, health: PadHealth, now: float) -> None:
        self.health = health
        b = self.parts.broadcaster
        if b is not None:
            b.send_status(health, now=now, time_boot_ms=int((now - self._started_at) * 1000))
        if self.parts.link is not None:  # so that a GCS on the pad link finds the component
            state = (mavlink.MAV_STATE_ACTIVE if health.health == mavlink.PANODOCK_PAD_HEALTH_HEALTHY
                     else mavlink.MAV_STATE_CRITICAL if health.health == mavlink.PANODOCK_PAD_HEALTH_UNHEALTHY
                     else mavlink.MAV_STATE_STANDBY)
            self.parts.link.send(mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_CAMERA,
                                                                   mavlink.MAV_AUTOPILOT_INVALID, 0, 0, state, 3))
        self.stats.statuses_sent += 1
        if self.parts.mqtt is not None:
            from ground.mqtt import status_payload

            rate = b.sent_rate_hz(now) if b is not None else self._rate.rate(now)
            self.parts.mqtt.publish_status(status_payload(self.settings.pad_id, health, persons_rate_hz=rate))
        for callback in list(self.on_status):
            callback(health)
