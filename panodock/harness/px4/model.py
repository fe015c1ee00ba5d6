"""A simulated PX4 multicopter without sockets or clocks: feed it, step it, read it.

:class:`Px4Model` puts together the commander rules (:mod:`panodock.harness.px4.commander`), the
per-mode navigator, PX4's take-off handling and position controller, a point-mass body on flat
ground, the position estimate (optionally drifting), the battery and the land detector. Time is
an argument everywhere: :meth:`Px4Model.step` integrates up to ``now`` in fixed physics steps;
commands act on the state of the last step. Cheap per step (pure Python floats), so a lockstep
Monte Carlo harness can run it directly.
"""

from __future__ import annotations

import random
import time
from collections.abc import Mapping, Sequence

from panodock.harness.px4 import geo
from panodock.harness.px4 import modes as m
from panodock.harness.px4 import nav_commands
from panodock.harness.px4.battery import BatteryModel, charge_state
from panodock.harness.px4.commander import Px4Commander, VehicleSnapshot
from panodock.harness.px4.dynamics import MotionSetpoint, PointMassBody, Vec3, WindConfig, WindModel
from panodock.harness.px4.estimator import SIH_NOISE, EstimatorNoise, HoldSwing, PositionEstimator
from panodock.harness.px4.flight_control import IDLE_THRUST, FlightControl
from panodock.harness.px4.land_detector import LandDetector
from panodock.harness.px4.mission import MissionStore
from panodock.harness.px4.modes import FlightMode, StatusText
from panodock.harness.px4.navigator import NavOutput, Px4Navigator
from panodock.harness.px4.offboard import MAV_FRAME_LOCAL_NED, offboard_setpoint
from panodock.harness.px4.params import Px4ParamSet

