"""The final descent (pure): an offboard descent commanded by velocity, or PX4's own land mode; then
the touchdown and the disarm.

* The offboard descent holds north/east on the target by position and commands D by velocity
  alone: down at ``fast_descent_speed`` (PDA_DESC_FAST) while PX4's height estimate, less its
  reported vertical accuracy, is above the pre-landing height (PDA_PRELAND_ALT), then, once below
  it, at ``landing_speed`` (PDA_DESC_SPEED, at least 1.2 x PX4's LNDMC_Z_VEL_MAX) through the low
  part, the ground contact and after the touchdown until PX4 disarms. PX4's own land mode does the
  same (MPC_Z_VEL_MAX_DN high, MPC_LAND_SPEED low): the seconds spent between the safe height and
  the pre-landing height are seconds in which someone can walk under the vehicle, and only the
  last metre needs the slow, soft speed. PX4's land detector
  recognises a landing only under such a commanded descent (a position setpoint at or below the
  ground leaves it "in air" for ever at idle thrust), and no position setpoint below the ground is
  ever sent: a setpoint held on a PX4 link loss stops at the ramp's depth, never under the pad's
  ground level (flat ground is assumed for emergency spots). After a link loss the ramp restarts
  from where the vehicle is (it does not jump ahead by the time lost).
* A PX4 landing (LAND_HERE at the current position) streams the position it started from until PX4
  accepts the command, when asked to (a landing from an offboard hold), then nothing.
* Touchdown is PX4's landed state "on ground": from then on DISARM is asked (PX4 also disarms by
  itself after COM_DISARM_LAND), and the descent stays commanded down until disarmed.
* Ground contact before PX4's land detector says so (:meth:`Descent.in_ground_contact`): low,
  commanded down for a while (``CONTACT_AFTER_S`` on the ramp's clock), and no longer moving down
  (the ground stops it). The speed carries it: PX4's height estimate wanders by tens of
  centimetres, so height alone would commit in the air. "Low" is the height estimate under
  ``CONTACT_HEIGHT_M``, or commanded down long enough to have covered the height the ramp began at
  (the estimate's height error reaches most of a metre). Once commanded down ``OVERRUN_S`` past
  that height, an estimated sink under ``CONTACT_SPEED_OVERRUN_MPS`` is contact too: on the ground
  PX4's vertical velocity estimate drifts past 0.1 m/s for seconds while its land detector waits,
  and a stale frame then must not climb the vehicle back out. In ground contact with someone near,
  the motors are stopped at once (:meth:`Descent.stop_motors`, :mod:`air.motor_stop`).
* Committed (:meth:`Descent.committed`): in ground contact, or surely low (the height estimate plus
  PX4's vertical accuracy under ``CONTACT_HEIGHT_M``), or commanded down as far as the ground. From
  there climbing back out for someone approaching is the worse act: the climb keeps the props below
  a person's height longer than the rest of the descent does, and the motor stop acts at contact.
* Alignment: surely above ``ALIGN_FLOOR_M`` (its height less PX4's reported vertical accuracy: a
  vehicle hovering in ground effect, below the pad camera's view, only drifts), a vehicle blown
  more than ``ALIGN_PAUSE_M`` off the target
  (horizontally, in the mission's frame: the pad's, with the pad fix) stops descending and holds its
  height until it is back within ``ALIGN_RESUME_M``; then the ramp starts again from there. The
  pauses of one descent last ``ALIGN_MAX_S`` at most, and none is taken with the battery low
  (allowed then, 1,000 development runs had 12 runs with a violation against 9, the extra ones
  after PX4's critical-battery failsafe). Below the floor no pause is taken (the last half metre
  takes under a second).
* Pad-relative: the ramp's and the pauses' setpoints ask to be held relative to the pad
  (``Setpoint.pad_relative``): with a recent pad fix :class:`air.pad_frame.PadFrame` flies their
  north/east by a velocity loop closed on the pad-relative position, which PX4's own hold swings
  about by half a metre and more.
* No trim: the ramp's north/east setpoint is the target itself. PX4's hold swings about its
  setpoint (:mod:`air.hold_watch`); an integral of the horizontal error (the trim this descent
  had) chased that swing. On real PX4 SITL, flights of ``clear``, ``person_stays`` and
  ``person_leaves`` the same day: true touchdown error median 0.33 m without it (12 flights),
  0.35 m with it (9); on the simulated PX4 (24 built-in runs, GPS-grade drift) median 0.023 m
  without it against 0.061 m (README, Real PX4 in the loop).
"""

