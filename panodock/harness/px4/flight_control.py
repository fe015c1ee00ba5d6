"""PX4's take-off handling and multicopter position/velocity control, for the simulated PX4.

:class:`FlightControl` turns the navigator's setpoint into the acceleration and yaw rate the body
flies and the collective thrust the land detector looks at: motors off while disarmed, idling on
the ground until the take-off ramp (COM_SPOOLUP_TIME, MPC_TKO_RAMP_T) lets them climb, then the
position and velocity loops within the mode's limits, plus the lift-off thrust deficit.
"""

from __future__ import annotations

import math

from panodock.harness.px4.dynamics import (
    GRAVITY,
    ControlGains,
    HoverThrustError,
    MotionLimits,
    MotionSetpoint,
    TakeoffRamp,
    Vec3,
    acceleration_command,
    velocity_command,
    wrap_pi,
)
from panodock.harness.px4.navigator import NavOutput
from panodock.harness.px4.params import Px4ParamSet

YAW_P = 2.8  # 1/s
TAKEOFF_TRIGGER_HEIGHT = 0.2  # m above the vehicle (PX4 FlightTask::_checkTakeoff)
TAKEOFF_TRIGGER_CLIMB = 0.3  # m/s upwards
IDLE_THRUST = 0.1  # of hover thrust, motors idling on the ground
MIN_THRUST = 0.24  # MPC_THR_MIN / MPC_THR_HOVER
# A downward push that the velocity integrator takes up in the air (linearly, in HOVER_PUSH_FADE_S):
# lumps SIH's thrust deficit at lift-off and the slow first metres of a climb; calibrated on PX4
# SITL (2.0 m at ~6.3 s after arming on a 2.5 m position setpoint, AUTO take-off 2.3 m at ~7 s).
HOVER_PUSH = 3.0  # m/s^2
HOVER_PUSH_FADE_S = 5.0


def collective_thrust(vel: Vec3, vel_sp: Vec3, acc_ff: Vec3, gains: ControlGains) -> float:
    """Vertical thrust relative to hover thrust that the velocity loop asks for (not limited by
    the acceleration limits, floored at MPC_THR_MIN): what PX4's land detector looks at."""
    if vel_sp[2] == vel_sp[2]:
        az = gains.z_vel_p * (vel_sp[2] - vel[2]) + (acc_ff[2] if acc_ff[2] == acc_ff[2] else 0.0)
    else:
        az = acc_ff[2] if acc_ff[2] == acc_ff[2] else -gains.z_vel_p * vel[2]
    return max(MIN_THRUST, 1.0 - az / GRAVITY)


def wants_takeoff(landed: bool, pos: Vec3, sp: MotionSetpoint) -> bool:
    return landed and (
        (sp.position[2] == sp.position[2] and sp.position[2] < pos[2] - TAKEOFF_TRIGGER_HEIGHT)
        or (sp.velocity[2] == sp.velocity[2] and sp.velocity[2] < -TAKEOFF_TRIGGER_CLIMB)
    )


class FlightControl:
    """Take-off ramp, hover-thrust error and the control loops of one vehicle."""

    def __init__(self) -> None:
        self.ramp = TakeoffRamp()
        self._hover_error = HoverThrustError(HOVER_PUSH, HOVER_PUSH_FADE_S)
        self._gains_version = -1
        self._gains = ControlGains()

    def gains(self, p: Px4ParamSet) -> ControlGains:
        if self._gains_version != p.version:
            self._gains = ControlGains(p["MPC_XY_P"], p["MPC_Z_P"], p["MPC_XY_VEL_P_ACC"], p["MPC_Z_VEL_P_ACC"])
            self._gains_version = p.version
        return self._gains

    def update(
        self, dt: float, p: Px4ParamSet, out: NavOutput, *, armed: bool, landed: bool, on_ground: bool,
        pos: Vec3, vel: Vec3, yaw: float,
    ) -> tuple[Vec3 | None, float, float]:
        """(acceleration or None with the motors off, yaw rate, collective thrust / hover thrust)."""
        sp = out.setpoint
        self.ramp.update(dt, armed, landed, wants_takeoff(landed, pos, sp), p["COM_SPOOLUP_TIME"], p["MPC_TKO_RAMP_T"])
        if not armed:
            return None, 0.0, 0.0
        if self.ramp.grounded and on_ground:
            return (0.0, 0.0, 0.0), 0.0, IDLE_THRUST  # motors idling
        gains, lim = self.gains(p), out.limits
        up = self.ramp.climb_limit(lim.up_speed, gains.z_vel_p)
        if up != lim.up_speed:
            lim = MotionLimits(lim.xy_speed, up, lim.down_speed, lim.acc_hor, lim.acc_up, lim.acc_down)
        vel_sp = velocity_command(pos, sp, gains, lim)
        accel = acceleration_command(vel, vel_sp, sp.acceleration, gains, lim)
        load = collective_thrust(vel, vel_sp, sp.acceleration, gains)
        push = self._hover_error.update(dt, not landed)  # PX4 resets it while landed
        return (accel[0], accel[1], accel[2] + push), yaw_rate_command(sp, yaw, p), load


def yaw_rate_command(sp: MotionSetpoint, yaw: float, p: Px4ParamSet) -> float:
    max_rate = math.radians(p["MPC_YAWRAUTO_MAX"])
    if sp.yaw == sp.yaw:
        rate = YAW_P * wrap_pi(sp.yaw - yaw)
    elif sp.yaw_rate == sp.yaw_rate:
        rate = sp.yaw_rate
    else:
        return 0.0
    return max(-max_rate, min(max_rate, rate))
