"""A simulated PX4 multicopter without sockets or clocks: feed it, step it, read it.

:class:`Px4Model` puts together the commander rules (:mod:`panodock.harness.px4.commander`), the
per-mode navigator, PX4's take-off handling and position controller, a point-mass body on flat
ground, the position estimate (optionally drifting), the battery and the land detector. Time is
an argument everywhere: :meth:`Px4Model.step` integrates up to ``now`` in fixed physics steps;
commands act on the state of the last step. Cheap per step (pure Python floats), so a lockstep
Monte Carlo harness can run it directly.
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping, Sequence

from panodock.harness.px4 import modes as m
from panodock.harness.px4.battery import BatteryModel, charge_state
from panodock.harness.px4.commander import Px4Commander, VehicleSnapshot
from panodock.harness.px4.dynamics import (
    GRAVITY,
    NAN,
    ControlGains,
    MotionLimits,
    MotionSetpoint,
    PointMassBody,
    HoverThrustError,
    TakeoffRamp,
    Vec3,
    WindConfig,
    WindModel,
    acceleration_command,
    velocity_command,
    wrap_pi,
)
from panodock.harness.px4.estimator import EstimatorNoise, PositionEstimator
from panodock.harness.px4.land_detector import LandDetector
from panodock.harness.px4.modes import FlightMode, StatusText
from panodock.harness.px4.navigator import NavOutput, Px4Navigator
from panodock.harness.px4.params import Px4ParamSet

YAW_P = 2.8  # 1/s
DEFAULT_HOME_GLOBAL = (47.397742, 8.545594, 488.0)  # PX4 SITL's default origin (lat, lon, AMSL m)
EARTH_RADIUS_M = 6378137.0
MAV_FRAME_LOCAL_NED = 1
TYPE_MASK_FORCE = 512
TYPE_MASK_YAW = 1024
TYPE_MASK_YAW_RATE = 2048
TAKEOFF_TRIGGER_HEIGHT = 0.2  # m above the vehicle (PX4 FlightTask::_checkTakeoff)
TAKEOFF_TRIGGER_CLIMB = 0.3  # m/s upwards
IDLE_THRUST = 0.1  # of hover thrust, motors idling on the ground
MIN_THRUST = 0.24  # MPC_THR_MIN / MPC_THR_HOVER
# A downward push that the velocity integrator takes up in the air (linearly, in HOVER_PUSH_FADE_S):
# lumps SIH's thrust deficit at lift-off and the slow first metres of a climb; calibrated on PX4
# SITL (2.0 m at ~6.3 s after arming on a 2.5 m position setpoint, AUTO take-off 2.3 m at ~7 s).
HOVER_PUSH = 3.0  # m/s^2
HOVER_PUSH_FADE_S = 5.0
HOLD_LIFTOFF_M = 0.5  # Hold entered armed on the ground but not detected landed: PX4 lifts 0.2-1 m


def _collective_thrust(vel: Vec3, vel_sp: Vec3, acc_ff: Vec3, gains: ControlGains) -> float:
    """Vertical thrust relative to hover thrust that the velocity loop asks for (not limited by
    the acceleration limits, floored at MPC_THR_MIN): what PX4's land detector looks at."""
    if vel_sp[2] == vel_sp[2]:
        az = gains.z_vel_p * (vel_sp[2] - vel[2]) + (acc_ff[2] if acc_ff[2] == acc_ff[2] else 0.0)
    else:
        az = acc_ff[2] if acc_ff[2] == acc_ff[2] else -gains.z_vel_p * vel[2]
    return max(MIN_THRUST, 1.0 - az / GRAVITY)


def _masked(values: Sequence[float], mask: int, first_bit: int) -> Vec3:
    out = []
    for i, v in enumerate(values):
        v = float(v)
        out.append(NAN if (mask & (first_bit << i)) or not math.isfinite(v) else v)
    return (out[0], out[1], out[2])


