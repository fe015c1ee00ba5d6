"""Pure tests of the simulated PX4's rules (no sockets, simulated time as an argument)."""

from __future__ import annotations

import math

import pytest

from panodock.harness.px4 import modes as m
from panodock.harness.px4.battery import charge_state
from panodock.harness.px4.dynamics import GRAVITY, PointMassBody
from panodock.harness.px4.model import Px4Model
from panodock.harness.px4.params import PX4_PARAM_DEFS, Px4ParamSet

POS_ONLY = 3576  # position, yaw ignored
POS_YAW = 2552  # position + yaw
VEL_ONLY = 0b110111000111  # velocity only, yaw ignored
ARM = (1.0, 0, 0, 0, 0, 0, 0)
DISARM = (0.0, 0, 0, 0, 0, 0, 0)


def set_mode(main: int, sub: int = 0) -> tuple[float, ...]:
    return (1.0, float(main), float(sub), 0, 0, 0, 0)


class Flight:
    """Drives a model like a companion: optional setpoint stream at ``rate`` Hz, fixed time steps."""

    def __init__(self, model: Px4Model | None = None, t: float = 0.0) -> None:
        self.model = model or Px4Model(noise=False)
        self.t = t
        self.setpoint: tuple[float, float, float] | None = None
        self.mask = POS_ONLY
        self.velocity = (0.0, 0.0, 0.0)
        self.yaw = 0.0
        self.texts: list[str] = []
        self.last_sp_t: float | None = None

    def run(self, seconds: float, *, rate: float = 20.0, until=None) -> bool:
        end = self.t + seconds
        n = max(1, round(1.0 / (rate * 0.01)))
        k = 0
        while self.t < end - 1e-9:
            self.t = round(self.t + 0.01, 6)
            if self.setpoint is not None and k % n == 0:
                self.model.set_position_target(self.t, self.mask, self.setpoint, self.velocity, self.yaw)
                self.last_sp_t = self.t
            k += 1
            self.model.step(self.t)
            self.texts += [s.text for s in self.model.pop_statustexts()]
            if until is not None and until(self.model):
                return True
        return until is None

    def cmd(self, command: int, params: tuple[float, ...], **kw) -> int:
        result, texts = self.model.command_long(self.t, command, params, **kw)
        self.texts += [s.text for s in texts]
        return result

    def airborne_offboard(self, height: float = 3.0) -> None:
        self.run(4.5)
        self.setpoint = (0.0, 0.0, -height)
        self.run(1.5)
        assert self.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_OFFBOARD)) == m.MAV_RESULT_ACCEPTED
        assert self.cmd(m.CMD_COMPONENT_ARM_DISARM, ARM) == m.MAV_RESULT_ACCEPTED
        assert self.run(20.0, until=lambda v: v.position_ned[2] < -height + 0.05)


def test_boots_disarmed_in_hold_with_px4_heartbeat_fields() -> None:
    model = Px4Model(noise=False)
    assert not model.armed
    assert (model.main_mode, model.sub_mode) == (4, 3)
    assert model.custom_mode == (4 << 16) | (3 << 24)
    assert model.base_mode & 1 and not model.base_mode & 128
    assert model.system_status == m.MAV_STATE_STANDBY
    assert model.landed_state == m.LANDED_STATE_ON_GROUND
    assert model.position_ned == (0.0, 0.0, 0.0) and model.home_ned == (0.0, 0.0, 0.0)


def test_arming_refused_during_prearm_then_accepted() -> None:
    f = Flight()
    f.run(3.9)
    result, texts = f.model.command_long(f.t, m.CMD_COMPONENT_ARM_DISARM, ARM)
    assert result == m.MAV_RESULT_TEMPORARILY_REJECTED
    expected = [(m.SEVERITY_CRITICAL, "Preflight Fail: heading estimate not stable")]
    assert [(t.severity, t.text) for t in texts] == expected
    f.run(0.2)
    assert f.cmd(m.CMD_COMPONENT_ARM_DISARM, ARM) == m.MAV_RESULT_ACCEPTED
    assert f.model.armed and f.model.base_mode & 128
    assert f.model.system_status == m.MAV_STATE_ACTIVE


def test_auto_disarm_preflight_after_com_disarm_prflt() -> None:
    f = Flight()
    f.run(4.5)
    f.cmd(m.CMD_COMPONENT_ARM_DISARM, ARM)
    f.run(9.9)
    assert f.model.armed
    f.run(0.2)
    assert not f.model.armed
    assert "Disarmed by auto preflight disarming" in f.texts


