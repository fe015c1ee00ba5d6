"""The drone above the pad, as the upward-looking camera sees it: a quadrotor from below.

A :class:`DronePlan` holds the airframe (:class:`DroneSpec`: body, four arms, motors, rotor discs,
landing legs and the beacon under the body) and its pose in every frame of a recording
(:class:`DroneTrack`, pad frame, the beacon's position). :func:`drone_parts` gives the opaque parts
as capsules and cylinders the renderer draws like a person's; :func:`disc_points` the outlines of
the flat discs it blends (rotors, spinning: translucent) or lights (the beacon: emissive, with a
bloom). :func:`random_drone_track` draws a hover-and-descend path at a height range.

Frames as in :mod:`panodock.fisheye`: pad frame north, east, down from the camera's optical
centre; the ground lies ``camera_height`` below it (``down = +camera_height``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ground.synth.people import PART_NAMES, BodyParts

FloatArray = NDArray[np.float64]
_SEAT = PART_NAMES.index("seat")
_DISC_POINTS = 20


@dataclass(frozen=True)
class DroneSpec:
    """A quadrotor's shape (metres) and colours (BGR, 0..1), and its beacon."""

    arm_m: float = 0.225  # body centre to motor axis
    body_radius_m: float = 0.08
    body_thick_m: float = 0.05
    rotor_radius_m: float = 0.12
    beacon_radius_m: float = 0.05
    beacon_below_m: float = 0.035  # beacon below the body centre
    body_colour: tuple[float, float, float] = (0.12, 0.12, 0.13)
    arm_colour: tuple[float, float, float] = (0.18, 0.18, 0.2)
    rotor_colour: tuple[float, float, float] = (0.3, 0.3, 0.32)
    rotor_alpha: float = 0.35  # spinning blades: how much of the sky a disc hides
    beacon_colour: tuple[float, float, float] = (0.35, 1.0, 0.45)  # a green LED
    beacon_gain: float = 1.3  # emitted brightness over a white surface's (saturates the core)


@dataclass(frozen=True)
class DroneTrack:
    """The beacon's pad-frame position (m), the yaw (rad) and the velocity (m/s) in every frame."""

    north: FloatArray
    east: FloatArray
    down: FloatArray
    yaw: FloatArray
    velocity: FloatArray  # (frames, 3)


@dataclass(frozen=True)
class DronePlan:
    """The drone of a recording. ``glare`` (0..1) adds lens glare around the sun when it is in view."""

    spec: DroneSpec
    track: DroneTrack
    glare: float = 0.0


def random_drone_track(
    rng: np.random.Generator, times: FloatArray, *, heights: tuple[float, float], camera_height: float,
    max_offset_m: float = 3.0, min_offset_m: float = 0.0, max_speed: float = 1.0,
) -> DroneTrack:
    """A drone that hovers and drifts at a height in ``heights`` (beacon above the ground), between
    ``min_offset_m`` and ``max_offset_m`` from the pad horizontally (uniform over that ring at the
    first frame), descending or climbing slowly."""
    n = times.size
    r = max_offset_m * math.sqrt(rng.uniform((min_offset_m / max_offset_m) ** 2, 1.0))
    a = rng.uniform(-math.pi, math.pi)
    h0 = rng.uniform(*heights)
    speed = rng.uniform(0.0, max_speed)
    heading = rng.uniform(-math.pi, math.pi)
    climb = rng.uniform(-0.3, 0.3)
    t = times - times[0]
    north = r * math.cos(a) + speed * math.cos(heading) * t
    east = r * math.sin(a) + speed * math.sin(heading) * t
    height = np.clip(h0 + climb * t, heights[0], heights[1])
    vz = np.gradient(height, t) if n > 1 else np.zeros(n)
    velocity = np.stack([np.full(n, speed * math.cos(heading)), np.full(n, speed * math.sin(heading)), -vz], axis=1)
    yaw = rng.uniform(-math.pi, math.pi) + rng.uniform(-0.3, 0.3) * t
    return DroneTrack(north=np.asarray(north, float), east=np.asarray(east, float),
                      down=camera_height - height, yaw=np.asarray(yaw, float), velocity=velocity)


def body_centre(spec: DroneSpec, beacon: FloatArray) -> FloatArray:
    """The body's centre for a beacon at ``beacon`` (pad frame)."""
    return np.asarray(beacon, float) - np.array([0.0, 0.0, spec.beacon_below_m])


def motor_axes(spec: DroneSpec, centre: FloatArray, yaw: float) -> FloatArray:
    """The four motors' positions ``(4, 3)`` (an X frame: arms at 45 degrees to the heading)."""
    angles = yaw + math.pi / 4 + np.arange(4) * math.pi / 2
    return centre + spec.arm_m * np.stack([np.cos(angles), np.sin(angles), np.zeros(4)], axis=1)


def drone_parts(spec: DroneSpec, beacon: FloatArray, yaw: float) -> tuple[BodyParts, FloatArray]:
    """The opaque parts (body, arms, motors, legs) and their colours ``(P, 3)``."""
    c = body_centre(spec, beacon)
    half = spec.body_thick_m / 2
    up = np.array([0.0, 0.0, -1.0])
    rows: list[tuple[FloatArray, FloatArray, float, float, bool, tuple[float, float, float]]] = [
        (c + half * up * -1, c + half * up, spec.body_radius_m, spec.body_radius_m, True, spec.body_colour)]
    for m in motor_axes(spec, c, yaw):
        rows.append((c, m, 0.012, 0.012, False, spec.arm_colour))
        rows.append((m + 0.005 * up, m + 0.035 * up, 0.02, 0.02, True, spec.body_colour))
    for k in range(2):  # two skids below the body, across the heading
        side = yaw + math.pi / 2 + k * math.pi
        foot = c + 0.07 * np.array([math.cos(side), math.sin(side), 0.0])
        rows.append((foot - 0.01 * up, foot - 0.06 * up, 0.008, 0.008, False, spec.arm_colour))
    parts = BodyParts(
        a=np.array([r[0] for r in rows]), b=np.array([r[1] for r in rows]),
        ra=np.array([r[2] for r in rows]), rb=np.array([r[3] for r in rows]),
        material=np.zeros(len(rows), np.int64), part=np.full(len(rows), _SEAT, np.int64),
        person=np.zeros(len(rows), bool), flat=np.array([r[4] for r in rows]),
    )
    return parts, np.array([r[5] for r in rows], dtype=float)


def disc_points(centre: FloatArray, radius: float, points: int = _DISC_POINTS) -> FloatArray:
    """``(points, 3)`` on a horizontal circle (pad frame)."""
    angles = np.linspace(0.0, 2 * math.pi, points, endpoint=False)
    return np.asarray(centre, float) + radius * np.stack([np.cos(angles), np.sin(angles), np.zeros(points)], axis=1)


def rotor_discs(spec: DroneSpec, beacon: FloatArray, yaw: float) -> list[FloatArray]:
    """Outlines of the four rotor discs, just above the motors."""
    c = body_centre(spec, beacon)
    return [disc_points(m + np.array([0.0, 0.0, -0.04]), spec.rotor_radius_m) for m in motor_axes(spec, c, yaw)]
