"""The pipeline's view of the ground parameters (``PDG_*``), and the calibration they define."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ground.drone_fix.fixer import FixerConfig
from ground.drone_fix.locate import LocateConfig
from ground.pipeline.health import HealthLimits
from ground.tracking import TrackerConfig
from panodock.fisheye import FisheyeCamera
from panodock.params import ParamStore


@dataclass(frozen=True)
class PipelineSettings:
    pad_id: int
    conf_threshold: float
    iou_threshold: float
    input_size: int
    yaw_deg: float
    fish_cx: float
    fish_cy: float
    fish_r: float
    fish_fov_deg: float
    camera_height_m: float
    pub_rate_hz: float
    link_budget: float
    track_hold_s: float
    track_gate_m: float
    stall_timeout_s: float
    min_rate_hz: float
    max_latency_s: float
    range_m: float
    signing: bool
    fix_enabled: bool = True
    fix_rate_hz: float = 30.0
    fix_drift_m: float = 3.0
    beacon_radius_m: float = 0.05
    beacon_landed_m: float = 0.05

    @classmethod
    def from_store(cls, store: ParamStore) -> PipelineSettings:
        v = store.snapshot()
        return cls(
            pad_id=int(v["PDG_PAD_ID"]), conf_threshold=float(v["PDG_CONF_THR"]),
            iou_threshold=float(v["PDG_IOU_THR"]), input_size=int(v["PDG_INPUT_SIZE"]),
            yaw_deg=float(v["PDG_CAM_YAW"]), fish_cx=float(v["PDG_FISH_CX"]), fish_cy=float(v["PDG_FISH_CY"]),
            fish_r=float(v["PDG_FISH_R"]), fish_fov_deg=float(v["PDG_FISH_FOV"]),
            camera_height_m=float(v["PDG_CAM_HEIGHT"]), pub_rate_hz=float(v["PDG_PUB_RATE"]),
            link_budget=float(v["PDG_LINK_BUDGET"]), track_hold_s=float(v["PDG_TRACK_HOLD"]),
            track_gate_m=float(v["PDG_TRACK_GATE"]), stall_timeout_s=float(v["PDG_STALL_TMO"]),
            min_rate_hz=float(v["PDG_MIN_RATE"]), max_latency_s=float(v["PDG_MAX_LAT"]),
            range_m=float(v["PDG_RANGE"]), signing=bool(v["PDG_SIGNING"]),
            fix_enabled=bool(v["PDG_FIX_EN"]), fix_rate_hz=float(v["PDG_FIX_RATE"]),
            fix_drift_m=float(v["PDG_FIX_DRIFT"]), beacon_radius_m=float(v["PDG_BCN_RADIUS"]),
            beacon_landed_m=float(v["PDG_BCN_LANDED"]))

    @property
    def health_limits(self) -> HealthLimits:
        return HealthLimits(self.stall_timeout_s, self.min_rate_hz, self.max_latency_s)

    @property
    def fixer_config(self) -> FixerConfig:
        return FixerConfig(beacon_landed_m=self.beacon_landed_m, drift_m=self.fix_drift_m,
                           locate=LocateConfig(beacon_radius_m=self.beacon_radius_m))

    @property
    def tracker_config(self) -> TrackerConfig:
        return TrackerConfig(hold_s=self.track_hold_s, gate_m=self.track_gate_m)

    def camera(self, width: int, height: int, base: FisheyeCamera | None = None) -> FisheyeCamera:
        """The calibration in use: ``base`` (a calibration file's) or the defaults, with every
        ``PDG_FISH_*`` that is set (>= 0) and the yaw offset ``PDG_CAM_YAW`` applied."""
        if base is not None and (base.width, base.height) != (width, height):
            raise ValueError(f"the calibration is for {base.width}x{base.height} frames, the camera gives {width}x{height}")
        ref = base or FisheyeCamera.centred(width, height, fov_deg=self.fish_fov_deg)
        return FisheyeCamera(
            width, height,
            self.fish_cx if self.fish_cx >= 0 else ref.cx,
            self.fish_cy if self.fish_cy >= 0 else ref.cy,
            self.fish_r if self.fish_r > 0 else ref.radius,
            ref.fov_deg, ref.model, ref.k, math.radians(self.yaw_deg))
