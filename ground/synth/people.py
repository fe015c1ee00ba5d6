"""People as a few 3-D capsules: body proportions, builds, clothing and poses.

A person stands at ``(north, east)`` on the ground, faces ``heading`` (radians, clockwise from north
seen from above) and takes one of :data:`POSES`. :func:`body_parts` returns the capsules (segment
end points in the pad frame, north/east/down, and radii) of that person in that pose; the mesh
module turns them into quads. Proportions are fractions of the standing height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

POSES = ("standing", "walking", "crouching", "sitting")

# Materials: index into a person's palette (see PersonSpec.palette).
SKIN, HAIR, SHIRT, TROUSERS, SHOES, SEAT = range(6)
# Textures a clothing material may carry.
TEXTURES = ("plain", "stripes", "checks", "speckle")

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PersonSpec:
    """What a person looks like; fixed for one recording.

    ``palette`` holds one BGR colour (0..1) per material; ``shirt_texture`` / ``trouser_texture``
    name entries of :data:`TEXTURES`; ``long_sleeves`` / ``shorts`` / ``hair`` pick the coverage.
    ``build`` scales the girth (0.85 slim .. 1.25 broad).
    """

    track_id: int
    height_m: float
    build: float
    palette: tuple[tuple[float, float, float], ...]
    shirt_texture: str = "plain"
    trouser_texture: str = "plain"
    long_sleeves: bool = True
    shorts: bool = False
    hair: bool = True

    def __post_init__(self) -> None:
        if not 0.5 <= self.height_m <= 2.5:
            raise ValueError(f"person height must be within 0.5..2.5 m, got {self.height_m}")
        if not 0.5 <= self.build <= 2.0:
            raise ValueError(f"person build must be within 0.5..2.0, got {self.build}")
        if len(self.palette) != 6:
            raise ValueError("a person's palette needs 6 colours (skin, hair, shirt, trousers, shoes, seat)")
        for texture in (self.shirt_texture, self.trouser_texture):
            if texture not in TEXTURES:
                raise ValueError(f"unknown texture {texture!r}; expected one of {TEXTURES}")


@dataclass(frozen=True)
class BodyParts:
    """Capsules of one posed person: ``a``, ``b`` (P, 3) end points, ``ra``, ``rb`` (P,) radii.

    ``material`` (P,) indexes the person's palette; ``part`` (P,) indexes :data:`PART_NAMES`;
    ``person`` (P,) is False for props such as the seat of a sitting person; ``flat`` (P,) marks
    flat-ended cylinders (a seat) rather than round-ended capsules.
    """

    a: FloatArray
    b: FloatArray
    ra: FloatArray
    rb: FloatArray
    material: NDArray[np.int64]
    part: NDArray[np.int64]
    person: NDArray[np.bool_]
    flat: NDArray[np.bool_]


PART_NAMES = (
    "head", "neck", "torso_l", "torso_r", "pelvis",
    "thigh_l", "thigh_r", "shin_l", "shin_r", "foot_l", "foot_r",
    "upper_arm_l", "upper_arm_r", "forearm_l", "forearm_r", "seat",
)


def random_person(rng: np.random.Generator, track_id: int) -> PersonSpec:
    """A person drawn from the ranges the data set covers (height 1.5-1.95 m)."""
    height = float(rng.uniform(1.5, 1.95))
    build = float(rng.uniform(0.85, 1.25))
    skin_tones = ((0.62, 0.74, 0.88), (0.45, 0.60, 0.80), (0.30, 0.42, 0.62), (0.18, 0.26, 0.40))
    hair_tones = ((0.08, 0.08, 0.10), (0.10, 0.20, 0.35), (0.35, 0.55, 0.75), (0.55, 0.55, 0.55))
    skin = _jitter(rng, skin_tones[int(rng.integers(len(skin_tones)))], 0.05)
    hair = _jitter(rng, hair_tones[int(rng.integers(len(hair_tones)))], 0.04)
    shirt = _hsv_bgr(rng.uniform(0, 1), rng.uniform(0.1, 0.9), rng.uniform(0.25, 0.95))
    trousers = _hsv_bgr(rng.choice([0.6, 0.62, 0.1, 0.0]), rng.uniform(0.0, 0.6), rng.uniform(0.1, 0.55))
    shoes = _jitter(rng, (0.12, 0.12, 0.14), 0.08)
    seat = _jitter(rng, (0.25, 0.35, 0.45), 0.1)
    return PersonSpec(
        track_id=track_id,
        height_m=height,
        build=build,
        palette=(skin, hair, shirt, trousers, shoes, seat),
        shirt_texture=str(rng.choice(TEXTURES, p=[0.45, 0.25, 0.15, 0.15])),
        trouser_texture=str(rng.choice(TEXTURES, p=[0.7, 0.05, 0.1, 0.15])),
        long_sleeves=bool(rng.random() < 0.6),
        shorts=bool(rng.random() < 0.15),
        hair=bool(rng.random() < 0.9),
    )


def body_parts(
    spec: PersonSpec,
    north: float,
    east: float,
    heading: float,
    pose: str,
    phase: float = 0.0,
    *,
    ground_down: float = 0.0,
) -> BodyParts:
    """Capsules of ``spec`` standing on the ground plane ``down = ground_down`` of the pad frame.

    ``phase`` (radians) is the gait phase of ``"walking"``; other poses ignore it.
    """
    if pose not in POSES:
        raise ValueError(f"unknown pose {pose!r}; expected one of {POSES}")
    h = spec.height_m
    g = spec.build
    joints = _pose_joints(pose, phase, h)
    # body frame (forward, left, up) -> pad frame (north, east, down)
    c, s = math.cos(heading), math.sin(heading)
    fwd = np.array([c, s, 0.0])
    left = np.array([s, -c, 0.0])
    up = np.array([0.0, 0.0, -1.0])
    origin = np.array([north, east, ground_down])

    def world(p: tuple[float, float, float]) -> FloatArray:
        return origin + p[0] * fwd + p[1] * left + p[2] * up

    rows: list[tuple[tuple[float, float, float], tuple[float, float, float], float, float, int, int]] = []

    def add(name: str, pa: tuple[float, float, float], pb: tuple[float, float, float],
            ra: float, rb: float, material: int) -> None:
        rows.append((pa, pb, ra, rb, material, PART_NAMES.index(name)))

    j = joints
    head_r = 0.062 * h
    add("head", j["head"], j["head"], head_r, head_r, HAIR if spec.hair else SKIN)
    add("neck", j["neck_base"], j["head_base"], 0.028 * h, 0.026 * h, SKIN)
    torso_off = 0.045 * h * g
    for side, sign in (("l", 1.0), ("r", -1.0)):
        top = _offset(j["chest"], sign * torso_off)
        bottom = _offset(j["waist"], sign * torso_off * 0.9)
        add(f"torso_{side}", bottom, top, 0.068 * h * g, 0.072 * h * g, SHIRT)
    add("pelvis", _offset(j["pelvis"], 0.045 * h * g), _offset(j["pelvis"], -0.045 * h * g),
        0.075 * h * g, 0.075 * h * g, TROUSERS)
    for side in ("l", "r"):
        add(f"thigh_{side}", j[f"hip_{side}"], j[f"knee_{side}"], 0.058 * h * g, 0.042 * h * g, TROUSERS)
        add(f"shin_{side}", j[f"knee_{side}"], j[f"ankle_{side}"], 0.040 * h * g, 0.028 * h * g,
            SKIN if spec.shorts else TROUSERS)
        add(f"foot_{side}", j[f"heel_{side}"], j[f"toe_{side}"], 0.026 * h, 0.024 * h, SHOES)
        add(f"upper_arm_{side}", j[f"shoulder_{side}"], j[f"elbow_{side}"], 0.034 * h * g, 0.028 * h * g,
            SHIRT)
        add(f"forearm_{side}", j[f"elbow_{side}"], j[f"wrist_{side}"], 0.026 * h * g, 0.020 * h,
            SHIRT if spec.long_sleeves else SKIN)
    if pose == "sitting":
        seat_top = j["pelvis"][2] - 0.075 * h
        add("seat", (0.0, 0.0, seat_top - 0.03), (0.0, 0.0, seat_top - 0.06), 0.2, 0.2, SEAT)
        add("seat", (0.0, 0.0, seat_top - 0.06), (0.0, 0.0, 0.02), 0.03, 0.05, SEAT)
    a = np.array([world(r[0]) for r in rows])
    b = np.array([world(r[1]) for r in rows])
    return BodyParts(
        a=a,
        b=b,
        ra=np.array([r[2] for r in rows]),
        rb=np.array([r[3] for r in rows]),
        material=np.array([r[4] for r in rows], dtype=np.int64),
        part=np.array([r[5] for r in rows], dtype=np.int64),
        person=np.array([r[4] != SEAT for r in rows]),
        flat=np.array([r[4] == SEAT and r[2] > 0.1 for r in rows]),
    )


def _pose_joints(pose: str, phase: float, h: float) -> dict[str, tuple[float, float, float]]:
    """Joint positions (forward, left, up) in metres for a person of height ``h``."""
    thigh = 0.245 * h
    shin = 0.245 * h
    upper_arm = 0.17 * h
    forearm = 0.16 * h
    hip_half = 0.085 * h
    shoulder_half = 0.17 * h
    torso_len = 0.255 * h
    lean = 0.0
    if pose in ("standing", "walking"):
        swing = 0.42 * math.sin(phase) if pose == "walking" else 0.0
        arm_swing = -0.35 * math.sin(phase) if pose == "walking" else 0.0
        knee_l = 0.35 * max(0.0, math.sin(phase + 1.2)) if pose == "walking" else 0.03
        knee_r = 0.35 * max(0.0, math.sin(phase + 1.2 + math.pi)) if pose == "walking" else 0.03
        hip_z = 0.03 * h + thigh + shin - (0.01 * h if pose == "walking" else 0.0)
        legs = {"l": (swing, knee_l), "r": (-swing, knee_r)}
        arms = {"l": (arm_swing, 0.25), "r": (-arm_swing, 0.25)}
        arm_out = 0.12
    elif pose == "crouching":
        hip_z = 0.34 * h
        legs = {"l": (1.1, 1.79), "r": (1.0, 1.82)}
        arms = {"l": (0.45, 1.0), "r": (0.4, 1.1)}
        lean = 0.55
        arm_out = 0.1
    else:  # sitting on a low seat
        hip_z = 0.27 * h
        legs = {"l": (1.45, 1.45), "r": (1.40, 1.55)}
        arms = {"l": (0.35, 1.2), "r": (0.3, 1.3)}
        lean = 0.1
        arm_out = 0.05
    joints: dict[str, tuple[float, float, float]] = {}
    pelvis = (0.0, 0.0, hip_z)
    joints["pelvis"] = pelvis
    for side, sign in (("l", 1.0), ("r", -1.0)):
        swing, knee_bend = legs[side]
        hip = (0.0, sign * hip_half, hip_z)
        knee = (hip[0] + thigh * math.sin(swing), hip[1], hip[2] - thigh * math.cos(swing))
        shin_angle = swing - knee_bend
        ankle = (knee[0] + shin * math.sin(shin_angle), knee[1], knee[2] - shin * math.cos(shin_angle))
        ankle = (ankle[0], ankle[1], max(ankle[2], 0.035 * h))
        joints[f"hip_{side}"] = hip
        joints[f"knee_{side}"] = knee
        joints[f"ankle_{side}"] = ankle
        joints[f"heel_{side}"] = (ankle[0] - 0.03 * h, ankle[1], 0.026 * h)
        joints[f"toe_{side}"] = (ankle[0] + 0.1 * h, ankle[1], 0.024 * h)
    waist = (0.0, 0.0, hip_z + 0.06 * h)
    chest = (waist[0] + torso_len * 0.8 * math.sin(lean), 0.0, waist[2] + torso_len * 0.8 * math.cos(lean))
    neck_base = (waist[0] + torso_len * math.sin(lean), 0.0, waist[2] + torso_len * math.cos(lean))
    head_base = (neck_base[0] + 0.04 * h * math.sin(lean), 0.0, neck_base[2] + 0.04 * h)
    head = (head_base[0] + 0.02 * h, 0.0, head_base[2] + 0.062 * h)
    joints.update(waist=waist, chest=chest, neck_base=neck_base, head_base=head_base, head=head)
    shoulder_z = neck_base[2] - 0.03 * h
    for side, sign in (("l", 1.0), ("r", -1.0)):
        swing, elbow_bend = arms[side]
        shoulder = (neck_base[0] - 0.01 * h, sign * shoulder_half * 0.62, shoulder_z)
        out = sign * math.sin(arm_out)
        elbow = (
            shoulder[0] + upper_arm * math.sin(swing) * math.cos(arm_out),
            shoulder[1] + upper_arm * out,
            shoulder[2] - upper_arm * math.cos(swing) * math.cos(arm_out),
        )
        fore = swing + elbow_bend
        wrist = (
            elbow[0] + forearm * math.sin(fore),
            elbow[1] + forearm * out * 0.5,
            elbow[2] - forearm * math.cos(fore),
        )
        joints[f"shoulder_{side}"] = shoulder
        joints[f"elbow_{side}"] = elbow
        joints[f"wrist_{side}"] = wrist
    return joints


def _offset(p: tuple[float, float, float], left: float) -> tuple[float, float, float]:
    return (p[0], p[1] + left, p[2])


def _jitter(rng: np.random.Generator, bgr: tuple[float, float, float], amount: float) -> tuple[float, float, float]:
    b, g, r = (float(np.clip(v + rng.uniform(-amount, amount), 0.0, 1.0)) for v in bgr)
    return (b, g, r)


def _hsv_bgr(h: float, s: float, v: float) -> tuple[float, float, float]:
    i = int(h * 6.0) % 6
    f = h * 6.0 - math.floor(h * 6.0)
    p, q, t = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    r, g, b = [(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i]
    return (float(b), float(g), float(r))