from __future__ import annotations

from air.dwell import Dwell
from air.mission_commands import CommandBook
from air.mission_config import MissionConfig
from air.mission_log import MissionLog, r3p
from air.mission_types import CommandKind, Point2, Point3, Setpoint, VehicleSnapshot
from air.pad_geometry import PadGeometry, horizontal_distance
from panodock.px4 import LANDED_STATE_ON_GROUND, MAIN_AUTO, SUB_AUTO_LAND

CONTACT_HEIGHT_M = 0.5
CONTACT_SPEED_MPS = 0.1
CONTACT_AFTER_S = 1.0
OVERRUN_S = 1.5  # commanded down this long past where the ground should have been met...
CONTACT_SPEED_OVERRUN_MPS = 0.4  # ...an estimated sink slower than this is the ground (PX4's drifts on it)
ALIGN_FLOOR_M = 0.5
ALIGN_PAUSE_M = 0.15
ALIGN_RESUME_M = 0.07
ALIGN_MAX_S = 4.0


class Descent:
    """One landing's mechanics: where to, how (offboard ramp or PX4), and the touchdown."""

    def __init__(self, config: MissionConfig, log: MissionLog, commands: CommandBook, geometry: PadGeometry) -> None:
        self._config = config
        self._log = log
        self._commands = commands
        self._geometry = geometry
        self._target: Point2 | None = None
        self._by_px4 = False
        self._px4_streams = False
        self._stream_point: Point3 | None = None
        self._ramp = Dwell(CONTACT_AFTER_S)  # the ramp's clock; also "commanded down for a while"
        self._ramp_from_d = 0.0
        self._slow_from: tuple[float, float] | None = None  # when and from what depth the ramp went slow
        self._touchdown_at: float | None = None
        self._contact = False
        self._contact_held = Dwell(0.0)  # how long the ground contact has held without a break
        self._paused_at: float | None = None  # an alignment pause's start, and its height (D)
        self._paused_d = 0.0
        self._paused_s = 0.0  # this descent's pauses so far

    @property
    def on_ground(self) -> bool:
        """Whether this descent has touched down, or was in ground contact at the last check."""
        return self._touchdown_at is not None or self._contact

    @property
    def target(self) -> Point2 | None:
        """Where the descent goes (north, east)."""
        return self._target

    @property
    def by_px4(self) -> bool:
        """Whether the landing is PX4's land mode (rather than the offboard ramp)."""
        return self._by_px4

    @property
    def happened(self) -> bool:
        """Whether this flight has descended (an offboard ramp, or a PX4 landing now)."""
        return self._ramp.running or self._by_px4

    # ---------------------------------------------------------------------------------- starting
    def start_offboard(self, target: Point2, vehicle: VehicleSnapshot) -> None:
        assert vehicle.position is not None
        self._target = target
        self._by_px4 = False
        self._ramp.start(self._log.t)
        self._ramp_from_d = vehicle.position[2]
        self._slow_from = None
        self._touchdown_at = None
        self._contact = False
        self._contact_held.stop()
        self._paused_at, self._paused_s = None, 0.0

    def start_px4(self, vehicle: VehicleSnapshot, *, stream_until_accepted: bool) -> None:
        assert vehicle.position is not None
        self._target = (vehicle.position[0], vehicle.position[1])
        self._by_px4 = True
        self._px4_streams = stream_until_accepted
        self._stream_point = vehicle.position
        self._touchdown_at = None
        self._contact = False

    def restart_ramp(self, vehicle: VehicleSnapshot) -> None:
        """The ramp goes on from where the vehicle is now (after a PX4 link loss)."""
        assert vehicle.position is not None
        if self._ramp.running:
            self._ramp.start(self._log.t)
            self._ramp_from_d = vehicle.position[2]
            if self._slow_from is not None:
                self._slow_from = (self._log.t, vehicle.position[2])

    # ----------------------------------------------------------------------------------- flying
    def mode_is_ours(self, vehicle: VehicleSnapshot) -> bool:
        """Whether a mode other than OFFBOARD during this landing is the landing's own doing."""
        if self._touchdown_at is not None:
            return True
        if self._by_px4:
            return vehicle.main_mode == MAIN_AUTO and vehicle.sub_mode == SUB_AUTO_LAND
        return False

    def touchdown(self, vehicle: VehicleSnapshot) -> bool:
        """On the ground: disarm (PX4 also auto-disarms); True once touched down."""
        if vehicle.landed_state != LANDED_STATE_ON_GROUND and self._touchdown_at is None:
            return False
        t = self._log.t
        if self._touchdown_at is None:
            self._touchdown_at = t
            self._log.note("touchdown: PX4 reports on ground; disarming", "touchdown",
                           {"position": r3p(vehicle.position), "target": r3p(self._target)})
        if self._commands.slot(CommandKind.DISARM).due(t):
            self._commands.ask(CommandKind.DISARM, "on the ground after landing", t)
        return True

    def stop_motors(self, why: str) -> None:
        """In ground contact with someone near: a forced disarm when due (:mod:`air.motor_stop`)."""
        t = self._log.t
        slot = self._commands.slot(CommandKind.MOTOR_STOP)
        if slot.due(t):
            if slot.attempts == 0:
                self._log.note(f"{why}: stopping the motors (forced disarm)", "motor_stop", {"target": r3p(self._target)})
            self._commands.ask(CommandKind.MOTOR_STOP, f"{why}: stopping the motors", t)

    def ask_land_here(self) -> bool:
        """Ask PX4's land mode when due; False when LAND_HERE has no tries left."""
        slot = self._commands.slot(CommandKind.LAND_HERE)
        if slot.exhausted:
            return False
        if slot.due(self._log.t):
            self._commands.ask(CommandKind.LAND_HERE, "landing with PX4's land mode", self._log.t)
        return True

    def in_ground_contact(self, vehicle: VehicleSnapshot) -> bool:
        """On the ground in all but name (see the module docstring)."""
        assert vehicle.position is not None
        if self._paused_at is not None:  # holding its height on purpose: not the ground stopping it
            return False
        ramp_s = self._ramp.elapsed(self._log.t)
        if not self._ramp.enough(ramp_s):
            return False
        assert ramp_s is not None
        ground_d = self._geometry.require_centre()[2]
        reach_d = self._ramp_depth()  # where the ramp's descent has got to
        low = ground_d - vehicle.position[2] < CONTACT_HEIGHT_M or reach_d >= ground_d
        overrun = reach_d >= ground_d + self._config.landing_speed * OVERRUN_S
        still = CONTACT_SPEED_OVERRUN_MPS if overrun else CONTACT_SPEED_MPS
        self._contact = low and vehicle.velocity is not None and vehicle.velocity[2] < still
        self._contact_held.hold(self._contact, self._log.t)
        return self._contact

    def committed(self, vehicle: VehicleSnapshot) -> bool:
        """Whether this descent goes down to the ground whoever approaches (see the module docstring)."""
        if self.on_ground:
            return True
        if vehicle.position is None or self._paused_at is not None or not self._ramp.running:
            return False
        ground_d = self._geometry.require_centre()[2]
        surely_low = ground_d - vehicle.position[2] + self._geometry.vertical_accuracy(vehicle) < CONTACT_HEIGHT_M
        return surely_low or self._ramp_depth() >= ground_d

    def contact_s(self) -> float:
        """Seconds the ground contact has held without a break (0 when not in contact)."""
        return self._contact_held.elapsed(self._log.t) or 0.0

    def aim(self, vehicle: VehicleSnapshot | None = None) -> Setpoint | None:
        """The descent's setpoint now (``vehicle``: for the alignment pauses)."""
        assert self._target is not None
        north, east = self._target
        if self._by_px4:
            accepted = self._commands.slot(CommandKind.LAND_HERE).accepted_at is not None
            if self._px4_streams and not accepted and self._touchdown_at is None:
                return Setpoint(self._stream_point)
            return None
        if vehicle is not None and self._aligning(vehicle):
            return Setpoint((north, east, self._paused_d), pad_relative=True)
        ground_d = self._geometry.require_centre()[2]
        if vehicle is not None and self._slow_from is None and self._in_slow_part(vehicle):
            self._slow_from = (self._log.t, self._ramp_depth())
        speed = self._config.landing_speed if self._slow_from is not None else self._config.fast_descent_speed
        depth = min(ground_d, self._ramp_depth())  # only a held setpoint uses it
        return Setpoint((north, east, depth), velocity=(0.0, 0.0, speed), down_by_velocity=True, pad_relative=True)

    def time_to_touchdown(self, vehicle: VehicleSnapshot) -> float:
        """Seconds the ramp takes from the vehicle's height to the ground: fast down to the slow part
        (if not in it yet), slow from there."""
        assert vehicle.position is not None
        height = max(0.0, self._geometry.require_centre()[2] - vehicle.position[2])
        slow_m = height if self._slow_from is not None else min(height, self._slow_height(vehicle))
        return (height - slow_m) / self._config.fast_descent_speed + slow_m / self._config.landing_speed

    def _slow_height(self, vehicle: VehicleSnapshot) -> float:
        """The estimated height at which the slow part begins: the pre-landing height plus PX4's vertical accuracy."""
        return self._config.prelanding_alt + self._geometry.vertical_accuracy(vehicle)

    def _in_slow_part(self, vehicle: VehicleSnapshot) -> bool:
        """Whether PX4's height estimate, less its vertical accuracy, is down to the pre-landing height."""
        if vehicle.position is None:
            return True
        return self._geometry.require_centre()[2] - vehicle.position[2] <= self._slow_height(vehicle)

    def _ramp_depth(self) -> float:
        """D the ramp's commanded descent has reached: fast from where it began, slow from where it went slow."""
        t = self._log.t
        if self._slow_from is not None:
            slow_t, slow_d = self._slow_from
            return slow_d + self._config.landing_speed * max(0.0, t - slow_t)
        return self._ramp_from_d + self._config.fast_descent_speed * (self._ramp.elapsed(t) or 0.0)

    def _aligning(self, vehicle: VehicleSnapshot) -> bool:
        """Whether the descent pauses to come back over its target (see the module docstring)."""
        if vehicle.position is None or self._target is None or self.on_ground:
            return False
        t = self._log.t
        off = horizontal_distance(vehicle.position, self._target)
        if self._paused_at is not None:
            spent = self._paused_s + (t - self._paused_at)
            if off > ALIGN_RESUME_M and spent < ALIGN_MAX_S and not vehicle.battery_low:
                return True
            self._paused_s, self._paused_at = spent, None
            self.restart_ramp(vehicle)
            self._log.note(f"back over the target ({off:.2f} m): descending again", "descent_aligned",
                           {"off_m": round(off, 3), "paused_s": round(spent, 2)})
            return False
        vertical = self._geometry.vertical_accuracy(vehicle)
        height = self._geometry.require_centre()[2] - vehicle.position[2]  # PX4's: off by up to ``vertical``
        if off > ALIGN_PAUSE_M and height - vertical > ALIGN_FLOOR_M and self._paused_s < ALIGN_MAX_S \
                and not vehicle.battery_low:
            self._paused_at, self._paused_d = t, vehicle.position[2]
            self._log.note(f"{off:.2f} m off the target at {height:.2f} m: holding the height to come back over it",
                           "descent_align", {"off_m": round(off, 3), "height_m": round(height, 2)})
            return True
        return False
