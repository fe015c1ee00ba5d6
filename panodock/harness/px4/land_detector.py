"""PX4's multicopter land detector (MulticopterLandDetector), staged as PX4 stages it.

Three chained hystereses: *ground contact* (low thrust, no vertical or horizontal movement and,
until "maybe landed", a commanded descent: a downward velocity setpoint of at least
1.1 x LNDMC_Z_VEL_MAX) held for 0.35 s, then *maybe landed* (ground contact and minimal thrust)
for 0.25 s (then PX4 idles the motors: only losing ground contact ends it), then *landed* for
0.3 s. Any condition failing clears the stage and the ones after it
at once, so a rising thrust (the take-off ramp) ends "landed" before the vehicle leaves the ground,
as PX4's "Takeoff detected" does. Disarmed is landed.

PX4 triples the three stage times while a range sensor is fitted and its distance to the ground is
not valid (LandDetector: ``_dist_bottom_is_observable && !dist_bottom_valid``). SIH has one
(SIH_DISTSNSR_*); on the ground its reading falls under the sensor's minimum and PX4's
``dist_bottom_valid`` goes false in most landings (9 of 12 measured on PX4 SITL: landed 3.3-5.6 s
after the true contact) and stays true in the others (landed 1.0-1.7 s after it): ``range_valid``.

Thrust is the commanded collective thrust relative to hover thrust, and the thresholds are PX4's:
low is MPC_THR_MIN + 0.6 (hover - MPC_THR_MIN) (hover thrust estimate valid), minimal is
MPC_THR_MIN + 0.1 (hover - MPC_THR_MIN). On the ground the velocity loop's integrator winds the
thrust down while a descent is commanded, which is where most of the time from touchdown to
"landed" goes; its rate is calibrated on the same PX4 SITL landings (:data:`WIND_DOWN_RATE`).

With ``requires_descent=False`` the earlier, laxer rule: on the ground, slow and not ramping up
for take-off is enough (no commanded descent, no thrust condition), with the same stage times.
"""

from __future__ import annotations

import math

from panodock.harness.px4.dynamics import Vec3

GROUND_CONTACT_S = 0.35  # PX4 GROUND_CONTACT_TRIGGER_TIME_US
MAYBE_LANDED_S = 0.25  # PX4 MAYBE_LAND_DETECTOR_TRIGGER_TIME_US
LANDED_S = 0.3  # PX4 LAND_DETECTOR_TRIGGER_TIME_US
DESCENT_FACTOR = 1.1  # descent commanded: vz setpoint >= 1.1 x LNDMC_Z_VEL_MAX
RANGE_INVALID_FACTOR = 3  # stage times x3 while the range sensor's distance is not valid
# Thrust thresholds relative to hover thrust, from PX4's MPC_THR_MIN 0.12 and MPC_THR_HOVER 0.5:
LOW_THRUST = 0.7  # (thr_min + 0.6 (hover - thr_min)) / hover (hover thrust estimate valid)
MINIMAL_THRUST = 0.316  # (thr_min + 0.1 (hover - thr_min)) / hover
# Thrust (hover ratios) wound down per second on the ground per m/s of commanded descent, as
# measured on PX4 SITL. Range invalid: about 1.2 x MPC_Z_VEL_I_ACC / g, which with the tripled
# stages puts "landed" 4.0 s after the contact at 0.7 m/s and 5.6 s at 0.5 m/s (PX4: 3.3-4.9 s
# and 4.0-5.6 s). Range valid: PX4 reached minimal thrust 0.4-0.7 s after the contact at 0.5 m/s
# and landed 1.0-1.7 s after it (2 landings; its height estimate then sits above the ground).
WIND_DOWN_RATE = 0.25
WIND_DOWN_RATE_RANGE_VALID = 1.0


class LandDetector:
    def __init__(self, *, requires_descent: bool = True) -> None:
        self.requires_descent = requires_descent
        self.landed = True
        self.maybe_landed = True
        self.ground_contact = True
        self.in_descend = False
        self._held = [math.inf, math.inf, math.inf]  # seconds each stage's condition has held
        self._wind_down = 0.0  # thrust taken off by the integrator on the ground (hover ratios)

    def update(
        self,
        dt: float,
        *,
        armed: bool,
        on_ground: bool,
        thrust: float,
        velocity: Vec3,
        velocity_setpoint_z: float,
        z_vel_max: float,
        xy_vel_max: float,
        taking_off: bool = False,
        range_valid: bool = True,
    ) -> None:
        """``thrust``: commanded thrust / hover thrust; ``velocity_setpoint_z``: down positive, NaN if
        none; ``range_valid``: PX4's ``dist_bottom_valid`` (False: the stage times are tripled)."""
        if not armed:
            self.landed = self.maybe_landed = self.ground_contact = True
            self._held = [math.inf, math.inf, math.inf]
            self._wind_down = 0.0
            return
        if self.landed:
            self._wind_down = 0.0  # PX4 resets the integrators while landed
        vz_sp = velocity_setpoint_z
        self.in_descend = vz_sp == vz_sp and vz_sp >= DESCENT_FACTOR * z_vel_max
        if on_ground and vz_sp == vz_sp and vz_sp > 0.0 and (self.in_descend or not self.requires_descent):
            rate = WIND_DOWN_RATE_RANGE_VALID if range_valid else WIND_DOWN_RATE
            self._wind_down = min(1.0, self._wind_down + rate * vz_sp * dt)
        elif not on_ground:
            self._wind_down = 0.0
        thrust -= self._wind_down
        still = abs(velocity[2]) < z_vel_max and math.hypot(velocity[0], velocity[1]) < xy_vel_max
        if self.requires_descent:
            descent_ok = self.in_descend or self.maybe_landed or self.landed
            contact = on_ground and thrust <= LOW_THRUST and still and descent_ok
        else:
            contact = on_ground and still and not taking_off
        factor = 1 if range_valid else RANGE_INVALID_FACTOR
        self.ground_contact = self._stage(0, contact, GROUND_CONTACT_S * factor, dt)
        # once maybe landed PX4 idles the motors itself: only losing ground contact ends it
        minimal = thrust <= MINIMAL_THRUST or self.maybe_landed or not self.requires_descent
        self.maybe_landed = self._stage(1, self.ground_contact and minimal, MAYBE_LANDED_S * factor, dt)
        self.landed = self._stage(2, self.maybe_landed, LANDED_S * factor, dt)

    def _stage(self, i: int, condition: bool, hold_s: float, dt: float) -> bool:
        self._held[i] = self._held[i] + dt if condition else 0.0
        return self._held[i] >= hold_s
