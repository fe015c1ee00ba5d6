"""One recording, planned: camera calibration, place, lighting, props, people and their paths.

:func:`plan_recording` draws everything a recording needs from one seed, so a recording is the same
whenever it is generated again. The renderer then turns a plan into frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ground.synth.backgrounds import IndoorRoom, OutdoorSite, Scene
from ground.synth.drone import DronePlan
from ground.synth.paths import Track, WalkArea, random_track
from ground.synth.people import PersonSpec, random_person
from ground.synth.props import Prop, random_prop
from panodock.fisheye import DEFAULT_FOV_DEG, EQUIDISTANT, KANNALA_BRANDT, FisheyeCamera

SCENE_KINDS = ("indoor", "outdoor")


@dataclass(frozen=True)
class Look:
    """Light and sensor of a recording: how bright, how noisy, how long the exposure."""

    light_dir: tuple[float, float, float]  # pad frame, towards the light
    ambient: float
    bounce: float
    gain: float
    tint: tuple[float, float, float]  # BGR white balance
    vignette: float  # brightness lost at the rim, 0..1
    noise_sigma: float  # grey levels (0..255)
    exposure_s: float  # shutter time, for motion blur


@dataclass(frozen=True)
class RecordingPlan:
    """Everything needed to render the frames of one recording."""

    recording_id: str
    seed: int
    kind: str
    camera: FisheyeCamera
    camera_height: float  # optical centre above the ground, metres
    scene: Scene
    area: WalkArea
    people: tuple[PersonSpec, ...]
    tracks: tuple[Track, ...]
    props: tuple[Prop, ...]
    look: Look
    times: np.ndarray
    drone: DronePlan | None = None  # drawn only when set (ground.synth.drone_scene)

    @property
    def frames(self) -> int:
        return int(self.times.size)


def plan_recording(
    recording_id: str,
    seed: int,
    frames: int,
    *,
    size: tuple[int, int] = (640, 640),
    kind: str | None = None,
    people: tuple[int, int] = (1, 4),
    fps: float = 10.0,
    fov_deg: float = DEFAULT_FOV_DEG,
    model: str = EQUIDISTANT,
    distractors: bool = True,
    jitter_calibration: bool = True,
) -> RecordingPlan:
    """Draw a recording of ``frames`` frames at ``fps`` with between ``people[0]`` and ``people[1]`` people.

    ``kind`` is ``"indoor"``, ``"outdoor"`` or ``None`` (either, at random).
    """
    if frames <= 0:
        raise ValueError(f"a recording needs at least one frame, got {frames}")
    if fps <= 0:
        raise ValueError(f"frame rate must be positive, got {fps}")
    lo, hi = people
    if not 0 <= lo <= hi <= 250:
        raise ValueError(f"people per recording must satisfy 0 <= min <= max <= 250, got {people}")
    width, height = size
    if width < 32 or height < 32:
        raise ValueError(f"image size must be at least 32x32, got {width}x{height}")
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5EED]))
    if kind is None:
        kind = str(rng.choice(SCENE_KINDS))
    if kind not in SCENE_KINDS:
        raise ValueError(f"unknown scene kind {kind!r}; expected one of {SCENE_KINDS}")
    camera = _random_camera(rng, width, height, fov_deg, model, jitter_calibration)
    camera_height = float(rng.uniform(0.06, 0.2))
    if kind == "indoor":
        scene, area, look = _indoor(rng)
    else:
        scene, area, look = _outdoor(rng)
    times = np.arange(frames) / float(fps)
    count = int(rng.integers(lo, hi + 1))
    specs = tuple(random_person(rng, track_id=i + 1) for i in range(count))
    tracks = tuple(random_track(rng, s.track_id, times, area, s.height_m) for s in specs)
    props: list[Prop] = []
    if distractors:
        for _ in range(int(rng.integers(0, 4))):
            for _attempt in range(20):
                r = rng.uniform(1.0, area.r_max)
                a = rng.uniform(-math.pi, math.pi)
                n, e = r * math.cos(a), r * math.sin(a)
                if area.contains(n, e):
                    props.append(random_prop(rng, n, e, camera_height))
                    break
    return RecordingPlan(
        recording_id=recording_id,
        seed=int(seed),
        kind=kind,
        camera=camera,
        camera_height=camera_height,
        scene=scene,
        area=area,
        people=specs,
        tracks=tracks,
        props=tuple(props),
        look=look,
        times=times,
    )


def _random_camera(
    rng: np.random.Generator, width: int, height: int, fov_deg: float, model: str, jitter: bool
) -> FisheyeCamera:
    short = min(width, height)
    dx, dy, dr = (rng.uniform(-0.01, 0.01, size=3) * short) if jitter else (0.0, 0.0, 0.0)
    radius = short / 2.0 - abs(dr) - max(abs(dx), abs(dy))
    k = (0.0, 0.0, 0.0, 0.0)
    if model == KANNALA_BRANDT:
        k = (float(rng.uniform(-0.03, 0.03)), float(rng.uniform(-0.005, 0.005)), 0.0, 0.0)
    elif model != EQUIDISTANT:
        raise ValueError(f"unknown fisheye model {model!r}")
    return FisheyeCamera.centred(
        width, height, fov_deg=fov_deg, model=model, k=k,
        yaw_rad=float(rng.uniform(-math.pi, math.pi)),
        cx=width / 2.0 + dx, cy=height / 2.0 + dy, radius=radius,
    )


def _indoor(rng: np.random.Generator) -> tuple[IndoorRoom, WalkArea, Look]:
    size_n, size_e = rng.uniform(6.0, 12.0), rng.uniform(6.0, 12.0)
    off_n, off_e = rng.uniform(-0.3, 0.3) * size_n, rng.uniform(-0.3, 0.3) * size_e
    n_min, n_max = -size_n / 2 + off_n, size_n / 2 + off_n
    e_min, e_max = -size_e / 2 + off_e, size_e / 2 + off_e
    room = IndoorRoom(
        north_min=n_min, north_max=n_max, east_min=e_min, east_max=e_max,
        ceiling_height=float(rng.uniform(2.6, 6.0)),
        floor_colour=tuple(float(v) for v in rng.uniform(0.2, 0.65, size=3)),  # type: ignore[arg-type]
        wall_colour=tuple(float(v) for v in rng.uniform(0.45, 0.9, size=3)),  # type: ignore[arg-type]
        ceiling_colour=tuple(float(v) for v in rng.uniform(0.55, 0.85, size=1).repeat(3)),  # type: ignore[arg-type]
        floor_tile=float(rng.choice([0.0, 0.5, 0.6, 1.0])),
        light_spacing=float(rng.uniform(2.0, 3.5)),
        texture_seed=int(rng.integers(2**31)),
    )
    margin = 0.4
    area = WalkArea(n_min + margin, n_max - margin, e_min + margin, e_max - margin, r_max=6.5)
    look = Look(
        light_dir=(0.0, 0.0, -1.0),
        ambient=float(rng.uniform(0.35, 0.55)),
        bounce=float(rng.uniform(0.1, 0.3)),
        gain=float(rng.uniform(0.75, 1.2)),
        tint=tuple(float(v) for v in rng.uniform(0.9, 1.1, size=3)),  # type: ignore[arg-type]
        vignette=float(rng.uniform(0.1, 0.45)),
        noise_sigma=float(rng.uniform(1.5, 7.0)),
        exposure_s=float(rng.uniform(1 / 120, 1 / 30)),
    )
    return room, area, look


def _outdoor(rng: np.random.Generator) -> tuple[OutdoorSite, WalkArea, Look]:
    ground_kind = int(rng.integers(3))
    ground = [(0.2, 0.45, 0.3), (0.38, 0.38, 0.4), (0.45, 0.55, 0.6)][ground_kind]
    sun_az = float(rng.uniform(-math.pi, math.pi))
    sun_el = float(rng.uniform(math.radians(15), math.radians(75)))
    site = OutdoorSite(
        ground_colour=tuple(  # type: ignore[arg-type]
            float(np.clip(v + rng.uniform(-0.06, 0.06), 0, 1)) for v in ground
        ),
        ground_tile=0.4 if ground_kind == 2 else 0.0,
        horizon_colour=(0.92, 0.85, 0.8),
        zenith_colour=(float(rng.uniform(0.75, 0.95)), float(rng.uniform(0.45, 0.65)), float(rng.uniform(0.2, 0.4))),
        sun_azimuth=sun_az,
        sun_elevation=sun_el,
        cloud_cover=float(rng.uniform(0.0, 0.8)),
        skyline=str(rng.choice(["buildings", "trees"])),
        texture_seed=int(rng.integers(2**31)),
    )
    area = WalkArea(-8.0, 8.0, -8.0, 8.0, r_max=7.0)
    light = (math.cos(sun_el) * math.cos(sun_az), math.cos(sun_el) * math.sin(sun_az), -math.sin(sun_el))
    look = Look(
        light_dir=light,
        ambient=float(rng.uniform(0.3, 0.5)),
        bounce=float(rng.uniform(0.15, 0.35)),
        gain=float(rng.uniform(0.8, 1.15)),
        tint=tuple(float(v) for v in rng.uniform(0.92, 1.08, size=3)),  # type: ignore[arg-type]
        vignette=float(rng.uniform(0.1, 0.4)),
        noise_sigma=float(rng.uniform(1.0, 5.0)),
        exposure_s=float(rng.uniform(1 / 500, 1 / 60)),
    )
    return site, area, look
