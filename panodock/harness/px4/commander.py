"""PX4's commander rules: arming, modes, commands, offboard stream, auto-disarm, failsafes.

Pure decisions on plain data (time is an argument). It reads the vehicle through a
:class:`VehicleSnapshot` and starts a mode through the ``enter_mode`` callback. Rules follow
PX4's Commander.cpp and failsafe framework:

- arming is refused (TEMPORARILY_REJECTED, as PX4 answers any refused arm) during the pre-arm
  phase with "Preflight Fail: heading estimate not stable", and in modes one cannot arm in;
- OFFBOARD is accepted when a setpoint newer than COM_OF_LOSS_T exists (one setpoint is enough,
  as measured on PX4 SITL), and while disarmed even without any (arming then waits for the
  signal); losing it for more than COM_OF_LOSS_T while armed switches to the mode of
  COM_OBL_RC_ACT with "Failsafe activated" (the user's mode changes: no way back by itself);
- auto-disarm COM_DISARM_PRFLT after arming without take-off, COM_DISARM_LAND after landing;
  after a disarm the mode goes back to the last mode one can arm in (OFFBOARD after NAV_LAND);
- battery warnings escalate while armed; COM_LOW_BAT_ACT picks Return/Land at critical/emergency,
  after COM_FAIL_ACT_T seconds in Hold (PX4's failsafe delay: "Failsafe activated: entering Hold
  for 5 seconds"); a user mode change (any DO_SET_MODE, the companion's too) during the Hold or
  after the action ends that level's failsafe for good, and the next level starts a new one. As
  measured on PX4 SITL: critical in OFFBOARD, Hold 5.1 s, then Land; with OFFBOARD asked again 1 s
  into the Hold, accepted and kept; the same at the emergency level.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from panodock.harness.px4 import modes as m
from panodock.harness.px4.dynamics import Vec3
from panodock.harness.px4.modes import FlightMode, StatusText
from panodock.harness.px4.params import Px4ParamSet

REFUSED = m.MAV_RESULT_TEMPORARILY_REJECTED  # what PX4 answers a refused arm/disarm/mode change
QGC_COMPONENT = 190  # PX4 explains a refused mode change only to MAV_COMP_ID_MISSIONPLANNER

_OFFBOARD_LOSS_MODES = {0: m.POSCTL, 1: m.ALTCTL, 2: m.STABILIZED, 3: m.AUTO_RTL, 4: m.AUTO_LAND, 5: m.AUTO_LOITER}
_RC_LOSS_MODES = {1: m.AUTO_LOITER, 2: m.AUTO_RTL, 3: m.AUTO_LAND}
_CRITICAL_BATTERY_MODES = {1: m.AUTO_RTL, 2: m.AUTO_LAND, 3: m.AUTO_RTL}
_EMERGENCY_BATTERY_MODES = {1: m.AUTO_RTL, 2: m.AUTO_LAND, 3: m.AUTO_LAND}

EnterMode = Callable[[FlightMode, "Vec3 | None", "float | None"], None]


@dataclass(frozen=True)
class VehicleSnapshot:
    """What the commander knows of the vehicle: land detector, position estimate, battery."""

    landed: bool
    maybe_landed: bool
    position: Vec3
    battery_state: int


def _text(severity: int, text: str) -> StatusText:
    return StatusText(severity, text)


class Px4Commander:
    """Arming state, flight mode and failsafes of one simulated PX4."""

    def __init__(
        self,
        params: Px4ParamSet,
        *,
        enter_mode: EnterMode,
        boot_time: float,
        prearm_delay: float,
        rc_present: bool,
        home_alt_amsl: float,
    ) -> None:
        self.params = params
        self.rc_present = rc_present
        self.home_alt_amsl = home_alt_amsl
        self._enter_mode = enter_mode
        self._prearm_until = boot_time + prearm_delay
        self.armed = False
        self.mode = m.AUTO_LOITER
        self.failsafe = False
        self.home: Vec3 = (0.0, 0.0, 0.0)
        self.warning = m.CHARGE_STATE_OK
        self._mode_after_disarm = m.AUTO_LOITER
        self._armed_at = 0.0
        self.armed_at: float | None = None  # last arming and take-off (FLIGHT_INFORMATION)
        self.takeoff_at: float | None = None
        self.mission_valid: Callable[[], bool] = lambda: False
        self._taken_off = False
        self._landed_since: float | None = None
        self._warning_at_arming = m.CHARGE_STATE_OK
        self._sp_last: float | None = None
        self._texts: list[StatusText] = []
        self._failsafe_due: tuple[FlightMode, float] | None = None  # the action after the failsafe Hold

    # ------------------------------------------------------------------ queries
    def in_prearm(self, now: float) -> bool:
        return now < self._prearm_until

    def pop_texts(self) -> list[StatusText]:
        texts, self._texts = self._texts, []
        return texts

    def note_setpoint(self, now: float) -> None:
        """A valid offboard setpoint arrived at ``now``."""
        self._sp_last = now

    def offboard_stream_ok(self, now: float) -> bool:
        """May OFFBOARD be entered now? A setpoint within COM_OF_LOSS_T, or disarmed (as PX4)."""
        return self.offboard_signal(now) or not self.armed

    def offboard_signal(self, now: float) -> bool:
        """PX4's offboard signal: a setpoint within the last COM_OF_LOSS_T."""
        return self._sp_last is not None and now - self._sp_last <= self.params["COM_OF_LOSS_T"]

    # ------------------------------------------------------------------ pilot
    def pilot_set_mode(self, now: float, mode: FlightMode) -> bool:
        if not self._mode_can_run(now, mode):
            self._texts.append(_text(m.SEVERITY_CRITICAL, f"Switching to {mode.name} is currently not available"))
            return False
        self._change_mode(mode)
        return True

    def pilot_move_sticks(self, now: float) -> bool:
        override = int(self.params["COM_RC_OVERRIDE"])
        allowed = (self.mode.main == m.MAIN_AUTO and override & 1) or (self.mode == m.OFFBOARD and override & 2)
        if not (self.rc_present and self.armed and allowed):
            return False
        self._change_mode(m.POSCTL)
        self._texts.append(_text(m.SEVERITY_INFO, "Pilot took over using sticks"))
        return True

    # ------------------------------------------------------------------ commands
    def command_long(
        self, now: float, command: int, p: Sequence[float], vehicle: VehicleSnapshot, source_component: int
    ) -> tuple[int, list[StatusText]]:
        texts: list[StatusText] = []
        if command == m.CMD_COMPONENT_ARM_DISARM:
            result = self._cmd_arm_disarm(now, p, vehicle, texts)
        elif command == m.CMD_DO_SET_MODE:
            result = self._cmd_set_mode(now, p, vehicle, texts, source_component)
        elif command == m.CMD_NAV_TAKEOFF:
            result = self._cmd_takeoff(p[6], vehicle, texts)
        elif command == m.CMD_NAV_LAND:
            result = self._cmd_mode(now, m.AUTO_LAND, "Landing at current position", texts, source_component)
        elif command == m.CMD_NAV_RETURN_TO_LAUNCH:
            result = self._cmd_mode(now, m.AUTO_RTL, "Returning to launch", texts, source_component)
        elif command == m.CMD_RUN_PREARM_CHECKS:
            result = m.MAV_RESULT_ACCEPTED
        else:
            result = m.MAV_RESULT_UNSUPPORTED
        return result, texts

    def _cmd_arm_disarm(self, now: float, p: Sequence[float], vehicle: VehicleSnapshot, texts: list[StatusText]) -> int:
        action = round(p[0]) if math.isfinite(p[0]) else -1
        if action == 1:
            if self.armed:
                return m.MAV_RESULT_ACCEPTED
            reason = self._arming_blocker(now, vehicle)
            if reason is not None:
                texts.append(_text(m.SEVERITY_CRITICAL, reason))
                return REFUSED
            self._arm(now, vehicle)
            texts.append(_text(m.SEVERITY_INFO, "Armed by external command"))
            return m.MAV_RESULT_ACCEPTED
        if action == 0:
            forced = math.isfinite(p[1]) and round(p[1]) == m.FORCE_MAGIC
            if not self.armed:
                return m.MAV_RESULT_ACCEPTED
            if not forced and not (vehicle.landed or vehicle.maybe_landed):
                texts.append(_text(m.SEVERITY_CRITICAL, "Disarming denied: not landed"))
                return REFUSED
            self.disarm("external command", texts)
            return m.MAV_RESULT_ACCEPTED
        texts.append(_text(m.SEVERITY_ERROR, f"Unsupported ARM_DISARM param: {p[0]:.3f}"))
        return m.MAV_RESULT_UNSUPPORTED

    def _arming_blocker(self, now: float, vehicle: VehicleSnapshot) -> str | None:
        """Why arming is refused now (PX4's pre-arm and mode checks), or None."""
        if self.in_prearm(now):
            return "Preflight Fail: heading estimate not stable"
        if not vehicle.landed:
            return "Arming denied: not landed"
        if vehicle.battery_state >= m.CHARGE_STATE_CRITICAL:
            return "Preflight Fail: low battery"
        if self.mode in m.ARMING_PREVENTED_MODES:
            return f"Arming denied: {self.mode.name} mode not suitable for takeoff"
        if self.mode == m.OFFBOARD and not self.offboard_signal(now):
            return "Arming denied: no offboard signal"
        if self.mode in m.MANUAL_CONTROL_MODES and not self.rc_present:
            return "Arming denied: no manual control input"
        if self.mode == m.AUTO_MISSION and not self.mission_valid():
            return "Arming denied: no valid mission"
        return None

    def _arm(self, now: float, vehicle: VehicleSnapshot) -> None:
        self.armed = True
        self.failsafe = False
        self.home = vehicle.position
        self._armed_at = self.armed_at = now
        self.takeoff_at = None
        self._taken_off = False
        self._landed_since = None
        self._warning_at_arming = self.warning

    def disarm(self, reason: str, texts: list[StatusText] | None = None) -> None:
        self.armed = False
        self.failsafe = False
        self._failsafe_due = None
        self._taken_off = False
        self._landed_since = None
        (self._texts if texts is None else texts).append(_text(m.SEVERITY_INFO, f"Disarmed by {reason}"))
        if self.mode != self._mode_after_disarm:
            self._set_mode(self._mode_after_disarm)

    def _cmd_set_mode(
        self, now: float, p: Sequence[float], vehicle: VehicleSnapshot, texts: list[StatusText], source: int
    ) -> int:
        base = int(p[0]) if math.isfinite(p[0]) else 0
        mode: FlightMode | None
        if base & m.MODE_FLAG_CUSTOM_MODE_ENABLED:
            main = int(p[1]) if math.isfinite(p[1]) else 0
            sub = int(p[2]) if math.isfinite(p[2]) else 0
            mode = m.mode_from_command(main, sub)
            if main == m.MAIN_AUTO and mode is None:
                texts.append(_text(m.SEVERITY_CRITICAL, "Unsupported auto mode"))
                return REFUSED
        elif base & m.MODE_FLAG_AUTO_ENABLED:
            mode = m.AUTO_MISSION
        elif base & m.MODE_FLAG_MANUAL_INPUT_ENABLED:
            if base & m.MODE_FLAG_GUIDED_ENABLED:
                mode = m.POSCTL
            else:
                mode = m.STABILIZED if base & m.MODE_FLAG_STABILIZE_ENABLED else m.MANUAL
        else:
            mode = None
        if mode is None:  # PX4 acknowledges a request for no known mode and changes nothing
            return m.MAV_RESULT_ACCEPTED
        if mode == m.AUTO_TAKEOFF:
            return self._cmd_takeoff(math.nan, vehicle, texts)
        return self._cmd_mode(now, mode, None, texts, source)

    def _cmd_mode(self, now: float, mode: FlightMode, info: str | None, texts: list[StatusText], source: int) -> int:
        if not self._mode_can_run(now, mode):
            if source == QGC_COMPONENT:
                texts.append(_text(m.SEVERITY_CRITICAL, f"Switching to {mode.name} is currently not available"))
            return REFUSED
        self._change_mode(mode)
        if info is not None:
            texts.append(_text(m.SEVERITY_INFO, info))
        return m.MAV_RESULT_ACCEPTED

    def _cmd_takeoff(self, altitude_amsl: float, vehicle: VehicleSnapshot, texts: list[StatusText]) -> int:
        """AUTO.TAKEOFF to ``altitude_amsl``, at least MIS_TAKEOFF_ALT above the current altitude."""
        takeoff_alt = self.params["MIS_TAKEOFF_ALT"]
        min_amsl = self.home_alt_amsl - vehicle.position[2] + takeoff_alt
        minimum_text = f"Using minimum takeoff altitude: {takeoff_alt:.2f} m"
        if not math.isfinite(altitude_amsl):
            target = min_amsl
            texts.append(_text(m.SEVERITY_INFO, minimum_text))
        else:
            if altitude_amsl < min_amsl - 0.1:
                texts.append(_text(m.SEVERITY_CRITICAL, minimum_text))
            target = max(altitude_amsl, min_amsl)
        self.failsafe = False
        self._set_mode(m.AUTO_TAKEOFF, takeoff_z=self.home_alt_amsl - target)
        return m.MAV_RESULT_ACCEPTED

    def _mode_can_run(self, now: float, mode: FlightMode) -> bool:
        if mode == m.OFFBOARD:
            return self.offboard_stream_ok(now)
        if mode in m.MANUAL_CONTROL_MODES:
            return self.rc_present
        return mode != m.AUTO_MISSION or self.mission_valid()

    def request_mode(self, now: float, mode: FlightMode, texts: list[StatusText], source: int) -> int:
        """A mode change asked for by a command (MAV_RESULT; refusals explained as PX4 does)."""
        return self._cmd_mode(now, mode, None, texts, source)

    def arm_for_mission(self, now: float, vehicle: VehicleSnapshot, texts: list[StatusText]) -> bool:
        """MISSION_START arms the vehicle (True when armed)."""
        if self.armed:
            return True
        reason = self._arming_blocker(now, vehicle)
        if reason is not None:
            texts.append(_text(m.SEVERITY_CRITICAL, reason))
            return False
        self._arm(now, vehicle)
        texts.append(_text(m.SEVERITY_INFO, "Armed by external command"))
        return True

    def _change_mode(self, mode: FlightMode) -> None:
        """A user (command or pilot) mode change: it also ends an active failsafe (PX4's user takeover)."""
        self.failsafe = False
        self._failsafe_due = None
        if mode != self.mode:
            self._set_mode(mode)

    def _set_mode(self, mode: FlightMode, *, hold_point: Vec3 | None = None, takeoff_z: float | None = None) -> None:
        self.mode = mode
        if mode not in m.ARMING_PREVENTED_MODES:
            self._mode_after_disarm = mode
        self._enter_mode(mode, hold_point, takeoff_z)

    def takeoff_finished(self, hold_point: Vec3) -> None:
        """AUTO.TAKEOFF reached its altitude: PX4 switches to Hold there."""
        self._set_mode(m.AUTO_LOITER, hold_point=hold_point)

    # ------------------------------------------------------------------ periodic checks
    def update(self, t: float, vehicle: VehicleSnapshot, was_landed: bool) -> None:
        """Land detector events, home, auto-disarm, offboard loss and battery, at time ``t``."""
        if not self.armed:
            if vehicle.landed:
                self.home = vehicle.position  # PX4 keeps home current while disarmed on the ground
            self.warning = vehicle.battery_state
            return
        if was_landed and not vehicle.landed:
            self._texts.append(_text(m.SEVERITY_INFO, "Takeoff detected"))
            self._taken_off = True
            self.takeoff_at = t
            self.home = vehicle.position
        elif not was_landed and vehicle.landed:
            self._texts.append(_text(m.SEVERITY_INFO, "Landing detected"))
        if vehicle.landed:
            self._landed_since = t if self._landed_since is None else self._landed_since
        else:
            self._landed_since = None
        self._check_auto_disarm(t)
        if self.armed:
            self._check_offboard_loss(t)
            self._check_battery(t, vehicle.battery_state)
            self._check_failsafe_delay(t)

    def _check_auto_disarm(self, t: float) -> None:
        p = self.params
        if p["COM_DISARM_LAND"] > 0.0 and self._taken_off:
            if self._landed_since is not None and t - self._landed_since >= p["COM_DISARM_LAND"]:
                self.disarm("landing")
        elif p["COM_DISARM_PRFLT"] > 0.0 and not self._taken_off:
            if t - self._armed_at >= p["COM_DISARM_PRFLT"]:
                self.disarm("auto preflight disarming")

    def _check_offboard_loss(self, t: float) -> None:
        if self.mode != m.OFFBOARD or self.offboard_signal(t):
            return
        mode = _OFFBOARD_LOSS_MODES.get(int(self.params["COM_OBL_RC_ACT"]), m.POSCTL)
        if mode in m.MANUAL_CONTROL_MODES and not self.rc_present:
            mode = _RC_LOSS_MODES.get(int(self.params["NAV_RCL_ACT"]), m.AUTO_LOITER)
        self._texts.append(_text(m.SEVERITY_CRITICAL, "Failsafe activated"))
        self._set_mode(mode)

    def _check_battery(self, t: float, state: int) -> None:
        if state <= self.warning:
            return
        self.warning = state
        act = int(self.params["COM_LOW_BAT_ACT"]) if state > self._warning_at_arming else 0
        if state == m.CHARGE_STATE_LOW:
            self._texts.append(_text(m.SEVERITY_WARNING, "Low battery level, return advised"))
            return
        if state == m.CHARGE_STATE_CRITICAL:
            target = _CRITICAL_BATTERY_MODES.get(act)
            warning = _text(m.SEVERITY_CRITICAL, "Critical battery level, land now")
        else:
            target = _EMERGENCY_BATTERY_MODES.get(act)
            warning = _text(m.SEVERITY_EMERGENCY, "Emergency battery level, land immediately")
        if target is None:
            self._texts.append(warning)
        elif self.mode not in m.LANDING_MODES and self.mode != target:
            self.failsafe = True
            delay = float(self.params["COM_FAIL_ACT_T"])
            if delay > 0.1:  # PX4 holds first; the user may take over meanwhile
                self._texts.append(_text(m.SEVERITY_CRITICAL, f"Failsafe activated: entering Hold for {delay:.0f} seconds"))
                self._failsafe_due = (target, t + delay)
                if self.mode != m.AUTO_LOITER:
                    self._set_mode(m.AUTO_LOITER)
            else:
                self._texts.append(_text(m.SEVERITY_CRITICAL, "Failsafe activated"))
                self._set_mode(target)

    def _check_failsafe_delay(self, t: float) -> None:
        if self._failsafe_due is not None and t >= self._failsafe_due[1]:
            target, _ = self._failsafe_due
            self._failsafe_due = None
            self._set_mode(target)
