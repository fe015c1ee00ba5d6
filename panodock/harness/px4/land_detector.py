"""PX4's multicopter land detector, simplified: low speed on the ground for LNDMC_TRIG_TIME.

The conditions (ground contact, not ramping up for take-off, vertical speed below
LNDMC_Z_VEL_MAX, horizontal speed below LNDMC_XY_VEL_MAX) must hold for a third of the trigger
time for ground contact, two thirds for "maybe landed" and the whole time for "landed", as PX4's
three chained hystereses do. Leaving the ground clears all three at once. Disarmed is landed.
"""

from __future__ import annotations

import math

from panodock.harness.px4.dynamics import Vec3


class LandDetector:
    def __init__(self) -> None:
        self.landed = True
        self.maybe_landed = True
        self.ground_contact = True
        self._held = math.inf

    def update(
        self,
        dt: float,
        *,
        armed: bool,
        on_ground: bool,
        taking_off: bool,
        velocity: Vec3,
        trigger_time: float,
        z_vel_max: float,
        xy_vel_max: float,
    ) -> None:
        if not armed:
            self.landed = self.maybe_landed = self.ground_contact = True
            self._held = math.inf
            return
        still = abs(velocity[2]) < z_vel_max and math.hypot(velocity[0], velocity[1]) < xy_vel_max
        if on_ground and not taking_off and still:
            self._held += dt
        else:
            self._held = 0.0
        if not on_ground:
            self.landed = self.maybe_landed = self.ground_contact = False
            return
        self.ground_contact = self._held >= trigger_time / 3.0
        self.maybe_landed = self._held >= 2.0 * trigger_time / 3.0
        if self._held >= trigger_time:
            self.landed = True
