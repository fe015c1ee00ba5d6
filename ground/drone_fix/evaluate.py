"""Scoring the drone fix on rendered frames: recall and localization error by height and light.

Each cell of the table is a set of rendered recordings (:func:`ground.synth.drone_scene.plan_drone_recording`)
with the drone's beacon at one height band above the ground, under one condition:

- ``plain``: indoor and outdoor scenes as generated, the drone within 3 m of the pad;
- ``sun``: outdoor, the sun 4-12 degrees from the drone with lens glare (veil and ghosts);
- ``low``: the drone 10-30 degrees above the horizon (up to 9 m out), where people and props hide it
  partly and the size of a beacon pixel on the ground is largest.

The fixer gets what the pipeline gets: every frame, and at 2 Hz the vehicle's reported position
(its LANDING_STATE) with a horizontal drift of 0.5-2.5 m per recording and a height error of
``height_sd`` (Gaussian). A frame counts when some of the beacon shows (frames where the drone shows
but its beacon is hidden are counted apart); a fix is right when its ray lies within ``right_deg``
of the true one (it is then scored), wrong otherwise (it found something else). The ray error is
the angle between the fix's ray and the true one, in degrees; the horizontal error is given twice,
with the ray intersected at the true height (the camera's share) and as sent (with the reported
height, whose error grows as the drone nears the horizon).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ground.drone_fix.fixer import DroneFixer, FixerConfig
from ground.synth.drone_scene import plan_drone_recording
from ground.synth.renderer import RecordingRenderer

CONDITIONS = ("plain", "sun", "low")
HEIGHTS = (1.0, 2.0, 3.0, 4.0, 5.0)


@dataclass(frozen=True)
class CellResult:
    height_m: float
    condition: str
    frames: int  # frames in which the beacon shows
    hidden: int  # frames in which the drone shows but its beacon does not
    found: int
    right: int
    wrong: int
    bearing_p50_deg: float
    bearing_p95_deg: float
    horiz_true_h_p50_m: float
    horiz_true_h_p95_m: float
    horiz_sent_p50_m: float
    horiz_sent_p95_m: float
    ms_per_frame: float
    pixels_per_frame: float

    @property
    def recall(self) -> float:
        return self.right / self.frames if self.frames else 0.0


def _plan(condition: str, height: float, seed: int, frames: int, size: int, fps: float):
    band = (max(0.6, height - 0.5), height + 0.5)
    if condition == "plain":
        return plan_drone_recording(f"{condition}{height:g}-{seed}", seed, frames, heights=band, size=(size, size),
                                    fps=fps, people=(0, 3))
    if condition == "sun":
        return plan_drone_recording(f"{condition}{height:g}-{seed}", seed, frames, heights=band, size=(size, size),
                                    fps=fps, people=(0, 3), kind="outdoor", sun_near_drone=True, glare=1.0)
    if condition == "low":
        low = height / math.tan(math.radians(30.0))
        high = max(low + 0.5, min(9.0, height / math.tan(math.radians(10.0))))
        return plan_drone_recording(f"{condition}{height:g}-{seed}", seed, frames, heights=band, size=(size, size),
                                    fps=fps, people=(2, 5), min_offset_m=min(low, 8.5), max_offset_m=high)
    raise ValueError(f"unknown condition {condition!r}; expected one of {CONDITIONS}")


def _p(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def evaluate_cell(condition: str, height: float, *, recordings: int, frames: int, seed: int = 0, size: int = 640,
                  fps: float = 15.0, height_sd: float = 0.1, right_deg: float = 2.0,
                  config: FixerConfig | None = None) -> CellResult:
    """One cell of the table (see the module's docstring)."""
    shown = hidden = found = right = wrong = 0
    bearing: list[float] = []
    true_h: list[float] = []
    sent: list[float] = []
    took = 0.0
    pixels = 0
    for k in range(recordings):
        rec_seed = seed * 100_003 + int(height * 1000) * 101 + CONDITIONS.index(condition) * 7 + k
        plan = _plan(condition, height, rec_seed, frames, size, fps)
        rng = np.random.default_rng(np.random.SeedSequence([rec_seed, 0xE7A1]))
        drift = rng.uniform(0.5, 2.5) * np.array([math.cos(a := rng.uniform(-math.pi, math.pi)), math.sin(a)])
        renderer = RecordingRenderer(plan)
        fixer = DroneFixer(config)
        report_every = max(1, int(round(fps / 2.0)))
        cam = plan.camera
        for i in range(plan.frames):
            frame = renderer.render(i)
            d = frame.drone
            assert d is not None
            if i % report_every == 0:  # LANDING_STATE: the vehicle's own (drifted) estimate
                fixer.observe_vehicle(d.north + drift[0], d.east + drift[1],
                                      d.down + fixer.config.beacon_landed_m + rng.normal(0.0, height_sd), frame.t)
            before = fixer.stats.searched_pixels
            t0 = time.perf_counter()
            result = fixer.process(frame.image, cam, t=frame.t, frame_seq=i, time_boot_ms=int(frame.t * 1000), pad_id=1)
            took += time.perf_counter() - t0
            pixels += fixer.stats.searched_pixels - before
            if d.beacon_visibility <= 0.0:
                hidden += d.visibility > 0.0
                continue
            shown += 1
            if result is None:
                continue
            found += 1
            fix = result.fix
            truth = np.array([d.north, d.east, d.down])
            ray = np.array(fix.direction)
            angle = math.degrees(math.acos(float(np.clip(ray @ truth / np.linalg.norm(truth), -1.0, 1.0))))
            if angle >= right_deg:
                wrong += 1
                continue
            right += 1
            bearing.append(angle)
            err = math.hypot(fix.position[0] - d.north, fix.position[1] - d.east)
            at_true = ray * (-d.down / -ray[2])
            true_h.append(math.hypot(at_true[0] - d.north, at_true[1] - d.east))
            sent.append(err)
    total = recordings * frames
    return CellResult(height, condition, shown, hidden, found, right, wrong, _p(bearing, 50), _p(bearing, 95),
                      _p(true_h, 50), _p(true_h, 95), _p(sent, 50), _p(sent, 95),
                      1000.0 * took / total if total else 0.0, pixels / total if total else 0.0)


def evaluate(*, recordings: int = 6, frames: int = 20, seed: int = 0, size: int = 640,
             heights: tuple[float, ...] = HEIGHTS, conditions: tuple[str, ...] = CONDITIONS,
             height_sd: float = 0.1) -> list[CellResult]:
    return [evaluate_cell(c, h, recordings=recordings, frames=frames, seed=seed, size=size, height_sd=height_sd)
            for c in conditions for h in heights]


def markdown_table(cells: list[CellResult]) -> str:
    head = ("| height | condition | frames (beacon shows) | beacon hidden | recall | wrong fixes | ray err p50 / p95 | "
            "horizontal err at true height p50 / p95 | horizontal err as sent p50 / p95 | ms / frame | "
            "pixels searched / frame |\n| ---: | --- | ---: | ---: | ---: | ---: | --- | --- | --- | ---: | ---: |")
    rows = [head]
    for c in cells:
        rows.append(
            f"| {c.height_m:g} m | {c.condition} | {c.frames} | {c.hidden} | {c.recall:.3f} | {c.wrong} | "
            f"{c.bearing_p50_deg:.2f}° / {c.bearing_p95_deg:.2f}° | {c.horiz_true_h_p50_m:.3f} / "
            f"{c.horiz_true_h_p95_m:.3f} m | {c.horiz_sent_p50_m:.3f} / {c.horiz_sent_p95_m:.3f} m | "
            f"{c.ms_per_frame:.2f} | {c.pixels_per_frame:,.0f} |")
    return "\n".join(rows)