def test_offboard_accepted_after_one_setpoint_and_while_disarmed_without_any() -> None:
    f = Flight()
    f.run(4.5)
    # PX4 accepts OFFBOARD while disarmed even with no setpoint, then refuses to arm without one
    assert f.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_OFFBOARD)) == m.MAV_RESULT_ACCEPTED
    assert f.cmd(m.CMD_COMPONENT_ARM_DISARM, ARM) == m.MAV_RESULT_TEMPORARILY_REJECTED
    assert "Arming denied: no offboard signal" in f.texts
    assert f.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_AUTO, m.SUB_AUTO_LOITER)) == m.MAV_RESULT_ACCEPTED
    f.model.set_position_target(f.t, POS_ONLY, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0)  # one setpoint
    assert f.cmd(m.CMD_COMPONENT_ARM_DISARM, ARM) == m.MAV_RESULT_ACCEPTED
    assert f.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_OFFBOARD)) == m.MAV_RESULT_ACCEPTED
    assert f.model.mode == m.OFFBOARD
    assert f.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_AUTO, m.SUB_AUTO_LOITER)) == m.MAV_RESULT_ACCEPTED
    f.run(1.1)  # armed, the setpoint is older than COM_OF_LOSS_T: refused
    assert f.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_OFFBOARD)) == m.MAV_RESULT_TEMPORARILY_REJECTED
    assert f.model.mode == m.AUTO_LOITER


def test_offboard_takeoff_reports_takeoff_then_in_air_and_respects_limits() -> None:
    f = Flight()
    f.run(4.5)
    f.setpoint = (0.0, 0.0, -3.0)
    f.run(1.5)
    f.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_OFFBOARD))
    f.cmd(m.CMD_COMPONENT_ARM_DISARM, ARM)
    states, max_up = [], 0.0
    for _ in range(1500):
        f.run(0.01)
        states.append(f.model.landed_state)
        max_up = max(max_up, -f.model.true_velocity_ned[2])
    assert states[0] == m.LANDED_STATE_ON_GROUND
    assert m.LANDED_STATE_TAKEOFF not in states  # PX4 reports TAKEOFF in AUTO.TAKEOFF only
    # "Takeoff detected" (in air) when the ramp's thrust rises, ~1 s after spool-up, before lift-off
    in_air = states.index(m.LANDED_STATE_IN_AIR)
    assert 1.5 < (in_air + 1) * 0.01 < 2.5
    assert states[-1] == m.LANDED_STATE_IN_AIR
    assert "Takeoff detected" in f.texts
    assert max_up <= 3.0 + 1e-6
    assert f.model.position_ned[2] == pytest.approx(-3.0, abs=0.05)
    # a 40 m jump: horizontal speed stays within MPC_XY_VEL_MAX, acceleration within MPC_ACC_HOR
    f.setpoint = (40.0, 0.0, -3.0)
    max_speed = max_acc = 0.0
    for _ in range(600):
        f.run(0.01)
        vx, vy, _ = f.model.true_velocity_ned
        ax, ay, _ = f.model.acceleration_ned
        max_speed, max_acc = max(max_speed, math.hypot(vx, vy)), max(max_acc, math.hypot(ax, ay))
    assert 11.0 < max_speed <= 12.0 + 1e-6
    assert max_acc <= 3.0 + 1e-6


def test_yaw_used_or_ignored_by_type_mask() -> None:
    f = Flight()
    f.airborne_offboard()
    f.yaw = 1.0
    f.run(3.0)
    assert f.model.attitude[2] == pytest.approx(0.0, abs=1e-9)  # 3576 ignores yaw
    f.mask = POS_YAW
    f.run(3.0)
    assert f.model.attitude[2] == pytest.approx(1.0, abs=0.01)


def test_velocity_setpoint_flies_that_velocity() -> None:
    f = Flight()
    f.airborne_offboard()
    f.mask, f.velocity = VEL_ONLY, (1.0, -0.5, 0.0)
    f.run(4.0)
    vx, vy, vz = f.model.velocity_ned
    assert (vx, vy, vz) == pytest.approx((1.0, -0.5, 0.0), abs=0.01)


def test_setpoint_with_nothing_to_fly_or_other_frame_is_ignored() -> None:
    model = Px4Model(noise=False)
    assert not model.set_position_target(1.0, 0xFFF, (0, 0, -1), (0, 0, 0), 0.0)
    assert not model.set_position_target(1.0, POS_ONLY, (0, 0, -1), (0, 0, 0), 0.0, frame=8)
    assert model.set_position_target(1.0, POS_ONLY, (0, 0, -1), (0, 0, 0), 0.0)


