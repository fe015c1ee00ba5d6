"""Pipeline stages apart from threads: health, crop, detectors, per-frame processing, hand-offs, and
how the stages and the sender take new settings."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from ground.broadcaster import PadBroadcaster, PadHealth
from ground.calibration import Calibration
from ground.pipeline.detectors import CircleCrop, OracleDetector, YoloDetector
from ground.pipeline.health import HealthLimits, Observation, RateMeter, judge
from ground.pipeline.settings import PipelineSettings
from ground.pipeline.slots import BoundedHandoff, LatestSlot
from ground.pipeline.stages import FrameProcessor
from ground.pipeline.types import CameraFrame, DetectedBox
from ground.parameters import GROUND_PARAMS
from ground.synth.renderer import RecordingRenderer
from ground.synth.scene import plan_recording
from ground.tracking import PersonTracker, TrackerConfig
from panodock.dialect import mavlink
from panodock.fisheye import FisheyeCamera
from panodock.params import ParamStore
from tests.fake_links import RecordingLink

H = mavlink
LIMITS = HealthLimits(stall_timeout_s=0.5, min_rate_hz=5.0, max_latency_s=0.3)


def obs(now: float, **kw) -> Observation:
    base = dict(started_at=0.0, last_frame_at=now - 0.1, first_processed_at=0.0, rate_hz=30.0, latency_s=0.05)
    base.update(kw)
    return Observation(now=now, **base)


def test_camera_stalled_exactly_past_the_timeout_is_unhealthy():
    assert judge(obs(10.0, last_frame_at=9.5), LIMITS).health == H.PANODOCK_PAD_HEALTH_HEALTHY
    stalled = judge(obs(10.0, last_frame_at=9.4999), LIMITS)
    assert stalled.health == H.PANODOCK_PAD_HEALTH_UNHEALTHY and stalled.faults == H.PANODOCK_PAD_FAULT_CAMERA_STALLED
    never = judge(obs(0.6, last_frame_at=None, first_processed_at=None), LIMITS)  # no frame since start
    assert never.health == H.PANODOCK_PAD_HEALTH_UNHEALTHY


def test_model_missing_is_unhealthy_slow_is_degraded_warmup_is_unknown():
    missing = judge(obs(5.0, detector_ok=False), LIMITS)
    assert (missing.health, missing.faults) == (H.PANODOCK_PAD_HEALTH_UNHEALTHY, H.PANODOCK_PAD_FAULT_MODEL_MISSING)
    assert judge(obs(5.0, distance_ok=False), LIMITS).faults == H.PANODOCK_PAD_FAULT_MODEL_MISSING
    slow = judge(obs(5.0, rate_hz=4.0), LIMITS)
    assert (slow.health, slow.faults) == (H.PANODOCK_PAD_HEALTH_DEGRADED, H.PANODOCK_PAD_FAULT_DETECTOR_SLOW)
    late = judge(obs(5.0, latency_s=0.31), LIMITS)
    assert late.faults == H.PANODOCK_PAD_FAULT_DETECTOR_SLOW and late.latency_ms == 310
    warm = judge(obs(0.9, first_processed_at=0.0, rate_hz=1.0), LIMITS)
    assert (warm.health, warm.faults) == (H.PANODOCK_PAD_HEALTH_UNKNOWN, 0)
    sim = judge(obs(5.0, simulated=True), LIMITS)
    assert (sim.health, sim.faults) == (H.PANODOCK_PAD_HEALTH_HEALTHY, H.PANODOCK_PAD_FAULT_SIMULATED)
    bad_cal = judge(obs(5.0, calibration_ok=False), LIMITS)
    assert (bad_cal.health, bad_cal.faults) == (H.PANODOCK_PAD_HEALTH_DEGRADED, H.PANODOCK_PAD_FAULT_CALIBRATION_MISSING)


def test_rate_meter_counts_the_last_window():
    meter = RateMeter(1.0)
    for k in range(30):
        meter.add(k / 20)  # 20 Hz for 1.5 s
    assert meter.rate(1.45) == 21.0  # events in [0.45, 1.45]
    assert meter.rate(10.0) == 0.0


def test_circle_crop_of_a_wide_sensor_and_its_mask():
    cam = FisheyeCamera.centred(800, 600)  # circle r = 300 at (400, 300)
    crop = CircleCrop.for_camera(cam)
    assert (crop.x0, crop.y0, crop.x1, crop.y1) == (100, 0, 700, 600)
    image = np.full((600, 800, 3), 200, np.uint8)
    view = crop.apply(image)
    assert view.shape == (600, 600, 3) and view[0, 0].tolist() == [0, 0, 0] and view[300, 300].tolist() == [200] * 3


class _FakeInner:
    def __init__(self, boxes):
        self.boxes = boxes
        self.seen_shape = None
        self.kwargs = None

    def detect(self, image, **kwargs):
        self.seen_shape, self.kwargs = image.shape, kwargs
        return self.boxes


class _Det:
    def __init__(self, x1, y1, x2, y2, score):
        self.x1, self.y1, self.x2, self.y2, self.score = x1, y1, x2, y2, score


def test_yolo_adapter_maps_cropped_boxes_back_to_the_frame():
    cam = FisheyeCamera.centred(800, 600)
    inner = _FakeInner([_Det(10.0, 20.0, 50.0, 90.0, 0.8)])
    det = YoloDetector(inner, crop=CircleCrop.for_camera(cam))
    det.conf_threshold = 0.3
    (box,) = det.detect(CameraFrame(0, 0.0, np.zeros((600, 800, 3), np.uint8)))
    assert inner.seen_shape == (600, 600, 3) and inner.kwargs == {"conf_threshold": 0.3}
    assert box.as_row() == (110.0, 20.0, 150.0, 90.0) and box.score == 0.8


def _synthetic_frame():
    plan = plan_recording("t", 3, 1, size=(320, 320), people=(3, 3), kind="indoor", distractors=False)
    rendered = RecordingRenderer(plan).render(0)
    return plan, CameraFrame(0, 0.0, rendered.image, rendered.people, plan.camera)


def test_oracle_reports_each_visible_labelled_person_and_can_miss():
    plan, frame = _synthetic_frame()
    boxes = OracleDetector().detect(frame)
    visible = [p for p in frame.truth if p.box is not None and p.visibility >= 0.2 and p.visible_pixels >= 40]
    assert [b.truth_id for b in boxes] == [p.track_id for p in visible]
    cx, cy, w, h = visible[0].box
    assert boxes[0].as_row() == pytest.approx(((cx - w / 2) * 320, (cy - h / 2) * 320, (cx + w / 2) * 320,
                                               (cy + h / 2) * 320))
    assert OracleDetector(miss_rate=1.0).detect(frame) == []
    with pytest.raises(ValueError, match="synthetic"):
        OracleDetector().detect(CameraFrame(0, 0.0, frame.image))


class _FixedDetector:
    name = "fixed"

    def __init__(self, boxes):
        self.boxes = boxes

    def detect(self, frame):
        return list(self.boxes)


class _TwoMetres:
    name = "2 m"

    def predict(self, boxes, camera):
        return np.full(len(boxes), 2.0)


def test_processor_filters_localizes_and_tracks():
    cam = FisheyeCamera.centred(640, 640, yaw_rad=math.radians(90))
    boxes = [DetectedBox(300, 40, 340, 120, 0.9),  # up in the image = camera x = east at yaw 90
             DetectedBox(300, 40, 340, 120, 0.2),  # under the confidence threshold
             DetectedBox(0, 0, 20, 20, 0.9)]  # centre outside the circle
    proc = FrameProcessor(_FixedDetector(boxes), _TwoMetres(), cam, PersonTracker(TrackerConfig(hold_s=1.0)),
                          conf_threshold=0.4)
    frame = CameraFrame(7, 1.0, np.zeros((640, 640, 3), np.uint8))
    kept = proc.detect(frame)
    assert kept == [boxes[0]]
    out = proc.localize(frame, kept, detected_time=1.01, now=1.02)
    (person,) = out.persons
    assert (person.north, person.east) == pytest.approx((0.0, 2.0), abs=1e-9)
    assert (person.track_id, person.confidence, out.seq, out.distances) == (1, 0.9, 7, (2.0,))
    empty = proc.localize(CameraFrame(8, 1.5, frame.image), [], detected_time=1.5, now=1.5)
    assert [p.track_id for p in empty.persons] == [1]  # held
    with pytest.raises(ValueError, match="calibration"):
        proc.detect(CameraFrame(9, 2.0, np.zeros((480, 640, 3), np.uint8)))
    assert FrameProcessor(None, _TwoMetres(), cam, PersonTracker()).detect(frame) == []


def test_latest_slot_keeps_only_the_newest_and_handoff_drops_the_oldest():
    slot: LatestSlot[int] = LatestSlot()
    for k in range(5):
        slot.put(k)
    assert (slot.get(0), slot.replaced, slot.get(0)) == (4, 4, None)
    hand: BoundedHandoff[int] = BoundedHandoff(2)
    for k in range(4):
        hand.put(k)
    assert (hand.get(0), hand.get(0), hand.get(0), hand.dropped) == (2, 3, None, 2)
    waiter = threading.Thread(target=lambda: slot.put(9))
    waiter.start()
    assert slot.get(2.0) == 9
    waiter.join()


def test_settings_override_the_calibration_and_apply_the_yaw():
    store = ParamStore(GROUND_PARAMS)
    store.set("PDG_FISH_CX", 330.0)
    store.set("PDG_CAM_YAW", -90.0)
    s = PipelineSettings.from_store(store)
    cam = s.camera(640, 480)
    assert (cam.cx, cam.cy, cam.radius, cam.fov_deg) == (330.0, 240.0, 240.0, 220.0)
    assert cam.yaw_rad == pytest.approx(-math.pi / 2)
    base = FisheyeCamera.centred(640, 480, radius=230.0, model="kannala_brandt", k=(0.01, 0.0, 0.0, 0.0))
    cam = s.camera(640, 480, base)
    assert (cam.cx, cam.radius, cam.model, cam.k[0]) == (330.0, 230.0, "kannala_brandt", 0.01)
    with pytest.raises(ValueError, match="calibration is for"):
        s.camera(800, 600, base)
    assert s.tracker_config.hold_s == 1.0 and s.health_limits.stall_timeout_s == 0.5



def test_the_stages_and_the_sender_take_new_settings_and_share_one_calibration():
    base = FisheyeCamera.centred(640, 480, radius=230.0, model="kannala_brandt", k=(0.01, 0.0, 0.0, 0.0))
    yolo = YoloDetector(object())
    proc = FrameProcessor(yolo, _TwoMetres(), base, PersonTracker(), base_camera=base)
    assert proc.calibration == Calibration(base)
    store = ParamStore(GROUND_PARAMS)
    for name, value in (("PDG_FISH_CX", 330.0), ("PDG_CAM_YAW", 30.0), ("PDG_CONF_THR", 0.6), ("PDG_IOU_THR", 0.5),
                        ("PDG_TRACK_HOLD", 2.0), ("PDG_PAD_ID", 3), ("PDG_LINK_BUDGET", 1000.0), ("PDG_RANGE", 5.0)):
        store.set(name, value)
    s = PipelineSettings.from_store(store)
    proc.apply(s)
    assert proc.camera == s.camera(640, 480, base) and proc.camera.model == "kannala_brandt"
    assert proc.calibration.crc == Calibration(s.camera(640, 480, base)).crc != Calibration(base).crc
    assert (proc.conf_threshold, yolo.conf_threshold, yolo.iou_threshold) == (0.6, 0.6, 0.5)
    assert proc.tracker.config.hold_s == 2.0
    pad = PadBroadcaster(RecordingLink(), pad_id=1, budget_bytes_per_s=2880.0)
    pad.apply(s, calibration=proc.calibration)
    built = PadBroadcaster(RecordingLink(), pad_id=3, budget_bytes_per_s=1000.0)
    assert (pad.pad_id, pad.budget, pad.bucket_size) == (3, 1000.0, built.bucket_size)
    pad.send_status(PadHealth(), now=0.0, time_boot_ms=0)
    status = pad.link.sent[-1]
    assert (status.calibration_crc, status.fisheye_cx, status.fisheye_radius) == (proc.calibration.crc, 330, 230)
    assert (status.yaw_offset_cdeg, status.range_dm, status.pad_id) == (3000, 50, 3)


def test_a_calibration_change_moves_the_detectors_circle_crop_too():
    base = FisheyeCamera.centred(640, 480, radius=230.0)
    yolo = YoloDetector(object(), crop=CircleCrop.for_camera(base))
    proc = FrameProcessor(yolo, _TwoMetres(), base, PersonTracker(), base_camera=base)
    assert (yolo.crop.x0, yolo.crop.y0, yolo.crop.x1, yolo.crop.y1) == (90, 10, 550, 470)
    store = ParamStore(GROUND_PARAMS)
    store.set("PDG_FISH_CX", 300.0)
    store.set("PDG_FISH_R", 200.0)
    proc.apply(PipelineSettings.from_store(store))
    assert (yolo.crop.x0, yolo.crop.y0, yolo.crop.x1, yolo.crop.y1) == (100, 40, 500, 440)
    assert proc.calibration.camera.cx == 300.0 and proc.calibration_error is None
    before = (yolo.crop, proc.calibration)
    store.set("PDG_FISH_CX", 5000.0)  # the circle leaves the 640 px image: nothing changes, the reason is kept
    proc.apply(PipelineSettings.from_store(store))
    assert (yolo.crop, proc.calibration) == before
    assert "outside the 640x480 image" in proc.calibration_error


def test_video_file_and_folder_sources_deliver_every_frame_then_end(tmp_path):
    import cv2

    from ground.pipeline.sources import ImageFolderSource, OpenCVSource, SourceError, open_source

    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48))
    for k in range(6):
        writer.write(np.full((48, 64, 3), 40 * k, np.uint8))
    writer.release()
    source = open_source(str(path), realtime=False)
    assert isinstance(source, OpenCVSource) and source.size == (64, 48)
    frames = [source.read() for _ in range(7)]
    assert [f.seq for f in frames[:6]] == list(range(6)) and frames[6] is None
    assert frames[5].image.mean() == pytest.approx(200, abs=3)
    source.close()
    folder = tmp_path / "stills"
    folder.mkdir()
    for k in (2, 0, 1):
        cv2.imwrite(str(folder / f"{k}.png"), np.full((8, 10, 3), k, np.uint8))
    stills = ImageFolderSource(folder, fps=None)
    assert stills.size == (10, 8)
    assert [int(stills.read().image[0, 0, 0]) for _ in range(3)] == [0, 1, 2] and stills.read() is None
    with pytest.raises(SourceError, match="unknown camera source"):
        open_source(str(tmp_path / "nope.mkv"))
    with pytest.raises(SourceError, match="no images"):
        ImageFolderSource(tmp_path / "clip.avi")
