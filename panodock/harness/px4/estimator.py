"""The vehicle's own position estimate: the truth plus, optionally, slow drift and noise.

PX4 controls on its estimate, so drift in the estimate moves the real vehicle (lateral drift
while landing) while LOCAL_POSITION_NED looks steady. With noise on, each axis carries a bias
that wanders as an Ornstein-Uhlenbeck process (seen in SIH: z wanders 0.5-1 m over a 30 s
flight, 0.5-1 m lateral drift while landing) plus a little white noise. Seeded, no clock.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from panodock.harness.px4.dynamics import Vec3


@dataclass(frozen=True)
class EstimatorNoise:
    """Stationary bias std (m) and correlation time (s) per axis group, white noise std."""

    xy_bias_std: float = 0.7  # --noise defaults (SIH); GPS-grade: see scenario.REALISTIC_VEHICLE
    xy_bias_tau: float = 10.0
    z_bias_std: float = 0.5
    z_bias_tau: float = 15.0
    position_std: float = 0.02
    velocity_std: float = 0.03


class PositionEstimator:
    """Estimated position and velocity; exact truth when ``rng`` is None."""

    def __init__(self, rng: random.Random | None, noise: EstimatorNoise | None = None) -> None:
        self._rng = rng
        self._noise = noise or EstimatorNoise()
        self._bias = [0.0, 0.0, 0.0]  # the estimate starts at the truth (origin at boot)
        self.position: Vec3 = (0.0, 0.0, 0.0)
        self.velocity: Vec3 = (0.0, 0.0, 0.0)

    @property
    def horizontal_accuracy(self) -> float:
        """What EKF2 would report as pos_horiz_accuracy / GPS eph (m, 1 sigma radial): the stationary
        horizontal error scale (0 for a perfect estimate)."""
        return 0.0 if self._rng is None else math.sqrt(2.0) * self._noise.xy_bias_std

    @property
    def bias(self) -> Vec3:
        return (self._bias[0], self._bias[1], self._bias[2])

    def update(self, dt: float, true_position: Vec3, true_velocity: Vec3) -> None:
        rng = self._rng
        if rng is None:
            self.position, self.velocity = true_position, true_velocity
            return
        n = self._noise
        for i in range(3):
            std, tau = (n.z_bias_std, n.z_bias_tau) if i == 2 else (n.xy_bias_std, n.xy_bias_tau)
            decay = math.exp(-dt / tau) if tau > 0 else 0.0
            self._bias[i] = self._bias[i] * decay + std * math.sqrt(1.0 - decay * decay) * rng.gauss(0.0, 1.0)
        g, b, ps, vs = rng.gauss, self._bias, n.position_std, n.velocity_std
        x, y, z = true_position
        vx, vy, vz = true_velocity
        self.position = (x + b[0] + g(0.0, ps), y + b[1] + g(0.0, ps), z + b[2] + g(0.0, ps))
        self.velocity = (vx + g(0.0, vs), vy + g(0.0, vs), vz + g(0.0, vs))