class Px4Model:
    """A simulated PX4 multicopter, booted at ``boot_time`` at rest on the ground at the origin.

    Parameters
    ----------
    params
        PX4 parameter overrides (names of :mod:`panodock.harness.px4.params`).
    seed, noise
        The position estimate drifts and jitters (seeded by ``seed``) as PX4 SITL's does
        (:data:`~panodock.harness.px4.estimator.SIH_NOISE`, the default); an
        :class:`EstimatorNoise` gives other magnitudes; ``noise=False``: the exact truth.
    wind
        Wind and gusts on the body (:class:`WindConfig`), seeded by ``seed``; None: still air.
    boot_time
        Time of boot (the clock's time in the shell).
    prearm_delay
        Seconds after boot during which arming is refused.
    physics_dt
        Integration step (s).
    battery_flight_time_s
        Hover endurance of a full battery (s).
    rc_present
        Whether an RC (the pilot) is connected; without it the manual modes cannot be selected
        and a Position/Altitude/Stabilized offboard-loss failsafe falls back to NAV_RCL_ACT.
    home_global
        Latitude, longitude (deg) and AMSL altitude (m) of the local origin.
    land_requires_descent
        PX4's land detector rule (default): a landing is detected only while a descent is
        commanded (velocity setpoint down >= 1.1 x LNDMC_Z_VEL_MAX, as AUTO.LAND does) and the
        thrust is low; False: on the ground and slow is enough (the earlier, laxer rule).
    """

    def __init__(
        self,
        params: Mapping[str, float] | None = None,
        *,
        seed: int = 0,
        noise: bool | EstimatorNoise = True,
        wind: WindConfig | None = None,
        boot_time: float = 0.0,
        prearm_delay: float = 4.0,
        physics_dt: float = 0.01,
        battery_flight_time_s: float = 1200.0,
        rc_present: bool = True,
        home_global: tuple[float, float, float] = DEFAULT_HOME_GLOBAL,
        land_requires_descent: bool = True,
    ) -> None:
        if not 0.0 < physics_dt <= 0.1:
            raise ValueError(f"physics_dt must be in (0, 0.1] s, got {physics_dt}")
        if not prearm_delay >= 0.0:
            raise ValueError(f"prearm_delay must be >= 0, got {prearm_delay}")
        self.params = Px4ParamSet(params)
        self.physics_dt = float(physics_dt)
        self.home_global = home_global
        self._body = PointMassBody(wind=None if wind is None else WindModel(wind, random.Random(f"wind-{seed}")))
        self._est = PositionEstimator(random.Random(seed) if noise else None,
                                      noise if isinstance(noise, EstimatorNoise) else None)
        self._battery = BatteryModel(flight_time_s=battery_flight_time_s)
        self._land = LandDetector(requires_descent=land_requires_descent)
        self._ramp = TakeoffRamp()
        self._hover_error = HoverThrustError(HOVER_PUSH, HOVER_PUSH_FADE_S)
        self._nav = Px4Navigator()
        self._boot_time = float(boot_time)
        self._time = float(boot_time)
        self._offboard: MotionSetpoint | None = None
        self._last_nav: NavOutput | None = None
        self._gains_version = -1
        self._gains = ControlGains()
        self._commander_ready = False
        self._commander = Px4Commander(
            self.params,
            enter_mode=self._enter_mode,
            boot_time=self._boot_time,
            prearm_delay=prearm_delay,
            rc_present=bool(rc_present),
            home_alt_amsl=home_global[2],
        )
        self._commander_ready = True
        self._enter_mode(m.AUTO_LOITER, None, None)

    # ------------------------------------------------------------------ state (read-only)
    @property
    def time(self) -> float:
        """Simulated time the state belongs to."""
        return self._time

    @property
    def armed(self) -> bool:
        return self._commander.armed

    @property
    def mode(self) -> FlightMode:
        return self._commander.mode

    @property
    def main_mode(self) -> int:
        return self._commander.mode.main

    @property
    def sub_mode(self) -> int:
        return self._commander.mode.sub

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT.custom_mode: main << 16 | sub << 24."""
        return self._commander.mode.custom_mode

    @property
    def base_mode(self) -> int:
        return m.base_mode_flags(self._commander.mode, self._commander.armed)

    @property
    def system_status(self) -> int:
        if not self._commander.armed:
            return m.MAV_STATE_STANDBY
        return m.MAV_STATE_CRITICAL if self._commander.failsafe else m.MAV_STATE_ACTIVE

    @property
    def failsafe_active(self) -> bool:
        return self._commander.failsafe

    @property
    def landed(self) -> bool:
        """The land detector's verdict (always True while disarmed, as in PX4)."""
        return self._land.landed

    @property
    def landed_state(self) -> int:
        """EXTENDED_SYS_STATE.landed_state (MAV_LANDED_STATE)."""
        if self._land.landed:
            return m.LANDED_STATE_ON_GROUND
        out = self._last_nav
        if out is not None and out.taking_off:
            return m.LANDED_STATE_TAKEOFF
        if out is not None and out.landing:
            return m.LANDED_STATE_LANDING
        return m.LANDED_STATE_IN_AIR

    @property
    def position_ned(self) -> Vec3:
        """The position estimate, as LOCAL_POSITION_NED reports it (m)."""
        return self._est.position

    @property
    def velocity_ned(self) -> Vec3:
        return self._est.velocity

    @property
    def true_position_ned(self) -> Vec3:
        return self._body.position

    @property
    def true_velocity_ned(self) -> Vec3:
        return self._body.velocity

    @property
    def acceleration_ned(self) -> Vec3:
        return self._body.acceleration

    @property
    def attitude(self) -> tuple[float, float, float]:
        """Roll, pitch, yaw (rad) of a multicopter producing the current acceleration."""
        return self._body.attitude()

    @property
    def yaw_rate(self) -> float:
        return self._body.yaw_rate

    @property
    def home_ned(self) -> Vec3:
        return self._commander.home

    @property
    def battery(self) -> BatteryModel:
        return self._battery

    @property
    def battery_remaining(self) -> float:
        """Remaining charge as a fraction in [0, 1]."""
        return self._battery.remaining

    @property
    def battery_charge_state(self) -> int:
        """MAV_BATTERY_CHARGE_STATE (escalates only, while armed)."""
        return self._commander.warning

    @property
    def rc_present(self) -> bool:
        """Whether an RC (a safety pilot) is connected."""
        return self._commander.rc_present

    def in_prearm(self, now: float) -> bool:
        return self._commander.in_prearm(now)

    def offboard_stream_ok(self, now: float) -> bool:
        """Would OFFBOARD be accepted now?"""
        return self._commander.offboard_stream_ok(now)

    def time_boot_ms(self, now: float) -> int:
        return int(max(0.0, now - self._boot_time) * 1000.0) & 0xFFFFFFFF

    def local_to_global(self, ned: Vec3) -> tuple[float, float, float]:
        """Latitude, longitude (deg) and AMSL altitude (m) of a local NED point (flat earth)."""
        lat0, lon0, alt0 = self.home_global
        lat = lat0 + math.degrees(ned[0] / EARTH_RADIUS_M)
        lon = lon0 + math.degrees(ned[1] / (EARTH_RADIUS_M * math.cos(math.radians(lat0))))
        return (lat, lon, alt0 - ned[2])

    def pop_statustexts(self) -> list[StatusText]:
        """STATUSTEXTs raised by :meth:`step` and the pilot hooks since the last call."""
        return self._commander.pop_texts()

    # ------------------------------------------------------------------ inputs
    def command_long(
        self, now: float, command: int, params7: Sequence[float], *, source_component: int = 0
    ) -> tuple[int, list[StatusText]]:
        """Handle a COMMAND_LONG/COMMAND_INT aimed at the autopilot: (MAV_RESULT, STATUSTEXTs).

        ``params7`` are param1..param7 (NaN where not given). Link-level commands (message
        intervals and requests) belong to the MAVLink shell and are UNSUPPORTED here.
        """
        if len(params7) != 7:
            raise ValueError(f"a command has 7 params, got {len(params7)}")
        p = [float(v) for v in params7]
        return self._commander.command_long(now, int(command), p, self._snapshot(), source_component)

    def set_position_target(
        self,
        now: float,
        type_mask: int,
        position: Sequence[float],
        velocity: Sequence[float],
        yaw: float,
        *,
        acceleration: Sequence[float] = (0.0, 0.0, 0.0),
        yaw_rate: float = 0.0,
        frame: int = MAV_FRAME_LOCAL_NED,
    ) -> bool:
        """SET_POSITION_TARGET_LOCAL_NED; False (ignored) for another frame or nothing to fly."""
        if frame != MAV_FRAME_LOCAL_NED:
            return False
        mask = int(type_mask)
        pos = _masked(position, mask, 1)
        vel = _masked(velocity, mask, 8)
        acc = _masked(acceleration, mask | (0x1C0 if mask & TYPE_MASK_FORCE else 0), 64)
        if all(v != v for v in pos + vel + acc):
            return False
        yaw_sp = NAN if (mask & TYPE_MASK_YAW) or not math.isfinite(yaw) else float(yaw)
        rate_sp = NAN if (mask & TYPE_MASK_YAW_RATE) or not math.isfinite(yaw_rate) else float(yaw_rate)
        self._offboard = MotionSetpoint(pos, vel, acc, yaw_sp, rate_sp)
        self._commander.note_setpoint(now)
        return True

    def pilot_set_mode(self, now: float, main: int, sub: int = 0) -> bool:
        """A pilot switching mode on the RC; False (with PX4's STATUSTEXT) when refused."""
        mode = m.mode_from_command(int(main), int(sub))
        if mode is None:
            raise ValueError(f"no PX4 mode with main {main} and sub {sub}")
        return self._commander.pilot_set_mode(now, mode)

    def pilot_move_sticks(self, now: float) -> bool:
        """A pilot moving the sticks: takes over into Position where COM_RC_OVERRIDE allows it."""
        return self._commander.pilot_move_sticks(now)

    def set_battery(self, fraction: float) -> None:
        self._battery.set_remaining(fraction)

    def set_param(self, name: str, value: float) -> bool:
        """Set a PX4 parameter; False (unchanged) when refused. ValueError for an unknown name."""
        return self.params.set(name, value)

    # ------------------------------------------------------------------ stepping
    def step(self, now: float) -> None:
        """Advance the simulation to ``now`` (no-op if ``now`` is not after the last step)."""
        while now - self._time > 1e-9:
            dt = min(self.physics_dt, now - self._time)
            self._substep(self._time + dt, dt)
            self._time += dt

    def _snapshot(self) -> VehicleSnapshot:
        p = self.params
        state = charge_state(self._battery.remaining, p["BAT_LOW_THR"], p["BAT_CRIT_THR"], p["BAT_EMERGEN_THR"])
        return VehicleSnapshot(self._land.landed, self._land.maybe_landed, self._est.position, state)

    def _enter_mode(self, mode: FlightMode, hold_point: Vec3 | None, takeoff_z: float | None) -> None:
        if (mode == m.AUTO_LOITER and hold_point is None and self._commander_ready and self._commander.armed
                and not self._land.landed and self._body.position[2] > -HOLD_LIFTOFF_M):
            x, y, z = self._est.position
            hold_point = (x, y, z - HOLD_LIFTOFF_M)  # PX4's loiter point is not on the ground: it lifts off
        self._nav.enter(
            mode, self._est.position, self._est.velocity, self._commander.home, self.params,
            landed=self._land.landed, hold_point=hold_point, takeoff_z=takeoff_z,
        )

    def _control_gains(self) -> ControlGains:
        if self._gains_version != self.params.version:
            p = self.params
            self._gains = ControlGains(p["MPC_XY_P"], p["MPC_Z_P"], p["MPC_XY_VEL_P_ACC"], p["MPC_Z_VEL_P_ACC"])
            self._gains_version = p.version
        return self._gains

    def _substep(self, t: float, dt: float) -> None:
        p, cmdr, body = self.params, self._commander, self._body
        pos, vel = self._est.position, self._est.velocity
        out = self._nav.update(dt, pos, cmdr.home, p, self._offboard)
        if out.takeoff_done and cmdr.armed and not self._land.landed:
            cmdr.takeoff_finished(self._nav.takeoff_hold_point)
            out = self._nav.update(dt, pos, cmdr.home, p, self._offboard)
        self._last_nav = out
        sp = out.setpoint
        want_takeoff = self._land.landed and (
            (sp.position[2] == sp.position[2] and sp.position[2] < pos[2] - TAKEOFF_TRIGGER_HEIGHT)
            or (sp.velocity[2] == sp.velocity[2] and sp.velocity[2] < -TAKEOFF_TRIGGER_CLIMB)
        )
        self._ramp.update(dt, cmdr.armed, self._land.landed, want_takeoff, p["COM_SPOOLUP_TIME"], p["MPC_TKO_RAMP_T"])
        accel: Vec3 | None
        if not cmdr.armed:
            accel, yaw_rate, load = None, 0.0, 0.0
        elif self._ramp.grounded and body.on_ground:
            accel, yaw_rate, load = (0.0, 0.0, 0.0), 0.0, IDLE_THRUST  # motors idling
        else:
            gains, lim = self._control_gains(), out.limits
            up = self._ramp.climb_limit(lim.up_speed, gains.z_vel_p)
            if up != lim.up_speed:
                lim = MotionLimits(lim.xy_speed, up, lim.down_speed, lim.acc_hor, lim.acc_up, lim.acc_down)
            vel_sp = velocity_command(pos, sp, gains, lim)
            accel = acceleration_command(vel, vel_sp, sp.acceleration, gains, lim)
            load = _collective_thrust(vel, vel_sp, sp.acceleration, gains)
            push = self._hover_error.update(dt, not self._land.landed)  # PX4 resets it while landed
            accel = (accel[0], accel[1], accel[2] + push)
            yaw_rate = self._yaw_rate_command(sp)
        thrust = load
        body.step(dt, accel, yaw_rate)
        self._est.update(dt, body.position, body.velocity, on_ground=body.on_ground)
        self._battery.drain(dt, body.thrust_ratio() if accel is not None and load > IDLE_THRUST else load)
        was_landed = self._land.landed
        self._land.update(
            dt,
            armed=cmdr.armed,
            on_ground=body.on_ground,
            thrust=thrust,
            velocity=self._est.velocity,
            velocity_setpoint_z=sp.velocity[2],
            taking_off=self._ramp.ramping,
            z_vel_max=p["LNDMC_Z_VEL_MAX"],
            xy_vel_max=p["LNDMC_XY_VEL_MAX"],
        )
        cmdr.update(t, self._snapshot(), was_landed)

    def _yaw_rate_command(self, sp: MotionSetpoint) -> float:
        max_rate = math.radians(self.params["MPC_YAWRAUTO_MAX"])
        if sp.yaw == sp.yaw:
            rate = YAW_P * wrap_pi(sp.yaw - self._body.yaw)
        elif sp.yaw_rate == sp.yaw_rate:
            rate = sp.yaw_rate
        else:
            return 0.0
        return max(-max_rate, min(max_rate, rate))
