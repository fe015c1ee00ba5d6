"""A calibrated circular fisheye camera on the landing pad, looking straight up.

Coordinates (the frames of DESIGN.md, extended to 3-D):

- **Image**: continuous pixel coordinates, origin at the top-left corner of the image, ``u`` right,
  ``v`` down; pixel ``(col, row)`` covers ``[col, col + 1) x [row, row + 1)``, so its centre is at
  ``(col + 0.5, row + 0.5)`` and the centre of a ``W x H`` image is ``(W / 2, H / 2)``. The fisheye
  circle has its own centre ``(cx, cy)`` and radius (the image of ``theta = fov / 2``).
- **Camera**: right-handed ``(x, y, z)`` in metres with the horizontal axes of the paper's eq. 1,
  ``x_cam = -(v - cy)``, ``y_cam = -(u - cx)`` (image up is ``+x``, image left is ``+y``), and ``z``
  pointing down, so the optical axis is up, ``-z``. The direction of a pixel from the circle centre is
  therefore the bearing of what it shows.
- **Pad**: north, east, down in metres, origin at the camera's optical centre. The camera frame is
  rotated by the yaw offset: positive yaw turns the camera's ``x`` axis clockwise seen from above,
  ``north = cos(yaw) x - sin(yaw) y``, ``east = sin(yaw) x + cos(yaw) y``, ``down = z``.

A ray at angle ``theta`` from the optical axis lands at ``r(theta)`` pixels from the centre:
``r = f theta`` (equidistant) or ``r = f theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)``
(the Kannala-Brandt model of OpenCV's ``cv2.fisheye``, here defined directly on ``theta`` so that it
holds past 90 degrees). Past the field of view ``r`` is continued as a straight line, so projection
and unprojection invert each other for every direction; :meth:`FisheyeCamera.in_fov` and
:meth:`FisheyeCamera.inside_circle` tell what the lens really sees. numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

EQUIDISTANT = "equidistant"
KANNALA_BRANDT = "kannala_brandt"
MODELS = (EQUIDISTANT, KANNALA_BRANDT)

#: Field of view used when none is given: a wide lens whose circle shows the ground near its rim.
DEFAULT_FOV_DEG = 220.0

Frame = Literal["camera", "pad"]
FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class FisheyeCamera:
    """A circular fisheye model with its calibration (centre, radius, lens model, yaw offset).

    Parameters
    ----------
    width, height
        Image size in pixels.
    cx, cy
        Centre of the fisheye circle in continuous pixel coordinates.
    radius
        Radius in pixels of the circle, i.e. where ``theta = fov_deg / 2`` lands.
    fov_deg
        Full field of view in degrees (0, 360].
    model
        ``"equidistant"`` or ``"kannala_brandt"``.
    k
        ``(k1, k2, k3, k4)`` of the Kannala-Brandt model (ignored by the equidistant one).
    yaw_rad
        Camera yaw offset in the pad frame (positive: camera ``x`` turned clockwise seen from above).
    """

    width: int
    height: int
    cx: float
    cy: float
    radius: float
    fov_deg: float = DEFAULT_FOV_DEG
    model: str = EQUIDISTANT
    k: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    yaw_rad: float = 0.0
    _focal: float = field(init=False, repr=False, compare=False)
    _slope_at_edge: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        if not all(math.isfinite(v) for v in (self.cx, self.cy, self.radius, self.yaw_rad)):
            raise ValueError("fisheye centre, radius and yaw must be finite numbers")
        if self.radius <= 0:
            raise ValueError(f"fisheye circle radius must be positive, got {self.radius}")
        if not 0.0 < self.fov_deg <= 360.0:
            raise ValueError(f"field of view must be in (0, 360] degrees, got {self.fov_deg}")
        if self.model not in MODELS:
            raise ValueError(f"unknown fisheye model {self.model!r}; expected one of {MODELS}")
        k = tuple(float(v) for v in self.k)
        if len(k) != 4 or not all(math.isfinite(v) for v in k):
            raise ValueError(f"k must be four finite numbers (k1..k4), got {self.k!r}")
        object.__setattr__(self, "k", k)
        theta_max = self.theta_max
        poly_edge = _distortion(np.array([theta_max]), self._coeffs())[0]
        samples = np.linspace(0.0, theta_max, 2049)
        slopes = _distortion_slope(samples, self._coeffs())
        if poly_edge <= 0 or np.any(slopes <= 0):
            raise ValueError(
                "Kannala-Brandt coefficients give a radius that does not grow with the angle "
                f"over the field of view ({self.fov_deg} deg): k={k}"
            )
        focal = self.radius / poly_edge
        object.__setattr__(self, "_focal", float(focal))
        object.__setattr__(self, "_slope_at_edge", float(focal * slopes[-1]))

    # ----------------------------------------------------------------- construction
    @classmethod
    def centred(
        cls,
        width: int = 640,
        height: int = 640,
        *,
        fov_deg: float = DEFAULT_FOV_DEG,
        model: str = EQUIDISTANT,
        k: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
        yaw_rad: float = 0.0,
        cx: float | None = None,
        cy: float | None = None,
        radius: float | None = None,
    ) -> FisheyeCamera:
        """The default calibration: centre of the image, radius half the shorter side."""
        return cls(
            width=int(width),
            height=int(height),
            cx=float(width) / 2.0 if cx is None else float(cx),
            cy=float(height) / 2.0 if cy is None else float(cy),
            radius=min(width, height) / 2.0 if radius is None else float(radius),
            fov_deg=float(fov_deg),
            model=model,
            k=k,
            yaw_rad=float(yaw_rad),
        )

    @classmethod
    def from_opencv(
        cls,
        camera_matrix: ArrayLike,
        distortion: ArrayLike,
        width: int,
        height: int,
        *,
        fov_deg: float = DEFAULT_FOV_DEG,
        yaw_rad: float = 0.0,
    ) -> FisheyeCamera:
        """Build from a ``cv2.fisheye`` calibration (``K`` 3x3, ``D`` of k1..k4).

        OpenCV puts pixel centres on integer coordinates; they are moved by half a pixel here.
        ``fx`` and ``fy`` must agree within 1 % (the circle is round).
        """
        kmat = np.asarray(camera_matrix, dtype=float)
        dist = np.asarray(distortion, dtype=float).reshape(-1)
        if kmat.shape != (3, 3):
            raise ValueError(f"camera matrix must be 3x3, got shape {kmat.shape}")
        if dist.size != 4:
            raise ValueError(f"fisheye distortion must hold 4 numbers (k1..k4), got {dist.size}")
        fx, fy = float(kmat[0, 0]), float(kmat[1, 1])
        if fx <= 0 or fy <= 0 or abs(fx - fy) > 0.01 * max(fx, fy):
            raise ValueError(f"fx and fy must be positive and equal within 1 %, got {fx}, {fy}")
        k = (float(dist[0]), float(dist[1]), float(dist[2]), float(dist[3]))
        theta_max = math.radians(fov_deg) / 2.0
        radius = 0.5 * (fx + fy) * float(_distortion(np.array([theta_max]), (1.0, *k))[0])
        return cls(
            width=int(width),
            height=int(height),
            cx=float(kmat[0, 2]) + 0.5,
            cy=float(kmat[1, 2]) + 0.5,
            radius=radius,
            fov_deg=float(fov_deg),
            model=KANNALA_BRANDT,
            k=k,
            yaw_rad=float(yaw_rad),
        )

    def to_opencv(self) -> tuple[FloatArray, FloatArray]:
        """``(K, D)`` in ``cv2.fisheye`` conventions (valid for rays within 90 degrees of the axis)."""
        kmat = np.array(
            [[self._focal, 0.0, self.cx - 0.5], [0.0, self._focal, self.cy - 0.5], [0.0, 0.0, 1.0]]
        )
        dist = np.array(self.k if self.model == KANNALA_BRANDT else (0.0, 0.0, 0.0, 0.0))
        return kmat, dist

    def with_yaw(self, yaw_rad: float) -> FisheyeCamera:
        """The same lens with another yaw offset."""
        return FisheyeCamera(
            self.width, self.height, self.cx, self.cy, self.radius, self.fov_deg, self.model,
            self.k, float(yaw_rad),
        )

    # ----------------------------------------------------------------- radial model
    @property
    def theta_max(self) -> float:
        """Half the field of view in radians: the angle imaged on the circle's edge."""
        return math.radians(self.fov_deg) / 2.0

    @property
    def focal(self) -> float:
        """Pixels per radian near the optical axis."""
        return self._focal

    def _coeffs(self) -> tuple[float, float, float, float, float]:
        if self.model == EQUIDISTANT:
            return (1.0, 0.0, 0.0, 0.0, 0.0)
        return (1.0, *self.k)

    def radial(self, theta: ArrayLike) -> FloatArray:
        """Pixels from the centre for rays ``theta`` radians from the optical axis."""
        th = np.asarray(theta, dtype=float)
        inside = self._focal * _distortion(np.minimum(th, self.theta_max), self._coeffs())
        beyond = self.radius + self._slope_at_edge * (th - self.theta_max)
        return np.where(th <= self.theta_max, inside, beyond)

    def inverse_radial(self, r: ArrayLike) -> FloatArray:
        """Angle from the optical axis of the rays landing ``r`` pixels from the centre."""
        rr = np.asarray(r, dtype=float)
        beyond = self.theta_max + (rr - self.radius) / self._slope_at_edge
        if self.model == EQUIDISTANT:
            inside = rr / self._focal
        else:
            inside = self._inverse_polynomial(np.minimum(rr, self.radius))
        return np.where(rr <= self.radius, inside, beyond)

    def _inverse_polynomial(self, r: FloatArray) -> FloatArray:
        coeffs = self._coeffs()
        table_t = np.linspace(0.0, self.theta_max, 4097)
        table_r = self._focal * _distortion(table_t, coeffs)
        theta = np.interp(r, table_r, table_t)
        for _ in range(4):  # Newton steps from an accurate start; the polynomial is monotonic here
            err = self._focal * _distortion(theta, coeffs) - r
            theta = theta - err / (self._focal * _distortion_slope(theta, coeffs))
            theta = np.clip(theta, 0.0, self.theta_max)
        return theta

    # ----------------------------------------------------------------- frames
    def pad_to_camera(self, points: ArrayLike) -> FloatArray:
        """Rotate pad-frame vectors ``(..., 3)`` (north, east, down) into the camera frame."""
        p = _as_points(points)
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        out = np.empty_like(p)
        out[..., 0] = c * p[..., 0] + s * p[..., 1]
        out[..., 1] = -s * p[..., 0] + c * p[..., 1]
        out[..., 2] = p[..., 2]
        return out

    def camera_to_pad(self, points: ArrayLike) -> FloatArray:
        """Rotate camera-frame vectors ``(..., 3)`` into the pad frame (north, east, down)."""
        p = _as_points(points)
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        out = np.empty_like(p)
        out[..., 0] = c * p[..., 0] - s * p[..., 1]
        out[..., 1] = s * p[..., 0] + c * p[..., 1]
        out[..., 2] = p[..., 2]
        return out

    # ----------------------------------------------------------------- projection
    def project(self, points: ArrayLike, *, frame: Frame = "camera") -> FloatArray:
        """Pixels ``(..., 2)`` as ``(u, v)`` of 3-D points ``(..., 3)``; NaN for a point at the origin."""
        p = _as_points(points)
        if frame == "pad":
            p = self.pad_to_camera(p)
        elif frame != "camera":
            raise ValueError(f"frame must be 'camera' or 'pad', got {frame!r}")
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        rho = np.hypot(x, y)
        theta = np.arctan2(rho, -z)
        r = self.radial(theta)
        with np.errstate(invalid="ignore", divide="ignore"):
            ux = np.where(rho > 0, -y / rho, 0.0)
            vx = np.where(rho > 0, -x / rho, 0.0)
        out = np.stack([self.cx + r * ux, self.cy + r * vx], axis=-1)
        out[(rho == 0) & (z == 0)] = np.nan
        return out

    def unproject(self, pixels: ArrayLike, *, frame: Frame = "camera") -> FloatArray:
        """Unit rays ``(..., 3)`` of pixels ``(..., 2)``; the centre maps to straight up."""
        px = np.asarray(pixels, dtype=float)
        if px.shape[-1:] != (2,):
            raise ValueError(f"pixels must have shape (..., 2), got {px.shape}")
        du = px[..., 0] - self.cx
        dv = px[..., 1] - self.cy
        r = np.hypot(du, dv)
        theta = self.inverse_radial(r)
        with np.errstate(invalid="ignore", divide="ignore"):
            cos_phi = np.where(r > 0, -dv / r, 1.0)
            sin_phi = np.where(r > 0, -du / r, 0.0)
        s = np.sin(theta)
        rays = np.stack([s * cos_phi, s * sin_phi, -np.cos(theta)], axis=-1)
        if frame == "pad":
            return self.camera_to_pad(rays)
        if frame != "camera":
            raise ValueError(f"frame must be 'camera' or 'pad', got {frame!r}")
        return rays

    def in_fov(self, points: ArrayLike, *, frame: Frame = "camera") -> NDArray[np.bool_]:
        """Whether 3-D points lie within the lens's field of view."""
        p = _as_points(points)
        theta = np.arctan2(np.hypot(p[..., 0], p[..., 1]), -p[..., 2])
        return theta <= self.theta_max + 1e-12

    def inside_circle(self, pixels: ArrayLike) -> NDArray[np.bool_]:
        """Whether pixels lie on or inside the fisheye circle."""
        px = np.asarray(pixels, dtype=float)
        return np.hypot(px[..., 0] - self.cx, px[..., 1] - self.cy) <= self.radius * (1 + 1e-12)

    def bearing(self, pixels: ArrayLike, *, frame: Frame = "pad") -> FloatArray:
        """Bearing ``atan2(east, north)`` (pad) or ``atan2(y, x)`` (camera) of pixels, radians."""
        px = np.asarray(pixels, dtype=float)
        x = -(px[..., 1] - self.cy)
        y = -(px[..., 0] - self.cx)
        angle = np.arctan2(y, x)
        if frame == "pad":
            return np.angle(np.exp(1j * (angle + self.yaw_rad)))
        if frame != "camera":
            raise ValueError(f"frame must be 'camera' or 'pad', got {frame!r}")
        return angle

    def circle_mask(self) -> NDArray[np.bool_]:
        """``(height, width)`` mask of the pixels whose centres lie inside the circle."""
        cols = np.arange(self.width) + 0.5
        rows = np.arange(self.height) + 0.5
        return (cols[None, :] - self.cx) ** 2 + (rows[:, None] - self.cy) ** 2 <= self.radius**2

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready description of the calibration."""
        return {
            "width": self.width, "height": self.height, "cx": self.cx, "cy": self.cy,
            "radius": self.radius, "fov_deg": self.fov_deg, "model": self.model,
            "k": list(self.k), "yaw_rad": self.yaw_rad,
        }

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> FisheyeCamera:
        """Inverse of :meth:`to_dict` (missing optional keys take their defaults)."""
        try:
            k = data.get("k", (0.0, 0.0, 0.0, 0.0))
            return cls(
                width=int(data["width"]),  # type: ignore[arg-type]
                height=int(data["height"]),  # type: ignore[arg-type]
                cx=float(data["cx"]),  # type: ignore[arg-type]
                cy=float(data["cy"]),  # type: ignore[arg-type]
                radius=float(data["radius"]),  # type: ignore[arg-type]
                fov_deg=float(data.get("fov_deg", DEFAULT_FOV_DEG)),  # type: ignore[arg-type]
                model=str(data.get("model", EQUIDISTANT)),
                k=tuple(float(v) for v in k),  # type: ignore[arg-type, union-attr]
                yaw_rad=float(data.get("yaw_rad", 0.0)),  # type: ignore[arg-type]
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(f"incomplete fisheye calibration: {exc}") from exc


def _as_points(points: ArrayLike) -> FloatArray:
    p = np.asarray(points, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"points must have shape (..., 3), got {p.shape}")
    return p


def _distortion(theta: FloatArray, coeffs: tuple[float, ...]) -> FloatArray:
    t2 = theta * theta
    return theta * (coeffs[0] + t2 * (coeffs[1] + t2 * (coeffs[2] + t2 * (coeffs[3] + t2 * coeffs[4]))))


def _distortion_slope(theta: FloatArray, coeffs: tuple[float, ...]) -> FloatArray:
    t2 = theta * theta
    return coeffs[0] + t2 * (3 * coeffs[1] + t2 * (5 * coeffs[2] + t2 * (7 * coeffs[3] + t2 * 9 * coeffs[4])))
