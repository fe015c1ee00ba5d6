"""What each PX4 mode flies: the setpoint and limits for the position controller, per mode.

Hold modes (Position, Hold, ...) stop at the braking point and stay there; Takeoff climbs at
MPC_TKO_SPEED to its altitude; Land descends at MPC_LAND_SPEED near the ground (faster above
MPC_LAND_ALT2/ALT1) at the position where it was entered; Return climbs to the return altitude
(RTL_RETURN_ALT, lowered by the RTL_CONE_ANG cone near home), flies home at MPC_XY_CRUISE,
descends to RTL_DESCEND_ALT, waits RTL_LAND_DELAY and lands. Offboard flies the latest setpoint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from panodock.harness.px4 import modes as m
from panodock.harness.px4.dynamics import NAN, MotionLimits, MotionSetpoint, Vec3, braking_point
from panodock.harness.px4.mission import MissionRunner, MissionStore, ToLocal
from panodock.harness.px4.params import Px4ParamSet

TAKEOFF_ALT_ACCEPTANCE = 0.8  # m, PX4 NAV_MC_ALT_RAD
RTL_ALT_ACCEPTANCE = 0.3  # m
RTL_XY_ACCEPTANCE = 1.0  # m


def gradual(x: float, x_low: float, x_high: float, y_low: float, y_high: float) -> float:
    """y_low below x_low, y_high above x_high, linear in between (PX4 math::gradual)."""
    if x <= x_low or x_high <= x_low:
        return y_low if x <= x_low else y_high
    if x >= x_high:
        return y_high
    return y_low + (x - x_low) / (x_high - x_low) * (y_high - y_low)


def land_speed(height: float, p: Px4ParamSet) -> float:
    return gradual(
        height, p["MPC_LAND_ALT2"], p["MPC_LAND_ALT1"], p["MPC_LAND_SPEED"], p["MPC_Z_VEL_MAX_DN"]
    )


def limits_from(p: Px4ParamSet, *, xy_speed: float | None = None, up_speed: float | None = None) -> MotionLimits:
    return MotionLimits(
        xy_speed=p["MPC_XY_VEL_MAX"] if xy_speed is None else xy_speed,
        up_speed=p["MPC_Z_VEL_MAX_UP"] if up_speed is None else up_speed,
        down_speed=p["MPC_Z_VEL_MAX_DN"],
        acc_hor=p["MPC_ACC_HOR"],
        acc_up=p["MPC_ACC_UP_MAX"],
        acc_down=p["MPC_ACC_DOWN_MAX"],
    )


@dataclass(frozen=True)
class NavOutput:
    """One navigator answer: what to fly, within which limits, and what the mode is doing."""

    setpoint: MotionSetpoint
    limits: MotionLimits
    taking_off: bool = False  # AUTO.TAKEOFF climbing
    landing: bool = False  # a landing descent (Land, or Return's last phase)
    takeoff_done: bool = False  # AUTO.TAKEOFF reached its altitude: PX4 switches to Hold
    return_to_launch: bool = False  # a mission's NAV_RETURN_TO_LAUNCH: PX4 switches to Return


@dataclass(frozen=True)
class Orbit:
    """DO_ORBIT: circle ``center`` (local NED) at ``radius`` m, ``speed`` m/s (positive: clockwise)."""

    center: Vec3
    radius: float
    speed: float


class RtlPhase:
    IDLE, CLIMB, RETURN, DESCEND, WAIT, LAND = range(6)


class Px4Navigator:
    """Per-mode setpoint generation; :meth:`enter` on every mode change, :meth:`update` each step."""

    def __init__(self, mission: MissionStore | None = None, to_local: ToLocal | None = None) -> None:
        self.mode = m.AUTO_LOITER
        self.mission = MissionRunner(mission if mission is not None else MissionStore())
        self._to_local: ToLocal = to_local if to_local is not None else (lambda lat, lon, alt: (0.0, 0.0, -alt))
        self.cruise_speed: float | None = None  # DO_CHANGE_SPEED (None: MPC_XY_CRUISE)
        self.orbit: Orbit | None = None
        self._orbit_angle = 0.0
        self._hold: Vec3 = (0.0, 0.0, 0.0)
        self._takeoff_z = 0.0
        self._rtl_phase = RtlPhase.IDLE
        self._rtl_z = 0.0
        self._rtl_descend_z = 0.0
        self._rtl_wait = 0.0

    def enter(
        self,
        mode: m.FlightMode,
        position: Vec3,
        velocity: Vec3,
        home: Vec3,
        p: Px4ParamSet,
        *,
        landed: bool,
        hold_point: Vec3 | None = None,
        takeoff_z: float | None = None,
    ) -> None:
        """Start ``mode`` from the current estimate (``takeoff_z``: AUTO.TAKEOFF's target D)."""
        self.mode = mode
        limits = limits_from(p, xy_speed=p["MPC_XY_CRUISE"])
        if hold_point is not None:
            self._hold = hold_point
        elif landed:
            self._hold = position
        else:
            self._hold = braking_point(position, velocity, limits)
        if mode == m.AUTO_TAKEOFF:
            self._takeoff_z = position[2] - p["MIS_TAKEOFF_ALT"] if takeoff_z is None else takeoff_z
            self._hold = (position[0], position[1], self._takeoff_z)
        elif mode == m.AUTO_RTL:
            self._enter_rtl(position, home, p, landed)
        elif mode == m.AUTO_MISSION:
            self.mission.start(self._hold)
        elif mode == m.ORBIT and self.orbit is not None:
            c = self.orbit.center
            self._orbit_angle = math.atan2(position[1] - c[1], position[0] - c[0])

    def cruise(self, p: Px4ParamSet) -> float:
        return self.cruise_speed if self.cruise_speed is not None else p["MPC_XY_CRUISE"]

    def reposition(self, point: Vec3) -> None:
        """DO_REPOSITION in Hold: loiter at ``point`` from now on."""
        self._hold = point

    def _enter_rtl(self, position: Vec3, home: Vec3, p: Px4ParamSet, landed: bool) -> None:
        if landed:
            self._rtl_phase = RtlPhase.IDLE
            return
        height = home[2] - position[2]
        dist = math.hypot(position[0] - home[0], position[1] - home[1])
        cone = p["RTL_CONE_ANG"]
        if cone <= 0.0:
            return_alt = p["RTL_RETURN_ALT"]
        else:
            cone_alt = dist / math.tan(math.radians(cone)) if cone < 90.0 else 0.0
            return_alt = min(p["RTL_RETURN_ALT"], max(p["RTL_DESCEND_ALT"], cone_alt))
        return_alt = max(return_alt, height)
        self._rtl_z = home[2] - return_alt
        self._rtl_descend_z = home[2] - min(p["RTL_DESCEND_ALT"], return_alt)
        self._rtl_wait = 0.0
        self._rtl_phase = RtlPhase.CLIMB

    def update(
        self, dt: float, position: Vec3, home: Vec3, p: Px4ParamSet, offboard: MotionSetpoint | None
    ) -> NavOutput:
        """The setpoint for this step (the caller decides whether the motors may use it)."""
        mode = self.mode
        if mode == m.OFFBOARD:
            sp = offboard if offboard is not None else MotionSetpoint(position=self._hold)
            return NavOutput(sp, limits_from(p))
        if mode in (m.POSCTL, m.AUTO_LOITER):
            xy = p["MPC_XY_VEL_MAX"] if mode == m.POSCTL else self.cruise(p)
            return NavOutput(MotionSetpoint(position=self._hold), limits_from(p, xy_speed=xy))
        if mode == m.ALTCTL:
            sp = MotionSetpoint(position=(NAN, NAN, self._hold[2]), velocity=(0.0, 0.0, NAN))
            return NavOutput(sp, limits_from(p))
        if mode in (m.STABILIZED, m.MANUAL, m.ACRO):
            return NavOutput(MotionSetpoint(velocity=(0.0, 0.0, 0.0)), limits_from(p))
        if mode == m.AUTO_TAKEOFF:
            limits = limits_from(p, xy_speed=p["MPC_XY_CRUISE"], up_speed=p["MPC_TKO_SPEED"])
            done = position[2] <= self._takeoff_z + TAKEOFF_ALT_ACCEPTANCE
            return NavOutput(MotionSetpoint(position=self._hold), limits, taking_off=not done, takeoff_done=done)
        if mode in m.LANDING_MODES:
            return self._land_output(position, home, p, self._hold)
        if mode == m.AUTO_RTL:
            return self._rtl_output(dt, position, home, p)
        if mode == m.AUTO_MISSION:
            return self._mission_output(dt, position, home, p)
        if mode == m.ORBIT and self.orbit is not None:
            return self._orbit_output(dt, p)
        return NavOutput(MotionSetpoint(position=self._hold), limits_from(p, xy_speed=p["MPC_XY_CRUISE"]))

    def _mission_output(self, dt: float, position: Vec3, home: Vec3, p: Px4ParamSet) -> NavOutput:
        step = self.mission.update(dt, position, home, p, self.cruise(p), self._to_local)
        if step.landing:
            return self._land_output(position, home, p, step.setpoint.position)
        limits = limits_from(p, xy_speed=step.xy_speed, up_speed=p["MPC_TKO_SPEED"] if step.taking_off else None)
        return NavOutput(step.setpoint, limits, taking_off=step.taking_off, return_to_launch=step.return_to_launch)

    def _orbit_output(self, dt: float, p: Px4ParamSet) -> NavOutput:
        o = self.orbit
        assert o is not None
        radius = max(o.radius, 1.0)
        self._orbit_angle += o.speed / radius * dt
        a = self._orbit_angle
        sign = 1.0 if o.speed >= 0 else -1.0
        pos = (o.center[0] + radius * math.cos(a), o.center[1] + radius * math.sin(a), o.center[2])
        vel = (-abs(o.speed) * math.sin(a) * sign, abs(o.speed) * math.cos(a) * sign, NAN)
        return NavOutput(MotionSetpoint(position=pos, velocity=vel), limits_from(p))

    @property
    def takeoff_hold_point(self) -> Vec3:
        return self._hold

    def _land_output(self, position: Vec3, home: Vec3, p: Px4ParamSet, xy: Vec3) -> NavOutput:
        speed = land_speed(home[2] - position[2], p)
        sp = MotionSetpoint(position=(xy[0], xy[1], NAN), velocity=(NAN, NAN, speed))
        return NavOutput(sp, limits_from(p, xy_speed=p["MPC_XY_CRUISE"]), landing=True)

    def _rtl_output(self, dt: float, position: Vec3, home: Vec3, p: Px4ParamSet) -> NavOutput:
        limits = limits_from(p, xy_speed=p["MPC_XY_CRUISE"])
        phase = self._rtl_phase
        if phase == RtlPhase.CLIMB and position[2] <= self._rtl_z + RTL_ALT_ACCEPTANCE:
            phase = RtlPhase.RETURN
            self._hold = (position[0], position[1], self._rtl_z)
        if phase == RtlPhase.RETURN and math.hypot(position[0] - home[0], position[1] - home[1]) < RTL_XY_ACCEPTANCE:
            phase = RtlPhase.DESCEND
        if phase == RtlPhase.DESCEND and abs(position[2] - self._rtl_descend_z) < RTL_ALT_ACCEPTANCE:
            phase = RtlPhase.WAIT
        if phase == RtlPhase.WAIT:
            delay = p["RTL_LAND_DELAY"]
            self._rtl_wait += dt
            if delay >= 0.0 and self._rtl_wait >= delay:
                phase = RtlPhase.LAND
        self._rtl_phase = phase
        if phase == RtlPhase.IDLE:
            return NavOutput(MotionSetpoint(position=self._hold), limits)
        if phase == RtlPhase.CLIMB:
            return NavOutput(MotionSetpoint(position=(self._hold[0], self._hold[1], self._rtl_z)), limits)
        if phase == RtlPhase.RETURN:
            return NavOutput(MotionSetpoint(position=(home[0], home[1], self._rtl_z)), limits)
        if phase in (RtlPhase.DESCEND, RtlPhase.WAIT):
            return NavOutput(MotionSetpoint(position=(home[0], home[1], self._rtl_descend_z)), limits)
        return self._land_output(position, home, p, home)