def test_disarm_in_air_refused_unless_forced_then_falls() -> None:
    f = Flight()
    f.airborne_offboard()
    assert f.cmd(m.CMD_COMPONENT_ARM_DISARM, DISARM) == m.MAV_RESULT_TEMPORARILY_REJECTED
    assert "Disarming denied: not landed" in f.texts and f.model.armed
    assert f.cmd(m.CMD_COMPONENT_ARM_DISARM, (0.0, 21196.0, 0, 0, 0, 0, 0)) == m.MAV_RESULT_ACCEPTED
    assert not f.model.armed
    f.run(0.5)
    assert f.model.true_velocity_ned[2] == pytest.approx(GRAVITY * 0.5, abs=0.15)  # free fall
    assert f.model.landed_state == m.LANDED_STATE_ON_GROUND  # as PX4: disarmed counts as landed
    f.run(1.0)
    assert f.model.true_position_ned[2] == 0.0


@pytest.mark.parametrize(
    ("action", "mode"),
    [(0, m.POSCTL), (1, m.ALTCTL), (2, m.STABILIZED), (3, m.AUTO_RTL), (4, m.AUTO_LAND), (5, m.AUTO_LOITER)],
)
def test_offboard_loss_switches_to_com_obl_rc_act_after_com_of_loss_t(action: int, mode: m.FlightMode) -> None:
    f = Flight(Px4Model({"COM_OBL_RC_ACT": action, "COM_OF_LOSS_T": 0.7}, noise=False))
    f.airborne_offboard()
    f.setpoint = None
    last = f.last_sp_t
    assert f.run(2.0, until=lambda v: v.mode != m.OFFBOARD)
    assert 0.7 - 1e-6 < f.t - last <= 0.7 + 0.011  # COM_OF_LOSS_T is a float32 (0.69999999)
    assert f.model.mode == mode
    assert "Failsafe activated" in f.texts
    f.run(2.0)
    assert f.model.mode == mode  # never goes back to OFFBOARD by itself


def test_offboard_loss_without_rc_falls_back_to_nav_rcl_act() -> None:
    f = Flight(Px4Model({"NAV_RCL_ACT": 3}, rc_present=False, noise=False))
    f.airborne_offboard()
    f.setpoint = None
    f.run(1.5)
    assert f.model.mode == m.AUTO_LAND


def test_pilot_mode_switch_takes_over_and_holds_position() -> None:
    f = Flight()
    f.airborne_offboard()
    assert f.model.pilot_set_mode(f.t, m.MAIN_POSCTL)
    f.run(3.0)
    assert f.model.mode == m.POSCTL
    assert f.model.position_ned == pytest.approx((0.0, 0.0, -3.0), abs=0.05)


def test_stick_override_follows_com_rc_override() -> None:
    f = Flight()
    f.airborne_offboard()
    assert not f.model.pilot_move_sticks(f.t)  # default 1: not in offboard
    assert f.model.mode == m.OFFBOARD
    f.model.set_param("COM_RC_OVERRIDE", 3)
    assert f.model.pilot_move_sticks(f.t) and f.model.mode == m.POSCTL
    f.run(0.1)
    assert "Pilot took over using sticks" in f.texts


def test_nav_land_descends_at_land_speed_lands_disarms_and_mode_returns_to_offboard() -> None:
    f = Flight()
    f.airborne_offboard()
    assert f.cmd(m.CMD_NAV_LAND, (0.0,) * 7) == m.MAV_RESULT_ACCEPTED
    assert f.model.mode == m.AUTO_LAND
    f.run(2.0)
    assert f.model.landed_state == m.LANDED_STATE_LANDING
    assert f.model.velocity_ned[2] == pytest.approx(0.7, abs=0.01)
    assert f.run(10.0, until=lambda v: v.landed)
    landed_at = f.t
    assert f.run(5.0, until=lambda v: not v.armed)
    assert f.t - landed_at == pytest.approx(2.0, abs=0.02)
    assert "Landing detected" in f.texts and "Disarmed by landing" in f.texts
    assert f.model.mode == m.OFFBOARD  # PX4 returns to the last mode one can arm in
    assert f.model.landed_state == m.LANDED_STATE_ON_GROUND
    assert f.model.true_position_ned == pytest.approx((0.0, 0.0, 0.0), abs=0.01)


