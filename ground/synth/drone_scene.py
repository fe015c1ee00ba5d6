"""Recordings with the drone above the pad: a person recording's plan with a drone added.

:func:`plan_drone_recording` plans a recording as :func:`ground.synth.scene.plan_recording` does and
adds a :class:`~ground.synth.drone.DronePlan` drawn from its own random stream, so the scene around
it (people, props, light) is the one the same seed gives without a drone. ``sun_near_drone`` moves
an outdoor scene's sun to 4-12 degrees from the drone's direction at the first frame (the
hardest light for finding a beacon), with lens glare.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ground.synth.backgrounds import OutdoorSite
from ground.synth.drone import DronePlan, DroneSpec, random_drone_track
from ground.synth.scene import RecordingPlan, plan_recording


def plan_drone_recording(
    recording_id: str, seed: int, frames: int, *, heights: tuple[float, float] = (1.0, 5.0),
    max_offset_m: float = 3.0, min_offset_m: float = 0.0, sun_near_drone: bool = False, glare: float = 0.0,
    **kwargs: object,
) -> RecordingPlan:
    """A recording with a drone whose beacon stays ``heights`` metres above the ground."""
    plan = plan_recording(recording_id, seed, frames, **kwargs)  # type: ignore[arg-type]
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xD20E]))
    track = random_drone_track(rng, plan.times, heights=heights, camera_height=plan.camera_height,
                               max_offset_m=max_offset_m, min_offset_m=min_offset_m)
    scene, look = plan.scene, plan.look
    if sun_near_drone and isinstance(scene, OutdoorSite):
        n, e, d = float(track.north[0]), float(track.east[0]), float(track.down[0])
        off, turn = math.radians(rng.uniform(4.0, 12.0)), rng.uniform(-math.pi, math.pi)
        az = math.atan2(e, n) + off * math.cos(turn)
        el = math.atan2(-d, math.hypot(n, e)) + off * math.sin(turn)
        el = min(max(el, math.radians(10.0)), math.radians(85.0))
        scene = replace(scene, sun_azimuth=az, sun_elevation=el)
        look = replace(look, light_dir=(math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), -math.sin(el)))
    return replace(plan, scene=scene, look=look, drone=DronePlan(DroneSpec(), track, glare=glare))
