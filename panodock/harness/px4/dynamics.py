"""A multicopter as a point mass in local NED, flown by a PX4-like cascaded position controller.

Position error -> velocity setpoint (P gain, speed limits) -> acceleration (P gain on the
velocity error plus feed-forward, acceleration limits) -> the body. The ground is the plane
D = 0: the body cannot go below it and does not slide on it. Pure Python floats, no clock.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

GRAVITY = 9.80665
NAN = float("nan")

Vec3 = tuple[float, float, float]
NAN3: Vec3 = (NAN, NAN, NAN)


def _finite(v: float) -> bool:
    return v == v and v not in (math.inf, -math.inf)


@dataclass(frozen=True)
class ControlGains:
    """MPC_XY_P, MPC_Z_P, MPC_XY_VEL_P_ACC, MPC_Z_VEL_P_ACC."""

    xy_p: float = 0.95
    z_p: float = 1.0
    xy_vel_p: float = 1.8
    z_vel_p: float = 4.0


@dataclass(frozen=True)
class MotionLimits:
    """Speed (m/s) and acceleration (m/s^2) limits; ``up``/``down`` are magnitudes."""

    xy_speed: float
    up_speed: float
    down_speed: float
    acc_hor: float
    acc_up: float
    acc_down: float


@dataclass(frozen=True)
class MotionSetpoint:
    """What to fly: per axis a position, a velocity (or feed-forward) and/or an acceleration.

    NaN marks an axis component that is not given. Yaw NaN holds the current heading.
    """

    position: Vec3 = NAN3
    velocity: Vec3 = NAN3
    acceleration: Vec3 = NAN3
    yaw: float = NAN
    yaw_rate: float = NAN


def velocity_command(
    position: Vec3, setpoint: MotionSetpoint, gains: ControlGains, limits: MotionLimits
) -> Vec3:
    """The velocity the position loop asks for (NaN on an axis that has neither position nor velocity)."""
    out = [NAN, NAN, NAN]
    for i in range(3):
        p_sp = setpoint.position[i]
        v_ff = setpoint.velocity[i]
        if _finite(p_sp):
            gain = gains.z_p if i == 2 else gains.xy_p
            out[i] = gain * (p_sp - position[i]) + (v_ff if _finite(v_ff) else 0.0)
        elif _finite(v_ff):
            out[i] = v_ff
    vx, vy, vz = out
    if _finite(vx) or _finite(vy):
        hx = vx if _finite(vx) else 0.0
        hy = vy if _finite(vy) else 0.0
        norm = math.hypot(hx, hy)
        if norm > limits.xy_speed:
            scale = limits.xy_speed / norm
            vx = vx * scale if _finite(vx) else vx
            vy = vy * scale if _finite(vy) else vy
    if _finite(vz):  # PX4's math::constrain: the lower bound wins (take-off ramp: up speed < 0)
        lo, hi = -limits.up_speed, limits.down_speed
        vz = lo if vz < lo else (hi if vz > hi else vz)
    return (vx, vy, vz)


def acceleration_command(
    velocity: Vec3,
    velocity_sp: Vec3,
    acceleration_ff: Vec3,
    gains: ControlGains,
    limits: MotionLimits,
) -> Vec3:
    """The acceleration the velocity loop asks for, within the acceleration limits."""
    out = [0.0, 0.0, 0.0]
    for i in range(3):
        gain = gains.z_vel_p if i == 2 else gains.xy_vel_p
        a_ff = acceleration_ff[i]
        if _finite(velocity_sp[i]):
            out[i] = gain * (velocity_sp[i] - velocity[i]) + (a_ff if _finite(a_ff) else 0.0)
        elif _finite(a_ff):
            out[i] = a_ff
        else:  # nothing given on this axis: brake to a stop
            out[i] = -gain * velocity[i]
    ax, ay, az = out
    norm = math.hypot(ax, ay)
    if norm > limits.acc_hor:
        ax, ay = ax * limits.acc_hor / norm, ay * limits.acc_hor / norm
    az = min(max(az, -limits.acc_up), limits.acc_down)
    return (ax, ay, az)


def braking_point(position: Vec3, velocity: Vec3, limits: MotionLimits) -> Vec3:
    """Where the vehicle comes to rest if it brakes now at the acceleration limits."""
    x = position[0] + velocity[0] * abs(velocity[0]) / (2.0 * limits.acc_hor)
    y = position[1] + velocity[1] * abs(velocity[1]) / (2.0 * limits.acc_hor)
    acc_z = limits.acc_down if velocity[2] < 0 else limits.acc_up
    z = position[2] + velocity[2] * abs(velocity[2]) / (2.0 * acc_z)
    return (x, y, min(z, 0.0))


def wrap_pi(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class WindConfig:
    """Mean wind (m/s, blowing from ``from_deg`` degrees from north), gusts (std m/s per horizontal
    axis, a third of it vertically, correlation time s), linear rotor drag (1/s), and how fast PX4's
    velocity-loop integrator (MPC_XY_VEL_I_ACC) takes up a steady push (time constant s)."""

    speed: float = 0.0
    from_deg: float = 0.0
    gust_std: float = 0.0
    gust_tau_s: float = 2.0
    drag: float = 0.35
    integrator_tau_s: float = 2.5


class WindModel:
    """The push of the air on the body as an acceleration, less what PX4's integrator has already
    learnt to cancel: a steady wind costs a transient, gusts move the vehicle. Seeded, no clock."""

    def __init__(self, config: WindConfig, rng: random.Random) -> None:
        self.config, self._rng = config, rng
        a = math.radians(config.from_deg)
        self._mean = (-config.speed * math.cos(a), -config.speed * math.sin(a), 0.0)
        self._gust = [0.0, 0.0, 0.0]
        self._learnt = [0.0, 0.0, 0.0]

    @property
    def air_velocity(self) -> Vec3:
        return (self._mean[0] + self._gust[0], self._mean[1] + self._gust[1], self._gust[2])

    def disturbance(self, dt: float, velocity: Vec3, on_ground: bool) -> Vec3:
        c = self.config
        decay = math.exp(-dt / c.gust_tau_s) if c.gust_tau_s > 0 else 0.0
        for i, std in enumerate((c.gust_std, c.gust_std, c.gust_std / 3.0)):
            self._gust[i] = self._gust[i] * decay + std * math.sqrt(1.0 - decay * decay) * self._rng.gauss(0.0, 1.0)
        if on_ground:  # PX4 resets the integrator on the ground
            self._learnt = [0.0, 0.0, 0.0]
            return (0.0, 0.0, 0.0)
        air = self.air_velocity
        push = [c.drag * (air[i] - velocity[i]) for i in range(3)]
        k = min(1.0, dt / c.integrator_tau_s) if c.integrator_tau_s > 0 else 1.0
        out = []
        for i in range(3):
            self._learnt[i] += (push[i] - self._learnt[i]) * k
            out.append(push[i] - self._learnt[i])
        return (out[0], out[1], out[2])


class PointMassBody:
    """True state of the vehicle: position, velocity, last acceleration and heading (NED, m, rad)."""

    GROUND_D = 0.0

    def __init__(self, position: Vec3 = (0.0, 0.0, 0.0), yaw: float = 0.0, wind: WindModel | None = None) -> None:
        if position[2] > self.GROUND_D:
            raise ValueError(f"start position D={position[2]} is below the ground (D=0)")
        self.position: Vec3 = position
        self.velocity: Vec3 = (0.0, 0.0, 0.0)
        self.acceleration: Vec3 = (0.0, 0.0, 0.0)
        self.yaw = yaw
        self.yaw_rate = 0.0
        self.on_ground = position[2] >= self.GROUND_D
        self.wind = wind

    def step(self, dt: float, accel_cmd: Vec3 | None, yaw_rate_cmd: float = 0.0) -> None:
        """Advance ``dt`` seconds; ``accel_cmd`` None means motors off (free fall)."""
        if accel_cmd is None:
            ax, ay, az = 0.0, 0.0, GRAVITY
            yaw_rate_cmd = 0.0
        else:
            ax, ay, az = accel_cmd
        x, y, z = self.position
        vx, vy, vz = self.velocity
        if self.on_ground and az >= 0.0:
            # resting on the ground: no sliding, no sinking
            self.velocity = (0.0, 0.0, 0.0)
            self.acceleration = (0.0, 0.0, 0.0)
            self.position = (x, y, self.GROUND_D)
            self.yaw_rate = 0.0
            if self.wind is not None:
                self.wind.disturbance(dt, self.velocity, True)
            return
        if self.wind is not None and accel_cmd is not None:
            dx, dy, dz = self.wind.disturbance(dt, self.velocity, False)
            ax, ay, az = ax + dx, ay + dy, az + dz
        vx2, vy2, vz2 = vx + ax * dt, vy + ay * dt, vz + az * dt
        x2 = x + 0.5 * (vx + vx2) * dt
        y2 = y + 0.5 * (vy + vy2) * dt
        z2 = z + 0.5 * (vz + vz2) * dt
        if z2 >= self.GROUND_D:
            z2, vx2, vy2, vz2 = self.GROUND_D, 0.0, 0.0, 0.0
            self.on_ground = True
        else:
            self.on_ground = False
        self.position = (x2, y2, z2)
        self.velocity = (vx2, vy2, vz2)
        self.acceleration = (ax, ay, az)
        self.yaw_rate = yaw_rate_cmd if not self.on_ground else 0.0
        self.yaw = wrap_pi(self.yaw + self.yaw_rate * dt)

    def attitude(self) -> tuple[float, float, float]:
        """Roll, pitch, yaw (rad) of a multicopter producing the current acceleration."""
        ax, ay, az = self.acceleration
        fx, fy, fz = -ax, -ay, GRAVITY - az  # body z axis direction (down), unnormalised
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if norm < 1e-6:
            return (0.0, 0.0, self.yaw)
        fx, fy, fz = fx / norm, fy / norm, fz / norm
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = c * fx + s * fy, -s * fx + c * fy  # into the heading frame
        roll = math.asin(max(-1.0, min(1.0, -hy)))
        pitch = math.atan2(hx, fz)
        return (roll, pitch, self.yaw)

    def thrust_ratio(self) -> float:
        """Thrust relative to hover thrust for the current acceleration."""
        ax, ay, az = self.acceleration
        return math.sqrt(ax * ax + ay * ay + (GRAVITY - az) ** 2) / GRAVITY


class HoverThrustError:
    """The vehicle needs more thrust to hover than PX4's hover-thrust estimate says: a downward
    push that the velocity loop's integrator takes up in the air (linearly, in ``fade_s``) and
    that comes back once landed (PX4 resets the integrator while landed). It delays lift-off and slows
    the first metres of a climb, as measured on PX4 SITL (SIH)."""

    def __init__(self, push: float, fade_s: float) -> None:
        self.push, self.fade_s = push, fade_s
        self._left = 1.0

    def update(self, dt: float, flying: bool) -> float:
        """The downward acceleration (m/s^2) left over this step."""
        if not flying:
            self._left = 1.0
        elif self.fade_s > 0.0:
            self._left = max(0.0, self._left - dt / self.fade_s)
        else:
            self._left = 0.0
        return self.push * self._left


class TakeoffRamp:
    """PX4's take-off handling: spool-up after arming, then a ramp on the allowed climb speed.

    States follow PX4 (disarmed, spool-up, ready, ramp-up, flight). During the ramp the allowed
    climb speed goes linearly from ``-g / MPC_Z_VEL_P_ACC`` (motors barely lifting) to the climb
    limit over MPC_TKO_RAMP_T seconds.
    """

    DISARMED, SPOOLUP, READY, RAMPUP, FLIGHT = range(5)

    def __init__(self) -> None:
        self.state = self.DISARMED
        self._armed_for = 0.0
        self._progress = 0.0

    def update(
        self, dt: float, armed: bool, landed: bool, want_takeoff: bool, spoolup_s: float, ramp_s: float
    ) -> None:
        if not armed:
            self.state, self._armed_for = self.DISARMED, 0.0
            return
        self._armed_for += dt
        if self.state == self.DISARMED:
            self.state = self.SPOOLUP
        if self.state == self.SPOOLUP and self._armed_for >= spoolup_s:
            self.state = self.READY
        if self.state == self.READY and want_takeoff:
            self.state, self._progress = self.RAMPUP, 0.0
        if self.state == self.RAMPUP:
            self._progress = 1.0 if ramp_s <= dt else self._progress + dt / ramp_s
            if self._progress >= 1.0:
                self.state = self.FLIGHT
        if self.state == self.FLIGHT and landed:
            self.state = self.READY

    def climb_limit(self, up_speed: float, z_vel_p: float) -> float:
        """The climb speed allowed now (may be negative: a descent is demanded)."""
        if self.state in (self.DISARMED, self.SPOOLUP, self.READY):
            return -GRAVITY / z_vel_p
        if self.state == self.RAMPUP:
            start = -GRAVITY / z_vel_p
            return start + min(self._progress, 1.0) * (up_speed - start)
        return up_speed

    @property
    def ramping(self) -> bool:
        return self.state == self.RAMPUP

    @property
    def grounded(self) -> bool:
        """True while the motors may not lift the vehicle off (before the ramp)."""
        return self.state in (self.DISARMED, self.SPOOLUP, self.READY)
