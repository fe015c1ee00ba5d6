"""The running pipeline over real UDP with signing: every frame sent (empty ones too), a stalled
camera turned into an unhealthy status within its timeout, a missing model reported, parameters
served over MAVLink and applied while running (the calibration CRC and the byte budget follow them),
landing states forwarded, and the synthetic camera end to end."""

from __future__ import annotations

import json
import math
import threading
import time
import zlib

import numpy as np
import pytest

from ground.broadcaster import PadBroadcaster
from ground.parameters import GROUND_COMPONENT_ID, GROUND_PARAMS
from ground.pipeline.build import GroundConfig, build_pipeline
from ground.pipeline.runner import GroundPipeline, PipelineParts
from ground.pipeline.stages import FrameProcessor
from ground.pipeline.types import CameraFrame, DetectedBox
from ground.tracking import PersonTracker
from panodock.dialect import mavlink
from panodock.fisheye import FisheyeCamera
from panodock.link import MavLink
from panodock.params import ParamStore
from panodock.params.wire import decode_param_id
from panodock.persons_codec import FrameAssembler, PadPerson
from panodock.signing import SigningConfig

KEY = bytes(range(32))
CAM = FisheyeCamera.centred(320, 320)


class ScriptedSource:
    """``frames`` frames every ``period`` s, then a camera that hangs in its read."""

    name = "scripted"
    camera = None
    size = (320, 320)

    def __init__(self, frames: int, period: float = 0.04) -> None:
        self.frames, self.period = frames, period
        self.sent = 0
        self.hung = threading.Event()
        self._closed = threading.Event()

    def read(self):
        if self.sent >= self.frames:
            self.hung.set()
            self._closed.wait(10.0)
            return None
        time.sleep(self.period)
        frame = CameraFrame(self.sent, time.monotonic(), np.zeros((320, 320, 3), np.uint8))
        self.sent += 1
        return frame

    def close(self):
        self._closed.set()


class EveryOtherFrame:
    """A person north of the camera in even frames only."""

    name = "alternating"

    def detect(self, frame):
        return [DetectedBox(150, 20, 170, 60, 0.9)] if frame.seq % 2 == 0 else []


class Fixed:
    name = "fixed"

    def predict(self, boxes, camera):
        return np.full(len(boxes), 2.0)