def test_nav_takeoff_climbs_to_mis_takeoff_alt_then_holds() -> None:
    f = Flight(Px4Model({"MIS_TAKEOFF_ALT": 4.0}, noise=False))
    f.run(4.5)
    assert f.cmd(m.CMD_COMPONENT_ARM_DISARM, ARM) == m.MAV_RESULT_ACCEPTED
    assert f.cmd(m.CMD_NAV_TAKEOFF, (0, 0, 0, 0, 0, 0, math.nan)) == m.MAV_RESULT_ACCEPTED
    assert f.model.mode == m.AUTO_TAKEOFF
    f.run(4.0)  # 1 s spool-up, then the ramp lifts it off
    assert f.model.landed_state == m.LANDED_STATE_TAKEOFF
    assert -f.model.true_velocity_ned[2] <= 1.5 + 1e-6  # MPC_TKO_SPEED
    assert f.run(10.0, until=lambda v: v.mode == m.AUTO_LOITER)
    f.run(5.0)
    assert f.model.position_ned[2] == pytest.approx(-4.0, abs=0.05)
    assert f.model.landed_state == m.LANDED_STATE_IN_AIR


def test_rtl_climbs_returns_home_descends_and_lands() -> None:
    f = Flight(Px4Model({"RTL_RETURN_ALT": 10.0, "RTL_DESCEND_ALT": 5.0}, noise=False))
    f.airborne_offboard()
    f.setpoint = (20.0, 0.0, -3.0)
    f.run(10.0)
    assert f.cmd(m.CMD_NAV_RETURN_TO_LAUNCH, (0.0,) * 7) == m.MAV_RESULT_ACCEPTED
    top = 0.0
    for _ in range(80):
        f.run(1.0)
        top = min(top, f.model.position_ned[2])
        if not f.model.armed:
            break
    assert not f.model.armed
    assert top == pytest.approx(-10.0, abs=0.2)
    x, y, z = f.model.true_position_ned
    assert math.hypot(x, y) < 1.0 and z == 0.0


def test_battery_charge_states_and_low_battery_action() -> None:
    assert charge_state(0.16, 0.15, 0.07, 0.05) == m.CHARGE_STATE_OK
    assert charge_state(0.10, 0.15, 0.07, 0.05) == m.CHARGE_STATE_LOW
    assert charge_state(0.06, 0.15, 0.07, 0.05) == m.CHARGE_STATE_CRITICAL
    assert charge_state(0.04, 0.15, 0.07, 0.05) == m.CHARGE_STATE_EMERGENCY
    f = Flight(Px4Model({"COM_LOW_BAT_ACT": 3}, noise=False))
    f.airborne_offboard()
    f.model.set_battery(0.10)
    f.run(0.1)
    assert f.model.battery_charge_state == m.CHARGE_STATE_LOW and f.model.mode == m.OFFBOARD
    f.model.set_battery(0.06)
    f.run(0.1)  # PX4's failsafe delay first: Hold for COM_FAIL_ACT_T (5 s), then the action
    assert f.model.mode == m.AUTO_LOITER and f.model.system_status == m.MAV_STATE_CRITICAL
    assert "Failsafe activated: entering Hold for 5 seconds" in f.texts
    f.run(4.8)
    assert f.model.mode == m.AUTO_LOITER
    f.run(0.2)
    assert f.model.mode == m.AUTO_RTL and f.model.system_status == m.MAV_STATE_CRITICAL
    f.model.set_battery(0.5)
    f.run(0.1)
    assert f.model.battery_charge_state == m.CHARGE_STATE_CRITICAL  # only escalates while armed
    f.model.set_battery(0.04)
    f.run(5.1)
    assert f.model.mode == m.AUTO_LAND
    with pytest.raises(ValueError, match="battery fraction"):
        f.model.set_battery(1.5)


def test_a_mode_change_during_the_battery_failsafe_hold_takes_the_flight_back_until_the_next_level() -> None:
    """As on PX4 SITL: OFFBOARD asked 1 s into the critical-battery Hold is accepted and kept past
    the delay; the emergency level starts a new failsafe (Hold, then Land)."""
    f = Flight(Px4Model({"COM_LOW_BAT_ACT": 2}, noise=False))
    f.airborne_offboard()
    f.model.set_battery(0.06)
    f.run(1.0)
    assert f.model.mode == m.AUTO_LOITER
    assert f.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_OFFBOARD)) == m.MAV_RESULT_ACCEPTED
    f.run(10.0)
    assert f.model.mode == m.OFFBOARD and f.model.system_status == m.MAV_STATE_ACTIVE
    f.model.set_battery(0.04)
    f.run(0.1)
    assert f.model.mode == m.AUTO_LOITER
    f.run(5.0)
    assert f.model.mode == m.AUTO_LAND


