"""Static backgrounds seen by the upward fisheye: an indoor room or an outdoor ground and sky.

The background of a recording is ray-cast once: every pixel inside the circle is unprojected to a
pad-frame ray, the ray is intersected with the floor, walls and ceiling (indoor) or the ground, the
skyline and the sky (outdoor), and the hit is coloured by procedural textures. Colours are BGR in
0..1 before the recording's exposure and white balance are applied by the caller.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from panodock.fisheye import FisheyeCamera

FloatArray = NDArray[np.float64]
Colour = tuple[float, float, float]


@dataclass(frozen=True)
class IndoorRoom:
    """A box room around the camera (metres in the pad frame) with ceiling light panels."""

    north_min: float
    north_max: float
    east_min: float
    east_max: float
    ceiling_height: float
    floor_colour: Colour
    wall_colour: Colour
    ceiling_colour: Colour
    floor_tile: float  # tile size in metres; 0 for a plain floor
    light_spacing: float
    texture_seed: int


@dataclass(frozen=True)
class OutdoorSite:
    """Open ground with a skyline (buildings or trees), a sky with clouds and a sun."""

    ground_colour: Colour
    ground_tile: float  # paving size in metres; 0 for grass or asphalt
    horizon_colour: Colour
    zenith_colour: Colour
    sun_azimuth: float  # radians, clockwise from north
    sun_elevation: float  # radians above the horizon
    cloud_cover: float  # 0..1
    skyline: str  # "buildings" or "trees"
    texture_seed: int


Scene = IndoorRoom | OutdoorSite


def render_background(camera: FisheyeCamera, scene: Scene, camera_height: float) -> FloatArray:
    """Background ``(height, width, 3)`` BGR in 0..1; pixels outside the circle are 0.

    ``camera_height`` is the height of the optical centre above the ground in metres.
    """
    if camera_height <= 0:
        raise ValueError(f"camera height above the ground must be positive, got {camera_height}")
    mask = camera.circle_mask()
    rows, cols = np.nonzero(mask)
    pixels = np.stack([cols + 0.5, rows + 0.5], axis=1)
    rays = camera.unproject(pixels, frame="pad")
    rng = np.random.default_rng(scene.texture_seed)
    if isinstance(scene, IndoorRoom):
        colours = _indoor(rays, scene, camera_height, rng)
    elif isinstance(scene, OutdoorSite):
        colours = _outdoor(rays, scene, camera_height, rng)
    else:
        raise ValueError(f"unknown scene type {type(scene).__name__}")
    out = np.zeros((camera.height, camera.width, 3))
    out[rows, cols] = colours
    return out


def noise_texture(rng: np.random.Generator, size: int = 256, octaves: int = 4) -> NDArray[np.float32]:
    """Periodic value noise in 0..1, ``(size, size)`` float32 (it tiles without seams)."""
    total = np.zeros((size, size), np.float32)
    weight = 0.0
    x = np.arange(size, dtype=np.float32)
    for octave in range(octaves):
        cells = 4 * 2**octave
        grid = rng.random((cells, cells)).astype(np.float32)
        u = x * cells / size
        i0 = np.floor(u).astype(np.int64) % cells
        i1 = (i0 + 1) % cells
        f = u - np.floor(u)
        f = f * f * (3 - 2 * f)  # smooth steps between cells
        rows = grid[i0] * (1 - f)[:, None] + grid[i1] * f[:, None]  # (size, cells)
        layer = rows[:, i0] * (1 - f)[None, :] + rows[:, i1] * f[None, :]
        amp = 0.5**octave
        total += amp * layer
        weight += amp
    return total / weight


def _lookup(tex: NDArray[np.float32], a: FloatArray, b: FloatArray, scale: float) -> FloatArray:
    n = tex.shape[0]
    i = np.floor(a * scale).astype(np.int64) % n
    j = np.floor(b * scale).astype(np.int64) % n
    return tex[i, j].astype(float)


def _grid_lines(a: FloatArray, b: FloatArray, spacing: float, width: float) -> NDArray[np.bool_]:
    fa = np.abs((a / spacing) - np.round(a / spacing)) * spacing
    fb = np.abs((b / spacing) - np.round(b / spacing)) * spacing
    return (fa < width) | (fb < width)


def _pad_marking(north: FloatArray, east: FloatArray, colours: FloatArray) -> FloatArray:
    """The landing pad itself: a dark square with a yellow border around the camera."""
    on_pad = (np.abs(north) < 0.6) & (np.abs(east) < 0.6)
    border = on_pad & ((np.abs(north) > 0.52) | (np.abs(east) > 0.52))
    colours = np.where(on_pad[:, None], np.array([0.18, 0.18, 0.2]), colours)
    return np.where(border[:, None], np.array([0.1, 0.75, 0.9]), colours)


def _indoor(rays: FloatArray, room: IndoorRoom, h_cam: float, rng: np.random.Generator) -> FloatArray:
    dn, de, dd = rays[:, 0], rays[:, 1], rays[:, 2]
    big = 1e9
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = np.where(dd > 1e-9, h_cam / dd, big)
        t_ceil = np.where(dd < -1e-9, (h_cam - room.ceiling_height) / dd, big)
        t_n = np.where(dn > 1e-9, room.north_max / dn, np.where(dn < -1e-9, room.north_min / dn, big))
        t_e = np.where(de > 1e-9, room.east_max / de, np.where(de < -1e-9, room.east_min / de, big))
    t_all = np.stack([t_floor, t_ceil, t_n, t_e], axis=1)
    surface = np.argmin(t_all, axis=1)
    t = t_all[np.arange(len(t_all)), surface]
    hit = rays * t[:, None]
    north, east, down = hit[:, 0], hit[:, 1], hit[:, 2]
    height = h_cam - down  # above the floor
    noise = noise_texture(rng)
    fine = noise_texture(rng, octaves=2)
    out = np.zeros((len(rays), 3))

    floor = surface == 0
    f_noise = _lookup(noise, north[floor], east[floor], 12.0)
    col = np.asarray(room.floor_colour) * (0.8 + 0.35 * f_noise)[:, None]
    if room.floor_tile > 0:
        lines = _grid_lines(north[floor], east[floor], room.floor_tile, 0.012)
        col = np.where(lines[:, None], col * 0.55, col)
    out[floor] = _pad_marking(north[floor], east[floor], col)

    ceil = surface == 1
    c_noise = _lookup(fine, north[ceil], east[ceil], 30.0)
    col = np.asarray(room.ceiling_colour) * (0.85 + 0.2 * c_noise)[:, None]
    sp = room.light_spacing
    ln = np.abs(north[ceil] / sp - np.round(north[ceil] / sp)) * sp
    le = np.abs(east[ceil] / sp - np.round(east[ceil] / sp)) * sp
    lamps = (ln < 0.3) & (le < 0.6)
    beams = _grid_lines(north[ceil] + sp / 2, east[ceil] + sp / 2, sp, 0.05)
    col = np.where(beams[:, None], col * 0.35, col)
    col = np.where(lamps[:, None], np.array([1.6, 1.6, 1.55]), col)
    out[ceil] = col

    wall = surface >= 2
    along = np.where(surface[wall] == 2, east[wall], north[wall])
    w_noise = _lookup(fine, along, height[wall], 20.0)
    col = np.asarray(room.wall_colour) * (0.8 + 0.25 * w_noise)[:, None]
    hw = height[wall]
    edge = np.minimum(hw, room.ceiling_height - hw)
    col = col * (1.0 - 0.3 * np.exp(-np.maximum(edge, 0.0) / 0.4))[:, None]
    base = hw < 0.12
    col = np.where(base[:, None], col * 0.45, col)
    door_pos = rng.uniform(-3, 3, size=4)
    door = np.zeros(hw.shape, bool)
    for side, centre in zip((2, 3), door_pos[:2]):
        door |= (surface[wall] == side) & (np.abs(along - centre) < 0.5) & (hw < 2.1)
    col = np.where(door[:, None], np.array([0.22, 0.3, 0.38]), col)
    window = (np.abs(along - door_pos[2]) < 0.9) & (hw > 1.2) & (hw < 2.4) & (surface[wall] == 3)
    col = np.where(window[:, None], np.array([1.2, 1.15, 1.05]), col)
    out[wall] = col
    return out


def _outdoor(rays: FloatArray, site: OutdoorSite, h_cam: float, rng: np.random.Generator) -> FloatArray:
    dn, de, dd = rays[:, 0], rays[:, 1], rays[:, 2]
    elevation = np.arcsin(np.clip(-dd, -1.0, 1.0))
    azimuth = np.arctan2(de, dn)
    noise = noise_texture(rng)
    out = np.zeros((len(rays), 3))

    ground = dd > 1e-6
    t = h_cam / dd[ground]
    north, east = dn[ground] * t, de[ground] * t
    g_noise = _lookup(noise, north, east, 6.0)
    col = np.asarray(site.ground_colour) * (0.7 + 0.5 * g_noise)[:, None]
    if site.ground_tile > 0:
        lines = _grid_lines(north, east, site.ground_tile, 0.01)
        col = np.where(lines[:, None], col * 0.6, col)
    col = _pad_marking(north, east, col)
    dist = np.hypot(north, east)
    haze = (1.0 - np.exp(-dist / 60.0))[:, None]
    out[ground] = col * (1 - haze) + np.asarray(site.horizon_colour) * haze

    sky = ~ground
    el = elevation[sky]
    az = azimuth[sky]
    grad = np.sqrt(np.clip(el / (math.pi / 2), 0.0, 1.0))[:, None]
    col = np.asarray(site.horizon_colour) * (1 - grad) + np.asarray(site.zenith_colour) * grad
    sun = np.array([
        math.cos(site.sun_elevation) * math.cos(site.sun_azimuth),
        math.cos(site.sun_elevation) * math.sin(site.sun_azimuth),
        -math.sin(site.sun_elevation),
    ])
    cos_sun = np.clip(rays[sky] @ sun, -1.0, 1.0)
    col = col + (0.5 * np.exp(-(1 - cos_sun) / 0.02))[:, None] * np.array([0.8, 0.95, 1.0])
    col = np.where((cos_sun > math.cos(math.radians(2.0)))[:, None], np.array([2.0, 2.0, 2.0]), col)
    with np.errstate(divide="ignore"):
        scale = 1.0 / np.maximum(-dd[sky], 0.05)
    cloud = _lookup(noise, dn[sky] * scale, de[sky] * scale, 100.0)
    cover = np.clip((cloud - (1.0 - site.cloud_cover)) * 3.0, 0.0, 1.0)[:, None]
    col = col * (1 - cover) + cover * np.array([0.9, 0.9, 0.92]) * (0.75 + 0.25 * cloud[:, None])

    # skyline: buildings are blocks of azimuth with flat tops, trees a bumpy band
    n_bins = 720
    bins = ((az + math.pi) / (2 * math.pi) * n_bins).astype(np.int64) % n_bins
    if site.skyline == "buildings":
        tops = np.zeros(n_bins)
        shades = np.zeros(n_bins)
        start = 0
        while start < n_bins:
            width = int(rng.integers(10, 60))
            tops[start:start + width] = math.radians(rng.uniform(2.0, 22.0)) if rng.random() < 0.8 else 0.0
            shades[start:start + width] = rng.uniform(0.35, 0.8)
            start += width
        solid = el < tops[bins]
        windows = ((np.floor(el * 180) % 3 == 0) & (bins % 4 == 0)) & solid
        b_col = shades[bins][:, None] * np.array([0.7, 0.72, 0.75])
        b_col = np.where(windows[:, None], b_col * 0.6 + 0.3, b_col)
    else:
        ring = cv2.resize(rng.random((1, 90)).astype(np.float32), (n_bins, 1), interpolation=cv2.INTER_CUBIC)[0]
        tops = np.radians(4.0 + 10.0 * np.clip(ring, 0, 1))
        solid = el < tops[bins]
        t_noise = _lookup(noise, az * 40.0, el * 40.0, 4.0)
        b_col = np.array([0.15, 0.35, 0.2]) * (0.6 + 0.6 * t_noise)[:, None]
    col = np.where(solid[:, None], b_col, col)
    out[sky] = col
    return out