class Receiver:
    """The air unit's end of the pad link: signed, decoding everything that arrives."""

    def __init__(self, port: int) -> None:
        self.link = MavLink(f"udpin:127.0.0.1:{port}", source_system=1, source_component=191,
                            signing=SigningConfig(KEY))
        self.assembler = FrameAssembler()
        self.frames, self.statuses, self.other = [], [], []

    def poll(self) -> None:
        for msg in self.link.poll():
            kind = msg.get_type()
            if kind == "PANODOCK_PERSONS":
                frame = self.assembler.add(msg, time.monotonic())
                if frame is not None:
                    self.frames.append(frame)
            elif kind == "PANODOCK_PAD_STATUS":
                self.statuses.append(msg)
            else:
                self.other.append(msg)

    def wait(self, predicate, timeout: float = 10.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.poll()
            if predicate():
                return True
            time.sleep(0.01)
        return False


def _pipeline(port: int, source, detector, *, store: ParamStore | None = None, detector_ok: bool = True):
    store = store or ParamStore(GROUND_PARAMS)
    store.set("PDG_STALL_TMO", 0.3, persist=False)
    store.set("PDG_MIN_RATE", 2.0, persist=False)
    store.set("PDG_PUB_RATE", 60.0, persist=False)  # the sender never skips a frame here
    link = MavLink(f"udpout:127.0.0.1:{port}", source_system=200, source_component=GROUND_COMPONENT_ID,
                   signing=SigningConfig(KEY))
    b = PadBroadcaster(link, pad_id=1, budget_bytes_per_s=100000.0, max_rate_hz=60.0)
    proc = FrameProcessor(detector, Fixed(), CAM, PersonTracker())
    parts = PipelineParts(source, proc, store, link, b, detector_ok=detector_ok)
    return GroundPipeline(parts), link


def test_every_frame_is_sent_and_a_stalled_camera_turns_the_status_unhealthy(udp_port):
    rx = Receiver(udp_port)
    source = ScriptedSource(frames=40, period=0.04)
    pipe, link = _pipeline(udp_port, source, EveryOtherFrame())
    link.send(mavlink.MAVLink_heartbeat_message(0, 0, 0, 0, 0, 3))  # nothing needed back; just open the path
    pipe.start()
    try:
        assert rx.wait(lambda: any(s.health == mavlink.PANODOCK_PAD_HEALTH_HEALTHY for s in rx.statuses))
        assert rx.wait(lambda: source.hung.is_set() and rx.statuses
                       and rx.statuses[-1].health == mavlink.PANODOCK_PAD_HEALTH_UNHEALTHY)
        rx.wait(lambda: len(rx.frames) >= pipe.parts.broadcaster.frames_sent, timeout=2.0)
    finally:
        pipe.stop()
        link.close()
    unhealthy = rx.statuses[-1]
    assert unhealthy.faults & mavlink.PANODOCK_PAD_FAULT_CAMERA_STALLED
    beats = [m.system_status for m in rx.other if m.get_type() == "HEARTBEAT"]
    assert mavlink.MAV_STATE_ACTIVE in beats and beats[-1] == mavlink.MAV_STATE_CRITICAL
    st = pipe.stats  # a frame is processed, or replaced by a newer one (counted): never queued
    assert st.processed + st.replaced + st.handoff_dropped == 40 and st.processed >= 30
    assert pipe.parts.broadcaster.frames_sent == st.processed
    assert len(rx.frames) == st.processed  # every processed frame went out ...
    counts = [f.persons for f in rx.frames]
    assert sum(1 for c in counts if not c) == 0  # ... and odd frames still carry the held track
    assert {p.track_id for c in counts for p in c} == {1}
    assert counts[0][0].north == pytest.approx(2.0, abs=0.05) and counts[0][0].east == pytest.approx(0.0, abs=0.05)
    last_frame_ms = rx.frames[-1].time_boot_ms
    first_bad = next(s for s in rx.statuses if s.health == mavlink.PANODOCK_PAD_HEALTH_UNHEALTHY)
    # the status flips within the stall timeout (0.3 s) of the last frame, plus the loop's slack
    assert 0.3 * 1000 - 50 <= first_bad.time_boot_ms - last_frame_ms <= 0.3 * 1000 + 400
    rx.link.close()


def test_no_detector_means_empty_frames_and_an_unhealthy_model_missing_status(udp_port):
    rx = Receiver(udp_port)
    pipe, link = _pipeline(udp_port, ScriptedSource(frames=15, period=0.05), None, detector_ok=False)
    pipe.start()
    try:
        assert rx.wait(lambda: len(rx.frames) >= 10 and rx.statuses)
    finally:
        pipe.stop()
        link.close()
        rx.link.close()
    assert all(f.persons == () for f in rx.frames)
    assert all(s.health == mavlink.PANODOCK_PAD_HEALTH_UNHEALTHY and s.faults & mavlink.PANODOCK_PAD_FAULT_MODEL_MISSING
               for s in rx.statuses)


def test_parameters_are_served_and_applied_and_landing_states_forwarded(udp_port):
    class FakeMqtt:
        def __init__(self):
            self.landing, self.status, self.persons = [], [], []

        def publish_landing_state(self, p):
            self.landing.append(p)

        def publish_status(self, p):
            self.status.append(p)

        def publish_persons(self, p):
            self.persons.append(p)

    rx = Receiver(udp_port)
    pipe, link = _pipeline(udp_port, ScriptedSource(frames=200, period=0.05), EveryOtherFrame())
    pipe.parts.mqtt = FakeMqtt()
    pipe.start()
    try:
        assert rx.wait(lambda: rx.frames)
        rx.link.send(mavlink.MAVLink_param_request_read_message(200, GROUND_COMPONENT_ID, b"PDG_PUB_RATE", -1))
        rx.link.send(mavlink.MAVLink_param_set_message(200, GROUND_COMPONENT_ID, b"PDG_CONF_THR", 0.95,
                                                       mavlink.MAV_PARAM_TYPE_REAL32))
        rx.link.send(mavlink.MAVLink_panodock_landing_state_message(
            1, 0.0, 0.0, 0.5, 0.5, -1.0, 30, 1, mavlink.PANODOCK_MISSION_STATE_PRELANDING,
            mavlink.PANODOCK_LANDING_CAUSE_BATTERY_LOW))
        values = lambda: {decode_param_id(m.param_id): m.param_value for m in rx.other
                          if m.get_type() == "PARAM_VALUE"}
        assert rx.wait(lambda: "PDG_PUB_RATE" in values() and "PDG_CONF_THR" in values())
        assert values()["PDG_PUB_RATE"] == 60.0 and values()["PDG_CONF_THR"] == pytest.approx(0.95)
        assert rx.wait(lambda: pipe.parts.processor.conf_threshold == pytest.approx(0.95) and pipe.parts.mqtt.landing)
    finally:
        pipe.stop()
        link.close()
        rx.link.close()
    assert pipe.parts.mqtt.landing[0]["state"] == "PRELANDING" and pipe.parts.mqtt.landing[0]["nearest_person_m"] == 3.0
    assert (pipe.parts.mqtt.landing[0]["cause"], pipe.parts.mqtt.landing[0]["cause_code"]) == ("BATTERY_LOW", 4)
    assert pipe.parts.mqtt.status and pipe.parts.mqtt.persons


def test_synthetic_camera_with_oracle_and_shipped_model_localizes_people(udp_port):
    rx = Receiver(udp_port)
    store = ParamStore(GROUND_PARAMS)
    config = GroundConfig(source="synthetic:4", link_url=f"udpout:127.0.0.1:{udp_port}", key=KEY, fps=10.0,
                          size=(320, 320))
    pipe = build_pipeline(config, store)
    truth: list[tuple] = []
    pipe.on_frame.append(lambda pf: truth.append(pf))
    pipe.run(max_frames=12)
    pipe.parts.link.close()
    assert rx.wait(lambda: len(rx.frames) >= 10 and rx.statuses)
    rx.link.close()
    assert pipe.parts.simulated and pipe.parts.problems == ()
    assert all(s.faults & mavlink.PANODOCK_PAD_FAULT_SIMULATED for s in rx.statuses)
    plan = pipe.parts.source.plan
    assert store.get("PDG_CAM_YAW") == pytest.approx(math.degrees(plan.camera.yaw_rad), abs=1e-3)
    errors = []
    for pf in truth:
        k = pf.seq
        for t in pf.tracks:
            if not t.detected:
                continue
            best = min(math.hypot(t.north - tr.north[k], t.east - tr.east[k]) for tr in plan.tracks)
            errors.append(best)
    assert errors and np.median(errors) < 0.6  # metres: the shipped model on unseen synthetic frames


def _blank_frames(folder, n: int = 3, size: int = 320):
    import cv2

    folder.mkdir()
    for k in range(n):
        cv2.imwrite(str(folder / f"{k:03d}.png"), np.zeros((size, size, 3), np.uint8))
    return folder


def _set_param(rx: Receiver, name: str, value: float) -> None:
    """PARAM_SET from the air end, as a ground station on the pad link would send it."""
    rx.link.send(mavlink.MAVLink_param_set_message(200, GROUND_COMPONENT_ID, name.encode(), value,
                                                   mavlink.MAV_PARAM_TYPE_REAL32))


def _crc(camera: FisheyeCamera) -> int:
    return zlib.crc32(json.dumps(camera.to_dict(), sort_keys=True).encode()) & 0xFFFFFFFF


def test_a_fisheye_parameter_change_is_reported_with_the_new_calibration_crc(udp_port, tmp_path):
    rx = Receiver(udp_port)
    config = GroundConfig(source=str(_blank_frames(tmp_path / "frames")), link_url=f"udpout:127.0.0.1:{udp_port}",
                          key=KEY, detector="none", fps=10.0)
    pipe = build_pipeline(config, ParamStore(GROUND_PARAMS))
    pipe.start()
    try:
        assert rx.wait(lambda: rx.statuses)
        first, old_camera = rx.statuses[-1], pipe.parts.processor.camera
        _set_param(rx, "PDG_FISH_CX", 150.0)
        assert rx.wait(lambda: rx.statuses[-1].fisheye_cx == 150)
    finally:
        pipe.stop()
        pipe.parts.link.close()
        rx.link.close()
    camera = pipe.parts.processor.camera
    assert (old_camera.cx, camera.cx) == (160.0, 150.0)
    assert first.calibration_crc == _crc(old_camera)
    assert rx.statuses[-1].calibration_crc == _crc(camera) != first.calibration_crc


class _Sink:
    def __init__(self, signing) -> None:
        self.signing = signing

    def send(self, msg) -> None:
        pass


def _burst(pad: PadBroadcaster, at: float) -> int:
    """Frames of ten persons sent back to back at ``at``, after the bucket has refilled."""
    ten = tuple(PadPerson(1.0 + 0.1 * k, -1.0, 0.9, k + 1) for k in range(10))
    return sum(pad.publish(ten, now=at, capture_time=at, time_boot_ms=0) for _ in range(20))


def test_a_link_budget_change_sizes_the_token_bucket_as_at_construction(udp_port, tmp_path):
    rx = Receiver(udp_port)
    store = ParamStore(GROUND_PARAMS)
    config = GroundConfig(source=str(_blank_frames(tmp_path / "frames")), link_url=f"udpout:127.0.0.1:{udp_port}",
                          key=KEY, detector="none", fps=10.0)
    pipe = build_pipeline(config, store)
    pipe.start()
    try:
        assert rx.wait(lambda: rx.statuses)
        _set_param(rx, "PDG_LINK_BUDGET", 1000.0)  # from 2880 B/s
        assert rx.wait(lambda: pipe.settings.link_budget == 1000.0)
    finally:
        pipe.stop()
        rx.link.close()
    signing = pipe.parts.link.signing
    pipe.parts.link.close()
    pad = pipe.parts.broadcaster
    pad.link = _Sink(signing)
    fresh = PadBroadcaster(_Sink(signing), pad_id=1, budget_bytes_per_s=1000.0, max_rate_hz=store.get("PDG_PUB_RATE"))
    later = pipe.clock.now() + 100.0
    sent = _burst(fresh, later)
    assert 0 < sent < 7  # the bytes limit the burst here, not the frame-rate cap (7.5 frames)
    assert _burst(pad, later) == sent


def test_the_drone_seen_in_rendered_frames_is_sent_as_a_drone_fix_after_a_landing_state(udp_port):
    from ground.drone_fix.fixer import DroneFixer
    from ground.synth.drone_scene import plan_drone_recording
    from ground.synth.renderer import render_frames
    from panodock.drone_fix_codec import FLAG_RANGE_FROM_HEIGHT, FLAG_SEARCH_PREDICTED, decode_fix

    plan = plan_drone_recording("p", 21, 4, heights=(2.5, 2.6), kind="indoor", people=(0, 0), size=(320, 320))
    rendered = render_frames(plan)

    class DroneSource(ScriptedSource):
        camera = plan.camera

        def read(self):
            time.sleep(self.period)
            r = rendered[self.sent % len(rendered)]
            self.sent += 1
            return CameraFrame(self.sent, time.monotonic(), r.image, camera=plan.camera)

    rx = Receiver(udp_port)
    store = ParamStore(GROUND_PARAMS)
    store.set("PDG_PUB_RATE", 60.0, persist=False)
    store.set("PDG_CAM_YAW", math.degrees(plan.camera.yaw_rad), persist=False)
    link = MavLink(f"udpout:127.0.0.1:{udp_port}", source_system=200, source_component=GROUND_COMPONENT_ID,
                   signing=SigningConfig(KEY))
    b = PadBroadcaster(link, pad_id=1, budget_bytes_per_s=100000.0, max_rate_hz=60.0)
    proc = FrameProcessor(None, Fixed(), plan.camera, PersonTracker(), base_camera=plan.camera)
    pipe = GroundPipeline(PipelineParts(DroneSource(1000, 0.03), proc, store, link, b, drone_fixer=DroneFixer()))
    truth = rendered[0].drone
    pipe.start()
    try:
        assert rx.wait(lambda: rx.frames)
        rx.link.send(mavlink.MAVLink_panodock_landing_state_message(
            1, 0.0, 0.0, truth.north + 1.0, truth.east - 0.5, truth.down + 0.05, 0xFFFF, 1,
            mavlink.PANODOCK_MISSION_STATE_PRELANDING))
        fixes = lambda: [m for m in rx.other if m.get_type() == "PANODOCK_DRONE_FIX"
                         and m.flags & FLAG_RANGE_FROM_HEIGHT]  # before the report: scans, ranged by size
        assert rx.wait(lambda: len(fixes()) >= 3)
    finally:
        pipe.stop()
        link.close()
        rx.link.close()
    fix = decode_fix(fixes()[0])
    assert fix.flags & FLAG_SEARCH_PREDICTED
    assert math.hypot(fix.position[0] - truth.north, fix.position[1] - truth.east) < 0.1
    assert pipe.parts.drone_fixer.stats.found >= 3 and b.fixes_sent >= 3