def test_without_a_failsafe_delay_the_battery_action_is_immediate() -> None:
    f = Flight(Px4Model({"COM_LOW_BAT_ACT": 2, "COM_FAIL_ACT_T": 0.0}, noise=False))
    f.airborne_offboard()
    f.model.set_battery(0.06)
    f.run(0.1)
    assert f.model.mode == m.AUTO_LAND and "Failsafe activated" in f.texts


def test_battery_drains_more_with_thrust() -> None:
    f = Flight(Px4Model(battery_flight_time_s=100.0, noise=False))
    f.run(10.0)
    idle = 1.0 - f.model.battery_remaining
    f2 = Flight(Px4Model(battery_flight_time_s=100.0, noise=False))
    f2.airborne_offboard()
    before = f2.model.battery_remaining
    f2.run(10.0)
    hover = before - f2.model.battery_remaining
    assert hover == pytest.approx(0.1, rel=0.02)
    assert idle < hover / 10


def test_commands_refusals_and_unsupported() -> None:
    f = Flight()
    f.run(4.5)
    assert f.cmd(183, (0.0,) * 7) == m.MAV_RESULT_UNSUPPORTED  # DO_SET_SERVO
    assert f.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_AUTO, 7)) == m.MAV_RESULT_TEMPORARILY_REJECTED
    assert "Unsupported auto mode" in f.texts
    assert f.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_AUTO, m.SUB_AUTO_MISSION)) == m.MAV_RESULT_TEMPORARILY_REJECTED
    f.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_POSCTL), source_component=190)
    assert f.model.mode == m.POSCTL
    assert f.cmd(m.CMD_NAV_LAND, (0.0,) * 7) == m.MAV_RESULT_ACCEPTED
    assert f.cmd(m.CMD_COMPONENT_ARM_DISARM, ARM) == m.MAV_RESULT_TEMPORARILY_REJECTED  # not in Land
    assert f.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_POSCTL)) == m.MAV_RESULT_ACCEPTED
    assert f.cmd(m.CMD_DO_SET_MODE, (1.0, 6.0, 0, 0, 0, 0, 0)) == m.MAV_RESULT_ACCEPTED  # disarmed: as PX4
    with pytest.raises(ValueError, match="7 params"):
        f.model.command_long(f.t, 400, (1.0,))


def test_noise_is_seeded_and_drifts_like_sih() -> None:
    def hover(seed: int) -> list[float]:
        f = Flight(Px4Model(seed=seed, noise=True))
        f.airborne_offboard()
        zs = []
        for _ in range(30):
            f.run(1.0)
            zs.append(f.model.true_position_ned[2])
        return zs

    a, b, c = hover(1), hover(1), hover(2)
    assert a == b and a != c
    assert 0.1 < max(a) - min(a) < 3.0  # the true height wanders while the estimate holds 3 m
    clean = Flight()
    clean.airborne_offboard()
    assert clean.model.position_ned == clean.model.true_position_ned


def test_param_set_validation() -> None:
    params = Px4ParamSet({"COM_OF_LOSS_T": 2.5})
    assert params["COM_OF_LOSS_T"] == 2.5
    assert not params.set("COM_OBL_RC_ACT", 1.5)
    assert params.set("COM_OBL_RC_ACT", 9) and params["COM_OBL_RC_ACT"] == 9.0  # PX4 does not range-check
    assert not params.set("MPC_LAND_SPEED", math.nan)
    assert params.set("COM_OBL_RC_ACT", 4) and params["COM_OBL_RC_ACT"] == 4.0
    with pytest.raises(ValueError, match="unknown PX4 parameter"):
        params.get("NOPE")
    with pytest.raises(ValueError, match="outside"):
        Px4ParamSet({"BAT_LOW_THR": 0.9})
    assert [d.name for d in PX4_PARAM_DEFS] == sorted(d.name for d in PX4_PARAM_DEFS)
    assert all(len(d.name) <= 16 for d in PX4_PARAM_DEFS)


def test_body_never_goes_below_ground() -> None:
    body = PointMassBody((0.0, 0.0, -1.0))
    for _ in range(200):
        body.step(0.01, (1.0, 0.0, 5.0))
        assert body.position[2] <= 0.0
    assert body.on_ground and body.velocity == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="below the ground"):
        PointMassBody((0.0, 0.0, 1.0))


