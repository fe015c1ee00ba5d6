"""Painting the drone into a frame: rotors blended, body drawn like a person, the beacon lit.

:class:`DronePainter` is the renderer's part for a scene with a drone (:class:`DronePlan`). In paint
order (far to near, as the camera below sees it): the spinning rotor discs, blended over what lies
behind them; the body, arms, motors and legs, through the renderer's own quad drawing; the beacon,
an emissive disc. The owner channel marks the drone (:data:`DRONE_ID`) and the beacon
(:data:`BEACON_ID`) so that their visible masks and boxes are known after the frame. Then
:meth:`DronePainter.finish` smears the drone by its motion during the exposure, adds the beacon's
bloom, and the glare of the sun when it is in view (a veil around it and ghosts along the line
through the centre), and returns the label.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from ground.synth.backgrounds import OutdoorSite
from ground.synth.drone import DronePlan, disc_points, drone_parts, rotor_discs
from ground.synth.labels import DroneLabel, mask_box, normalise_box
from ground.synth.people import BodyParts
from panodock.fisheye import FisheyeCamera

DRONE_ID = 254
BEACON_ID = 253
_SHIFT = 4

DrawList = Callable[[BodyParts, NDArray[np.float64], int], tuple]
Smear = Callable[[NDArray[np.uint8], NDArray[np.bool_], tuple[int, int], NDArray[np.float64]], None]


@dataclass
class _Painted:
    roi: tuple[int, int, int, int]
    full_count: int
    full_box: tuple[float, float, float, float] | None
    beacon_count: int


class DronePainter:
    """Draws one recording's drone; ``gain`` is the sensor's BGR gain, ``exposure_s`` its shutter."""

    def __init__(self, plan: DronePlan, camera: FisheyeCamera, scene: object, *, gain: NDArray[np.float64],
                 exposure_s: float, seed: int, camera_height: float) -> None:
        self.plan = plan
        self.camera_height = camera_height
        self.camera = camera
        self.gain = np.asarray(gain, float)
        self.exposure_s = exposure_s
        spec = plan.spec
        self._rotor_bgr = np.clip(np.asarray(spec.rotor_colour) * self.gain * 255.0, 0, 255)
        self._beacon_bgr = np.clip(np.asarray(spec.beacon_colour) * spec.beacon_gain * self.gain * 255.0, 0, 255)
        self._glare = self._glare_image(scene, seed) if plan.glare > 0 else None
        self._painted: _Painted | None = None

    def beacon(self, index: int) -> NDArray[np.float64]:
        t = self.plan.track
        return np.array([t.north[index], t.east[index], t.down[index]])

    def ground_distance(self, index: int) -> float:
        t = self.plan.track
        return math.hypot(float(t.north[index]), float(t.east[index]))

    # ------------------------------------------------------------------ painting
    def paint(self, img4: NDArray[np.uint8], index: int, draw_list: DrawList, circle: NDArray[np.bool_]) -> None:
        """Paint the drone of frame ``index`` into ``img4`` (BGR + owner)."""
        spec = self.plan.spec
        beacon = self.beacon(index)
        yaw = float(self.plan.track.yaw[index])
        cam = self.camera
        for outline in rotor_discs(spec, beacon, yaw):
            self._blend_poly(img4, cam.project(outline, frame="pad"), self._rotor_bgr, spec.rotor_alpha)
        parts, colours = drone_parts(spec, beacon, yaw)
        albedo = np.broadcast_to(colours[:, None, None, :], (len(colours), 9, 8, 3))
        polys, cols, _, roi = draw_list(parts, albedo, DRONE_ID)
        for poly, colour in zip(polys, cols):
            cv2.fillConvexPoly(img4, poly, colour, cv2.LINE_8, _SHIFT)
        px = cam.project(disc_points(beacon, spec.beacon_radius_m), frame="pad")
        if np.all(np.isfinite(px)):
            colour = [int(v) for v in self._beacon_bgr] + [BEACON_ID]
            cv2.fillPoly(img4, [np.round((px - 0.5) * (1 << _SHIFT)).astype(np.int32)], colour, cv2.LINE_8, _SHIFT)
        x0, y0, x1, y1 = self._roi(index, roi)
        owner = img4[y0:y1, x0:x1, 3]
        mine = ((owner == DRONE_ID) | (owner == BEACON_ID)) & circle[y0:y1, x0:x1]
        beacon_count = int(np.count_nonzero((owner == BEACON_ID) & circle[y0:y1, x0:x1]))
        self._painted = _Painted((x0, y0, x1, y1), int(np.count_nonzero(mine)), mask_box(mine, (x0, y0)),
                                 beacon_count)

    def _roi(self, index: int, body_roi: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
        """A box holding the rotors as well as the body."""
        spec = self.plan.spec
        cam = self.camera
        outline = disc_points(self.beacon(index), spec.arm_m + spec.rotor_radius_m + 0.02, 32)
        px = cam.project(np.concatenate([outline, outline - [0.0, 0.0, 0.1]]), frame="pad")
        x0 = int(max(0, min(body_roi[0], math.floor(np.nanmin(px[:, 0])) - 2)))
        y0 = int(max(0, min(body_roi[1], math.floor(np.nanmin(px[:, 1])) - 2)))
        x1 = int(min(cam.width, max(body_roi[2], math.ceil(np.nanmax(px[:, 0])) + 3)))
        y1 = int(min(cam.height, max(body_roi[3], math.ceil(np.nanmax(px[:, 1])) + 3)))
        return x0, y0, max(x0, x1), max(y0, y1)

    def _blend_poly(self, img4: NDArray[np.uint8], px: NDArray[np.float64], bgr: NDArray[np.float64],
                    alpha: float) -> None:
        if not np.all(np.isfinite(px)):
            return
        h, w = img4.shape[:2]
        x0, y0 = max(0, int(px[:, 0].min()) - 1), max(0, int(px[:, 1].min()) - 1)
        x1, y1 = min(w, int(px[:, 0].max()) + 2), min(h, int(px[:, 1].max()) + 2)
        if x1 <= x0 or y1 <= y0:
            return
        mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
        cv2.fillPoly(mask, [np.round((px - [x0, y0] - 0.5) * (1 << _SHIFT)).astype(np.int32)], 1, cv2.LINE_8, _SHIFT)
        sel = mask.astype(bool)
        patch = img4[y0:y1, x0:x1]
        patch[..., :3][sel] = np.clip((1 - alpha) * patch[..., :3][sel] + alpha * bgr, 0, 255).astype(np.uint8)
        patch[..., 3][sel] = DRONE_ID

    # ------------------------------------------------------------------ after the frame
    def finish(self, image: NDArray[np.uint8], owner: NDArray[np.uint8], circle: NDArray[np.bool_], index: int,
               smear: Smear) -> DroneLabel:
        """Blur, bloom and glare on the composed ``image``; the drone's label."""
        painted = self._painted
        assert painted is not None, "paint() first"
        cam = self.camera
        x0, y0, x1, y1 = painted.roi
        own = owner[y0:y1, x0:x1]
        inside = circle[y0:y1, x0:x1]
        visible = ((own == DRONE_ID) | (own == BEACON_ID)) & inside
        beacon_vis = (own == BEACON_ID) & inside
        beacon = self.beacon(index)
        step = self.plan.track.velocity[index] * self.exposure_s
        a, b = cam.project(np.stack([beacon - step, beacon]), frame="pad")
        smear(image, visible, (x0, y0), b - a)
        self._bloom(image, beacon_vis, (x0, y0))
        if self._glare is not None:
            cv2.add(image, self._glare, dst=image)
        box = mask_box(visible, (x0, y0))
        count = int(np.count_nonzero(visible))
        bcount = int(np.count_nonzero(beacon_vis))
        t = self.plan.track
        pixel = cam.project(beacon, frame="pad")
        return DroneLabel(
            north=float(t.north[index]), east=float(t.east[index]), down=float(t.down[index]),
            height_m=self.camera_height - float(t.down[index]), box=None if box is None else normalise_box(box, cam.width, cam.height),
            box_full=None if painted.full_box is None else normalise_box(painted.full_box, cam.width, cam.height),
            beacon_pixel=(float(pixel[0]), float(pixel[1])),
            beacon_visibility=bcount / painted.beacon_count if painted.beacon_count else 0.0,
            visibility=count / painted.full_count if painted.full_count else 0.0,
        )

    def _bloom(self, image: NDArray[np.uint8], mask: NDArray[np.bool_], offset: tuple[int, int]) -> None:
        if not mask.any():
            return
        size = math.sqrt(float(np.count_nonzero(mask)))
        sigma = 1.0 + 0.35 * size
        pad = int(math.ceil(3 * sigma)) + 1
        ox, oy = offset
        h, w = mask.shape
        y0, x0 = max(0, oy - pad), max(0, ox - pad)
        y1, x1 = min(image.shape[0], oy + h + pad), min(image.shape[1], ox + w + pad)
        m = np.zeros((y1 - y0, x1 - x0), np.float32)
        m[oy - y0: oy - y0 + h, ox - x0: ox - x0 + w] = mask
        glow = cv2.GaussianBlur(m, (0, 0), sigma)
        glow *= 1.0 / max(float(glow.max()), 1e-6)
        glow *= 1.0 - m  # the glow around the disc; the disc itself is lit already
        add = glow[..., None] * (0.7 * self._beacon_bgr.astype(np.float32))
        patch = image[y0:y1, x0:x1].astype(np.float32)
        image[y0:y1, x0:x1] = np.clip(patch + add, 0, 255).astype(np.uint8)

    def _glare_image(self, scene: object, seed: int) -> NDArray[np.uint8] | None:
        """Veiling glare and ghosts of the sun (an outdoor scene's), fixed for the recording."""
        if not isinstance(scene, OutdoorSite):
            return None
        cam = self.camera
        el, az = scene.sun_elevation, scene.sun_azimuth
        sun = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), -math.sin(el)])
        su, sv = cam.project(sun, frame="pad")
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0x61A4E]))
        cols = np.arange(cam.width) + 0.5
        rows = np.arange(cam.height) + 0.5
        dist = np.hypot(cols[None, :] - su, rows[:, None] - sv)
        veil = self.plan.glare * 110.0 * np.exp(-dist / (0.18 * cam.radius))
        out = np.repeat(veil[..., None], 3, axis=2) * np.array([0.95, 0.97, 1.0])
        to_centre = np.array([cam.cx - su, cam.cy - sv])
        for t in (0.6, 1.3, 1.7):
            gx, gy = su + t * to_centre[0], sv + t * to_centre[1]
            r = rng.uniform(0.02, 0.07) * cam.radius
            tint = rng.uniform(0.4, 1.0, 3)
            ghost = np.clip(1.0 - dist_from(cols, rows, gx, gy) / r, 0.0, 1.0) ** 0.5
            out += ghost[..., None] * tint * self.plan.glare * rng.uniform(25.0, 60.0)
        out *= cam.circle_mask()[..., None]
        return np.clip(out, 0, 255).astype(np.uint8)


def dist_from(cols: NDArray[np.float64], rows: NDArray[np.float64], x: float, y: float) -> NDArray[np.float64]:
    return np.hypot(cols[None, :] - x, rows[:, None] - y)
