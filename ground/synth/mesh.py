"""Capsules and cylinders as quad meshes, their outward normals, colours and shading.

Every part is tessellated with the same ring profile (``RINGS`` rings of ``SEGMENTS`` vertices), so
all parts of all people of a frame are one array ``(P, RINGS, SEGMENTS, 3)`` and project at once.
Quads are wound so that the cross product of their diagonals points out of the surface.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ground.synth.people import HAIR, SHIRT, SKIN, TROUSERS, BodyParts, PersonSpec, PART_NAMES

FloatArray = NDArray[np.float64]

SEGMENTS = 8
# Ring profile of a round-ended capsule: fraction along the segment, offset along the axis in radii
# (sin of the cap latitude) and ring radius in radii (cos of the latitude).
_CAPSULE = (
    np.array([0, 0, 0, 0, 1 / 3, 2 / 3, 1, 1, 1, 1], dtype=float),
    np.array([-1, -0.866, -0.5, 0, 0, 0, 0, 0.5, 0.866, 1], dtype=float),
    np.array([0, 0.5, 0.866, 1, 1, 1, 1, 0.866, 0.5, 0], dtype=float),
)
# A flat-ended cylinder with the same number of rings.
_CYLINDER = (
    np.array([0, 0, 0, 0, 1 / 3, 2 / 3, 1, 1, 1, 1], dtype=float),
    np.zeros(10),
    np.array([0, 0.33, 0.67, 1, 1, 1, 1, 0.67, 0.33, 0], dtype=float),
)
RINGS = 10
_ANGLES = np.linspace(0.0, 2.0 * np.pi, SEGMENTS, endpoint=False)
_HEAD = PART_NAMES.index("head")
_FOREARMS = (PART_NAMES.index("forearm_l"), PART_NAMES.index("forearm_r"))


def tessellate(parts: BodyParts) -> FloatArray:
    """Vertices ``(P, RINGS, SEGMENTS, 3)`` of the parts' surfaces."""
    a, b = parts.a, parts.b
    axis = b - a
    length = np.linalg.norm(axis, axis=1)
    d = np.where(length[:, None] > 1e-9, axis / np.maximum(length, 1e-12)[:, None], [0.0, 0.0, -1.0])
    ref = np.where(np.abs(d[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    u = np.cross(d, ref)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(d, u)
    flat = parts.flat[:, None]
    frac = np.where(flat, _CYLINDER[0], _CAPSULE[0])  # (P, R)
    cap = np.where(flat, _CYLINDER[1], _CAPSULE[1])
    rad = np.where(flat, _CYLINDER[2], _CAPSULE[2])
    r_local = parts.ra[:, None] + (parts.rb - parts.ra)[:, None] * frac  # (P, R)
    centres = a[:, None, :] + d[:, None, :] * (length[:, None] * frac + r_local * cap)[..., None]
    ring = np.cos(_ANGLES)[:, None] * u[:, None, :] + np.sin(_ANGLES)[:, None] * v[:, None, :]  # (P, S, 3)
    return centres[:, :, None, :] + (r_local * rad)[:, :, None, None] * ring[:, None, :, :]


def quad_corners(vertices: NDArray[np.generic]) -> NDArray[np.generic]:
    """Corners ``(P, RINGS-1, SEGMENTS, 4, C)`` of every quad, wound outward-facing."""
    nxt = np.roll(vertices, -1, axis=2)
    return np.stack(
        [vertices[:, :-1], nxt[:, :-1], nxt[:, 1:], vertices[:, 1:]], axis=3
    )


def quad_normals(corners: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Centres and unit outward normals ``(..., 3)`` of quads ``(..., 4, 3)`` (zero if degenerate)."""
    centre = corners.mean(axis=-2)
    d1 = corners[..., 2, :] - corners[..., 0, :]
    d2 = corners[..., 1, :] - corners[..., 3, :]
    n = np.cross(d2, d1)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    return centre, np.where(norm > 1e-12, n / np.maximum(norm, 1e-12), 0.0)


def quad_albedo(spec: PersonSpec, parts: BodyParts, rng: np.random.Generator) -> FloatArray:
    """Colours ``(P, RINGS-1, SEGMENTS, 3)`` (BGR, 0..1) of a person's quads, textures included."""
    palette = np.asarray(spec.palette, dtype=float)
    n_parts = parts.a.shape[0]
    bands = np.arange(RINGS - 1)[None, :, None]
    segs = np.arange(SEGMENTS)[None, None, :]
    material = np.broadcast_to(parts.material[:, None, None], (n_parts, RINGS - 1, SEGMENTS)).copy()
    is_head = (parts.part == _HEAD)[:, None, None]
    material = np.where(is_head & (bands < 5), SKIN, material)
    if spec.long_sleeves:
        hands = np.isin(parts.part, _FOREARMS)[:, None, None] & (bands >= 7)
        material = np.where(hands, SKIN, material)
    colour = palette[material]
    jitter = rng.uniform(0.75, 1.1, size=material.shape)
    for mat, texture in ((SHIRT, spec.shirt_texture), (TROUSERS, spec.trouser_texture)):
        sel = material == mat
        if texture == "stripes":
            pattern = (bands % 2 == 1) & sel
        elif texture == "checks":
            pattern = ((bands + segs) % 2 == 1) & sel
        else:
            pattern = np.zeros_like(sel)
        second = np.clip(palette[mat] * 0.45 + (0.55 if palette[mat].mean() < 0.5 else 0.0), 0.0, 1.0)
        colour = np.where(pattern[..., None], second, colour)
        if texture == "speckle":
            colour = np.where(sel[..., None], colour * jitter[..., None], colour)
    hair_sel = material == HAIR
    colour = np.where(hair_sel[..., None], colour * jitter[..., None], colour)
    return np.clip(colour, 0.0, 1.0)


def shade(normals: FloatArray, light_dir: FloatArray, ambient: float, bounce: float) -> FloatArray:
    """Lambert intensity of quads with ``normals`` lit from ``light_dir`` (towards the light).

    ``bounce`` adds light reflected up from the ground, so undersides are not black.
    """
    key = np.clip(normals @ light_dir, 0.0, None)
    up_from_ground = np.clip(normals[..., 2], 0.0, None)  # normals pointing down see the floor
    return ambient + (1.0 - ambient) * key + bounce * up_from_ground