def _land_on(model: Px4Model, mask: int, setpoint, velocity, seconds: float = 25.0) -> Flight:
    f = Flight(model)
    f.airborne_offboard(2.0)
    f.mask, f.setpoint, f.velocity = mask, setpoint, velocity
    f.run(seconds, until=lambda v: not v.armed)
    return f


def test_land_detector_needs_a_commanded_descent_as_px4s() -> None:
    # a position-only setpoint at the ground: on the ground at idle thrust, "in air" for ever
    f = _land_on(Px4Model(noise=False), POS_ONLY, (0.0, 0.0, 0.5), (0.0, 0.0, 0.0))
    assert f.model.true_position_ned[2] == 0.0 and f.model.armed
    assert f.model.landed_state == m.LANDED_STATE_IN_AIR
    # x, y position + 0.7 m/s down (type_mask 4060): contact, then landed, then auto-disarm
    f = _land_on(Px4Model(noise=False), 4060, (0.0, 0.0, 0.0), (0.0, 0.0, 0.7))
    assert not f.model.armed and "Landing detected" in f.texts
    # the earlier, laxer rule lands on the position setpoint too
    f = _land_on(Px4Model(noise=False, land_requires_descent=False), POS_ONLY, (0.0, 0.0, 0.5), (0.0, 0.0, 0.0))
    assert not f.model.armed


def test_land_detection_after_contact_as_px4_sitl_in_both_range_cases() -> None:
    """PX4 triples the stage times while its distance to the ground is not valid (SIH on the ground,
    usually): landed 3.3-4.9 s after the true contact at 0.7 m/s on PX4 SITL, else 1.0-1.7 s."""
    def after_contact(range_valid: bool) -> float:
        f = Flight(Px4Model(noise=False, range_valid_on_ground=range_valid))
        f.airborne_offboard(2.5)
        f.mask, f.setpoint, f.velocity = 4060, (0.0, 0.0, 0.0), (0.0, 0.0, 0.7)
        contact: list[float] = []

        def landed(v: Px4Model) -> bool:
            if not contact and v.true_position_ned[2] > -0.05:
                contact.append(f.t)
            return v.landed

        assert f.run(30.0, until=landed)
        return f.t - contact[0]

    assert 3.3 <= after_contact(False) <= 4.9
    assert 1.0 <= after_contact(True) <= 1.7


def test_hold_on_the_ground_when_not_detected_landed_lifts_off() -> None:
    f = _land_on(Px4Model(noise=False), POS_ONLY, (0.0, 0.0, 0.5), (0.0, 0.0, 0.0), seconds=6.0)
    assert f.model.true_position_ned[2] == 0.0 and not f.model.landed
    assert f.cmd(m.CMD_DO_SET_MODE, set_mode(m.MAIN_AUTO, m.SUB_AUTO_LOITER)) == m.MAV_RESULT_ACCEPTED
    f.run(8.0)
    assert -1.0 <= f.model.true_position_ned[2] <= -0.2


def test_the_hold_swing_moves_a_vehicle_under_velocity_control_by_its_rate() -> None:
    # Only the swing: no estimate bias or noise. PX4 holding a position holds the estimate at the
    # setpoint plus the swing; flown by velocity, the vehicle moves with the swing's rate (PX4's
    # velocity estimate is off by it on SIH), so the truth follows the swing either way.
    from panodock.harness.px4.estimator import EstimatorNoise

    noise = EstimatorNoise(xy_bias_std=0.0, z_bias_std=0.0, position_std=0.0, velocity_std=0.0, hold_swing_std=0.25)
    f = Flight(Px4Model(seed=3, noise=noise))
    f.airborne_offboard(2.5)
    f.mask, f.velocity = VEL_ONLY, (0.0, 0.0, 0.0)
    f.run(2.0)
    start, swing0 = f.model.true_position_ned, f.model._swing.offset
    f.run(6.0)
    moved = (f.model.true_position_ned[0] - start[0], f.model.true_position_ned[1] - start[1])
    swung = (f.model._swing.offset[0] - swing0[0], f.model._swing.offset[1] - swing0[1])
    assert math.hypot(*swung) > 0.1  # the swing moved in those 6 s ...
    # ... and the vehicle with it, its velocity loop lagging a little (without the rate it stays put)
    assert math.hypot(moved[0] - swung[0], moved[1] - swung[1]) < 0.5 * math.hypot(*swung)
