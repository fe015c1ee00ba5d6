"""Frames of a planned recording: people and props drawn over the precomputed background.

Each object is a quad mesh projected through the fisheye. Objects are painted far to near (by
ground distance from the camera) and the quads of one object far to near, back faces culled, with
``cv2.fillConvexPoly`` into a 4-channel image whose fourth channel records which object owns each
pixel. Right after an object is painted its pixels are its unoccluded mask; at the end of the frame
what is left of them is its visible mask. Motion blur, sensor noise and the circle's edge follow.
A scene with a drone (``plan.drone``) has it painted in the same order by
:class:`ground.synth.drone_draw.DronePainter`; a scene without one renders exactly as before.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from ground.synth.backgrounds import render_background
from ground.synth.drone_draw import DronePainter
from ground.synth.labels import PersonLabel, RenderedFrame, mask_box, mask_outline, normalise_box
from ground.synth.mesh import quad_albedo, quad_corners, quad_normals, shade, tessellate
from ground.synth.people import BodyParts, body_parts
from ground.synth.scene import RecordingPlan

_SHIFT = 4  # fixed-point bits of polygon vertices
_PROP_ID = 255
_DRONE = -10_000  # the drone's entry in the paint order


class RecordingRenderer:
    """Renders the frames of one :class:`RecordingPlan`; the background is built once."""

    def __init__(self, plan: RecordingPlan) -> None:
        self.plan = plan
        cam = plan.camera
        look = plan.look
        self._circle = cam.circle_mask()
        self._circle3 = np.repeat(self._circle[..., None], 3, axis=2).astype(np.uint8)
        cols = np.arange(cam.width) + 0.5
        rows = np.arange(cam.height) + 0.5
        rr = np.hypot(cols[None, :] - cam.cx, rows[:, None] - cam.cy) / cam.radius
        self._vignette = np.where(rr <= 1.0, 1.0 - look.vignette * rr**2, 0.0).astype(np.float32)
        self._gain = look.gain * np.asarray(look.tint)
        bg = render_background(cam, plan.scene, plan.camera_height)
        bg = bg * self._gain * self._vignette[..., None]
        self._bg = np.clip(bg * 255.0, 0, 255).astype(np.uint8)
        self._bg4 = np.zeros((cam.height, cam.width, 4), np.uint8)
        self._bg4[..., :3] = self._bg
        # sensor noise: a bank drawn once, read at a different offset each frame (cheap, seeded)
        noise_rng = np.random.default_rng(np.random.SeedSequence([plan.seed, 0x4015E]))
        self._noise = [
            np.round(noise_rng.normal(0.0, look.noise_sigma, (cam.height + 64, cam.width + 64, 3))).astype(np.int16)
            for _ in range(2)
        ] if look.noise_sigma > 0 else []
        self._light = np.asarray(look.light_dir, dtype=float)
        self._light /= np.linalg.norm(self._light)
        rng = np.random.default_rng(np.random.SeedSequence([plan.seed, 0xA1BE]))
        self._albedo = []
        for spec in plan.people:
            sitting = body_parts(spec, 0.0, 0.0, 0.0, "sitting", ground_down=plan.camera_height)
            self._albedo.append(quad_albedo(spec, sitting, rng))
        self._props = []
        for prop in plan.props:
            albedo = np.broadcast_to(np.asarray(prop.colour), (*prop.parts.a.shape[:1], 9, 8, 3))
            albedo = albedo * rng.uniform(0.85, 1.1, size=albedo.shape[:-1])[..., None]
            polys, colours, _, _ = self._draw_list(prop.parts, albedo, _PROP_ID)
            self._props.append((math.hypot(prop.north, prop.east), polys, colours))
        self._drone = None if plan.drone is None else DronePainter(
            plan.drone, cam, plan.scene, gain=self._gain, exposure_s=look.exposure_s, seed=plan.seed,
            camera_height=plan.camera_height)

    # ------------------------------------------------------------------ geometry
    def _draw_list(
        self, parts: BodyParts, albedo: NDArray[np.float64], owner: int
    ) -> tuple[NDArray[np.int32], list[list[int]], NDArray[np.float64], tuple[int, int, int, int]]:
        """Front-facing quads of ``parts`` in paint order: fixed-point polygons, colours, depths, ROI."""
        cam = self.plan.camera
        look = self.plan.look
        vertices = tessellate(parts)
        corners = quad_corners(vertices)
        centres, normals = quad_normals(corners)
        pixels = cam.project(vertices, frame="pad")
        pix_corners = quad_corners(pixels)
        rel = centres  # the camera is the pad-frame origin
        front = (np.einsum("...k,...k->...", normals, rel) < 0) & np.any(normals != 0, axis=-1)
        light = shade(normals, self._light, look.ambient, look.bounce)
        pc = pix_corners.mean(axis=-2)
        col_i = np.clip(pc[..., 0].astype(np.int64), 0, cam.width - 1)
        row_i = np.clip(pc[..., 1].astype(np.int64), 0, cam.height - 1)
        vig = self._vignette[row_i, col_i]
        colour = albedo[: parts.a.shape[0]] * (light * vig)[..., None] * self._gain
        colour = np.clip(colour * 255.0, 0, 255).astype(np.int64)
        sel = front.reshape(-1)
        polys_f = pix_corners.reshape(-1, 4, 2)[sel]
        depth = np.linalg.norm(rel.reshape(-1, 3)[sel], axis=1)
        colour = colour.reshape(-1, 3)[sel]
        order = np.argsort(-depth, kind="stable")
        polys = np.round((polys_f[order] - 0.5) * (1 << _SHIFT)).astype(np.int32)
        ids = np.full((len(order), 1), owner, np.int64)
        colours = np.concatenate([colour[order], ids], axis=1).tolist()
        if len(polys_f):
            x0 = int(max(0, math.floor(polys_f[..., 0].min()) - 1))
            y0 = int(max(0, math.floor(polys_f[..., 1].min()) - 1))
            x1 = int(min(cam.width, math.ceil(polys_f[..., 0].max()) + 2))
            y1 = int(min(cam.height, math.ceil(polys_f[..., 1].max()) + 2))
        else:
            x0 = y0 = x1 = y1 = 0
        return polys, colours, depth[order], (x0, y0, max(x0, x1), max(y0, y1))

    # ------------------------------------------------------------------ frames
    def render(self, index: int) -> RenderedFrame:
        """Frame ``index`` of the recording with its labels."""
        plan = self.plan
        if not 0 <= index < plan.frames:
            raise IndexError(f"frame {index} is outside the recording's {plan.frames} frames")
        cam = plan.camera
        img4 = self._bg4.copy()
        objects: list[tuple[float, int]] = []  # (ground distance, index; -1 - i for props)
        draws = []
        for k, (spec, track) in enumerate(zip(plan.people, plan.tracks)):
            parts = body_parts(
                spec, float(track.north[index]), float(track.east[index]), float(track.heading[index]),
                track.pose[index], float(track.phase[index]), ground_down=plan.camera_height,
            )
            draws.append(self._draw_list(parts, self._albedo[k], k + 1))
            objects.append((math.hypot(track.north[index], track.east[index]), k))
        for j, (dist, _, _) in enumerate(self._props):
            objects.append((dist, -1 - j))
        if self._drone is not None:
            objects.append((self._drone.ground_distance(index), _DRONE))
        objects.sort(key=lambda o: -o[0])
        full_count = [0] * len(plan.people)
        full_box: list[tuple[float, float, float, float] | None] = [None] * len(plan.people)
        for _, idx in objects:
            if idx == _DRONE:
                self._drone.paint(img4, index, self._draw_list, self._circle)  # type: ignore[union-attr]
                continue
            if idx < 0:
                _, polys, colours = self._props[-1 - idx]
                for poly, colour in zip(polys, colours):
                    cv2.fillConvexPoly(img4, poly, colour, cv2.LINE_8, _SHIFT)
                continue
            polys, colours, _, (x0, y0, x1, y1) = draws[idx]
            for poly, colour in zip(polys, colours):
                cv2.fillConvexPoly(img4, poly, colour, cv2.LINE_8, _SHIFT)
            roi = (img4[y0:y1, x0:x1, 3] == idx + 1) & self._circle[y0:y1, x0:x1]
            full_count[idx] = int(np.count_nonzero(roi))
            full_box[idx] = mask_box(roi, (x0, y0))
        image = cv2.cvtColor(img4, cv2.COLOR_BGRA2BGR)
        owner = img4[..., 3]
        labels = []
        for k, (spec, track) in enumerate(zip(plan.people, plan.tracks)):
            x0, y0, x1, y1 = draws[k][3]
            visible = (owner[y0:y1, x0:x1] == k + 1) & self._circle[y0:y1, x0:x1]
            self._motion_blur(image, visible, (x0, y0), k, index)
            count = int(np.count_nonzero(visible))
            box = mask_box(visible, (x0, y0))
            fb = full_box[k]
            labels.append(PersonLabel(
                track_id=spec.track_id,
                box=None if box is None else normalise_box(box, cam.width, cam.height),
                box_full=None if fb is None else normalise_box(fb, cam.width, cam.height),
                outline=mask_outline(visible, (x0, y0)),
                north=float(track.north[index]),
                east=float(track.east[index]),
                distance=float(math.hypot(track.north[index], track.east[index])),
                height_m=spec.height_m,
                pose=track.pose[index],
                visibility=count / full_count[k] if full_count[k] else 0.0,
                visible_pixels=count,
            ))
        drone = None
        if self._drone is not None:
            drone = self._drone.finish(image, owner, self._circle, index, self._smear)
        self._add_noise(image, index)
        cv2.multiply(image, self._circle3, dst=image)
        return RenderedFrame(plan.recording_id, index, float(plan.times[index]), image, tuple(labels), drone)

    def _motion_blur(
        self, image: NDArray[np.uint8], mask: NDArray[np.bool_], offset: tuple[int, int], k: int, index: int
    ) -> None:
        plan = self.plan
        track = plan.tracks[k]
        speed = float(track.speed[index])
        if speed <= 0 or not mask.any():
            return
        h = plan.people[k].height_m
        heading = float(track.heading[index])
        mid = np.array([track.north[index], track.east[index], plan.camera_height - 0.5 * h])
        step = speed * plan.look.exposure_s * np.array([math.cos(heading), math.sin(heading), 0.0])
        a, b = plan.camera.project(np.stack([mid - step, mid]), frame="pad")
        self._smear(image, mask, offset, b - a)

    def _smear(
        self, image: NDArray[np.uint8], mask: NDArray[np.bool_], offset: tuple[int, int], d: NDArray[np.float64]
    ) -> None:
        """Smear the pixels of ``mask`` (placed at ``offset``) along ``d`` pixels over the background."""
        length = float(np.hypot(*d))
        if length < 1.5:
            return
        size = int(math.ceil(length)) | 1
        kernel = np.zeros((size, size), np.float32)
        c = size // 2
        cv2.line(kernel, (int(round(c - d[0] / 2)), int(round(c - d[1] / 2))),
                 (int(round(c + d[0] / 2)), int(round(c + d[1] / 2))), 1.0, 1)
        kernel /= kernel.sum()
        ox, oy = offset
        pad = size
        hgt, wid = mask.shape
        y0, x0 = max(0, oy - pad), max(0, ox - pad)
        y1, x1 = min(image.shape[0], oy + hgt + pad), min(image.shape[1], ox + wid + pad)
        m = np.zeros((y1 - y0, x1 - x0), np.float32)
        m[oy - y0: oy - y0 + hgt, ox - x0: ox - x0 + wid] = mask
        patch = image[y0:y1, x0:x1].astype(np.float32)
        alpha = cv2.filter2D(m, -1, kernel)
        smeared = cv2.filter2D(patch * m[..., None], -1, kernel)
        behind = self._bg[y0:y1, x0:x1].astype(np.float32)
        out = smeared + behind * (1.0 - alpha[..., None])
        region = (alpha > 1e-3)[..., None]
        image[y0:y1, x0:x1] = np.where(region, np.clip(out, 0, 255), patch).astype(np.uint8)

    def _add_noise(self, image: NDArray[np.uint8], index: int) -> None:
        if not self._noise:
            return
        pick = np.random.default_rng(np.random.SeedSequence([self.plan.seed, index, 0x401])).integers(0, 64, 3)
        h, w = image.shape[:2]
        bank = self._noise[int(pick[0]) % len(self._noise)]
        noise = bank[pick[1]:pick[1] + h, pick[2]:pick[2] + w]
        cv2.add(image, noise, dst=image, dtype=cv2.CV_8U)


def render_frames(plan: RecordingPlan) -> list[RenderedFrame]:
    """All frames of a recording (convenience for small plans and tests)."""
    renderer = RecordingRenderer(plan)
    return [renderer.render(i) for i in range(plan.frames)]
