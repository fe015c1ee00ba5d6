"""The vehicle's own position estimate: the truth plus, optionally, slow drift and noise.

PX4 controls on its estimate, so drift in the estimate moves the real vehicle (lateral drift
while landing) while LOCAL_POSITION_NED looks steady. With noise on, each axis carries a bias
that wanders as an Ornstein-Uhlenbeck process plus a little white noise; the height estimate
starts off by a boot offset and, on the ground after a touchdown, drifts upwards. Seeded, no
clock. The defaults (:data:`SIH_NOISE`) are PX4 SITL's (SIH), measured: local z at boot between
-0.58 and +0.20 m, horizontal error 0.27-0.31 m p95 in a 6 s hover (0.4-0.7 m in earlier runs),
vertical up to 0.1-0.85 m, height estimate drifting up to 2.3 m on the ground after touchdown.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from panodock.harness.px4.dynamics import Vec3


HOLD_SWING_STD_SIH = 0.25  # m per axis (HoldSwing): PX4 SITL's hold, measured


@dataclass(frozen=True)
class EstimatorNoise:
    """Stationary bias std (m) and correlation time (s) per axis group, white noise std."""

    xy_bias_std: float = 0.15  # PX4 SITL (SIH) defaults; GPS-grade: see scenario.REALISTIC_VEHICLE
    xy_bias_tau: float = 10.0
    z_bias_std: float = 0.3
    z_bias_tau: float = 15.0
    position_std: float = 0.02
    velocity_std: float = 0.03
    z_boot_mean: float = 0.0  # height estimate offset at boot (m, down positive): mean, std
    z_boot_std: float = 0.0
    touchdown_z_drift: float = 0.0  # m/s the height estimate rises on the ground after a touchdown ...
    touchdown_z_drift_max: float = 0.0  # ... up to this (m)
    hold_swing_std: float = 0.0  # m per axis: the stationary std of the hold's swing (see HoldSwing) ...
    hold_swing_period_s: float = 8.0
    hold_swing_damping: float = 0.1


SIH_NOISE = EstimatorNoise(z_boot_mean=-0.19, z_boot_std=0.2, touchdown_z_drift=0.1, touchdown_z_drift_max=2.3,
                           hold_swing_std=HOLD_SWING_STD_SIH)


class HoldSwing:
    """Where PX4's position hold swings about its setpoint (N, E offsets, m): a narrow-band process
    (a lightly damped oscillator driven by white noise), zero when ``std`` is 0.

    Measured on PX4 SITL (SIH) with the air unit, the vehicle's estimate swings about a fixed
    setpoint with a period of about 8 s: 0.24-0.55 m median, 0.32-0.86 m p95 over a 15 s hover,
    up to 0.65 m p95 under a descent (4 flights). That is SIH's heading estimate drifting (about
    0.5 deg/s, up to 35 deg) and PX4's loops turning their correction with it; modelled here by its
    effect, not by the attitude loop: the controller holds the setpoint plus this offset, and its
    velocity input carries the offset's rate, so a velocity setpoint is flown off by that rate too
    (PX4's velocity estimate is off by tens of cm/s on SIH). The
    envelope changes over about 1 / (damping * 2 pi / period) s, so some hovers swing wide and
    some barely. Calibrated on PX4 SITL against the truth (2.5 m hover, 35-60 s phases): under
    PX4's own hold the true position wandered 0.52-1.03 m RMS (here 0.46-0.63 m, seeds 0-2); under a
    companion's velocity loop at gain 3 on the true position 0.1 s old, 0.08-0.13 m RMS, p95
    0.14-0.24 m (here 0.12-0.13 m, p95 0.18-0.23 m). Before the rate was in the velocity input the
    same loop held 0.015 m here: too kind to any loop but PX4's hold.
    """

    def __init__(self, rng: random.Random | None, noise: EstimatorNoise) -> None:
        self._rng = rng if noise.hold_swing_std > 0.0 else None
        w = 2.0 * math.pi / noise.hold_swing_period_s
        self._w, self._zeta = w, noise.hold_swing_damping
        self._q = noise.hold_swing_std * math.sqrt(4.0 * noise.hold_swing_damping * w ** 3)  # noise for that std
        self._x = [0.0, 0.0]
        self._v = [0.0, 0.0]

    @property
    def offset(self) -> tuple[float, float]:
        return (self._x[0], self._x[1])

    @property
    def rate(self) -> tuple[float, float]:
        """How fast the offset moves: the controller's velocity input carries it too."""
        return (self._v[0], self._v[1])

    def update(self, dt: float) -> None:
        if self._rng is None:
            return
        w, zeta, q = self._w, self._zeta, self._q
        for i in range(2):
            a = -2.0 * zeta * w * self._v[i] - w * w * self._x[i]
            self._v[i] += a * dt + q * math.sqrt(dt) * self._rng.gauss(0.0, 1.0)
            self._x[i] += self._v[i] * dt


class PositionEstimator:
    """Estimated position and velocity; exact truth when ``rng`` is None."""

    def __init__(self, rng: random.Random | None, noise: EstimatorNoise | None = None) -> None:
        self._rng = rng
        self._noise = noise or SIH_NOISE
        n = self._noise
        z0 = 0.0 if rng is None else n.z_boot_mean + n.z_boot_std * rng.gauss(0.0, 1.0)
        self._boot_z = z0  # the horizontal estimate starts at the truth (origin at boot)
        self._bias = [0.0, 0.0, 0.0]
        self._touchdown = 0.0  # height estimate drift since the last touchdown (m, up: negative)
        self._flown = False
        self.position: Vec3 = (0.0, 0.0, z0)
        self.velocity: Vec3 = (0.0, 0.0, 0.0)

    @property
    def horizontal_accuracy(self) -> float:
        """What EKF2 would report as pos_horiz_accuracy / GPS eph (m, 1 sigma radial): the stationary
        horizontal error scale (0 for a perfect estimate)."""
        return 0.0 if self._rng is None else math.sqrt(2.0) * self._noise.xy_bias_std

    @property
    def bias(self) -> Vec3:
        return (self._bias[0], self._bias[1], self._bias[2])

    def update(self, dt: float, true_position: Vec3, true_velocity: Vec3, *, on_ground: bool | None = None) -> None:
        """One step; ``on_ground`` (the true contact) drives the drift after a touchdown."""
        rng = self._rng
        if rng is None:
            self.position, self.velocity = true_position, true_velocity
            return
        n = self._noise
        for i in range(3):
            std, tau = (n.z_bias_std, n.z_bias_tau) if i == 2 else (n.xy_bias_std, n.xy_bias_tau)
            decay = math.exp(-dt / tau) if tau > 0 else 0.0
            self._bias[i] = self._bias[i] * decay + std * math.sqrt(1.0 - decay * decay) * rng.gauss(0.0, 1.0)
        if on_ground is not None:
            if not on_ground:
                self._flown, self._touchdown = True, 0.0
            elif self._flown:
                self._touchdown = max(-n.touchdown_z_drift_max, self._touchdown - n.touchdown_z_drift * dt)
        g, b, ps, vs = rng.gauss, self._bias, n.position_std, n.velocity_std
        x, y, z = true_position
        z += self._boot_z + self._touchdown
        vx, vy, vz = true_velocity
        self.position = (x + b[0] + g(0.0, ps), y + b[1] + g(0.0, ps), z + b[2] + g(0.0, ps))
        self.velocity = (vx + g(0.0, vs), vy + g(0.0, vs), vz + g(0.0, vs))