DEFAULT_HOME_GLOBAL = (47.397742, 8.545594, 488.0)  # PX4 SITL's default origin (lat, lon, AMSL m)
EARTH_RADIUS_M = geo.EARTH_RADIUS_M
HOLD_LIFTOFF_M = 0.5  # Hold entered armed on the ground but not detected landed: PX4 lifts 0.2-1 m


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
    range_valid_on_ground
        Whether PX4's distance to the ground stays valid on the ground (SIH's range sensor): False,
        PX4's usual case, triples the land detector's stage times (see :mod:`.land_detector`).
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
        range_valid_on_ground: bool = False,
    ) -> None:
        if not 0.0 < physics_dt <= 0.1:
            raise ValueError(f"physics_dt must be in (0, 0.1] s, got {physics_dt}")
        if not prearm_delay >= 0.0:
            raise ValueError(f"prearm_delay must be >= 0, got {prearm_delay}")
        self._options = dict(seed=seed, noise=noise, wind=wind, prearm_delay=prearm_delay, physics_dt=physics_dt,
                             battery_flight_time_s=battery_flight_time_s, rc_present=rc_present,
                             home_global=home_global, land_requires_descent=land_requires_descent,
                             range_valid_on_ground=range_valid_on_ground)
        self.params = Px4ParamSet(params)
        self.unix_boot_time = time.time()  # SYSTEM_TIME / FLIGHT_INFORMATION (PX4 SITL sends wall time)
        self.flight_uuid = random.Random(f"uuid-{seed}").getrandbits(63)
        self.mission = MissionStore()
        self.physics_dt = float(physics_dt)
        self.home_global = home_global
        self._body = PointMassBody(wind=None if wind is None else WindModel(wind, random.Random(f"wind-{seed}")))
        self._est = PositionEstimator(random.Random(seed) if noise else None,
                                      noise if isinstance(noise, EstimatorNoise) else None)
        self._swing = HoldSwing(random.Random(f"swing-{seed}") if noise else None,
                                noise if isinstance(noise, EstimatorNoise) else SIH_NOISE)
        self._battery = BatteryModel(flight_time_s=battery_flight_time_s)
        self._land = LandDetector(requires_descent=land_requires_descent)
        self.range_valid_on_ground = range_valid_on_ground
        self._control = FlightControl()
        self._nav = Px4Navigator(self.mission, self.global_to_local)
        self._thrust = 0.0
        self._boot_time = float(boot_time)
        self._time = float(boot_time)
        self._offboard: MotionSetpoint | None = None
        self._last_nav: NavOutput | None = None
        self._commander_ready = False
        self._commander = Px4Commander(
            self.params,
            enter_mode=self._enter_mode,
            boot_time=self._boot_time,
            prearm_delay=prearm_delay,
            rc_present=bool(rc_present),
            home_alt_amsl=home_global[2],
        )
        self._commander.mission_valid = lambda: self.mission.valid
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
        return geo.local_to_global(self.home_global, ned)

    def global_to_local(self, lat: float, lon: float, alt: float) -> Vec3:
        """The local NED point of a latitude, longitude (deg) and AMSL altitude (m)."""
        return geo.global_to_local(self.home_global, lat, lon, alt)

    @property
    def boot_time(self) -> float:
        return self._boot_time

    @property
    def armed_at(self) -> float | None:
        return self._commander.armed_at

    @property
    def takeoff_at(self) -> float | None:
        return self._commander.takeoff_at

    @property
    def range_valid(self) -> bool:
        """PX4's ``dist_bottom_valid``: SIH's range sensor in range (0-100 m) in the air; on the
        ground as ``range_valid_on_ground``."""
        return self.range_valid_on_ground if self._body.on_ground else \
            -self._body.position[2] < self.params["SIH_DISTSNSR_MAX"]

    @property
    def throttle(self) -> float:
        """Collective thrust as a fraction of full thrust (VFR_HUD.throttle)."""
        return min(1.0, self._thrust * self.params["MPC_THR_HOVER"])

    def rebooted(self, now: float) -> Px4Model:
        """A fresh vehicle booted at ``now``: the same options, the parameters as set now, and the
        stored plans (PX4 keeps parameters and the dataman across a reboot)."""
        new = Px4Model(boot_time=now, **self._options)  # type: ignore[arg-type]
        for name, value in self.params.as_dict().items():
            if new.params[name] != value:
                new.params.set(name, value)
        new.mission = self.mission
        new._nav.mission.store = self.mission
        new._commander.mission_valid = lambda: new.mission.valid
        return new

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
        handled = nav_commands.handle(self, now, int(command), p, source_component)
        if handled is not None:
            return handled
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
        sp = offboard_setpoint(frame, type_mask, position, velocity, yaw, acceleration, yaw_rate)
        if sp is None:
            return False
        self._offboard = sp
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

    def _substep(self, t: float, dt: float) -> None:
        p, cmdr, body = self.params, self._commander, self._body
        pos, vel = self._est.position, self._est.velocity
        out = self._nav.update(dt, pos, cmdr.home, p, self._offboard)
        if out.takeoff_done and cmdr.armed and not self._land.landed:
            cmdr.takeoff_finished(self._nav.takeoff_hold_point)
            out = self._nav.update(dt, pos, cmdr.home, p, self._offboard)
        if out.return_to_launch and cmdr.armed:
            cmdr.request_mode(t, m.AUTO_RTL, [], 0)
            out = self._nav.update(dt, pos, cmdr.home, p, self._offboard)
        self._last_nav = out
        self._swing.update(dt)
        sn, se = self._swing.offset  # the hold swings about the setpoint (HoldSwing) ...
        svn, sve = self._swing.rate  # ... and a velocity setpoint is flown off by the swing's rate
        accel, yaw_rate, load = self._control.update(
            dt, p, out, armed=cmdr.armed, landed=self._land.landed, on_ground=body.on_ground,
            pos=(pos[0] - sn, pos[1] - se, pos[2]), vel=(vel[0] - svn, vel[1] - sve, vel[2]), yaw=body.yaw,
        )
        thrust = self._thrust = load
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
            velocity_setpoint_z=out.setpoint.velocity[2],
            taking_off=self._control.ramp.ramping,
            z_vel_max=p["LNDMC_Z_VEL_MAX"],
            xy_vel_max=p["LNDMC_XY_VEL_MAX"],
            range_valid=self.range_valid,
        )
        cmdr.update(t, self._snapshot(), was_landed)
