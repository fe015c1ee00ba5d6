"""The simulated PX4 over real MAVLink 2 on 127.0.0.1 UDP, driven with plain pymavlink.

Every test runs on a LockstepClock: the test thread takes part in it (it polls its socket and
sleeps only on the clock), so tens of simulated seconds take a fraction of a second.
"""

from __future__ import annotations

import os
import socket
import struct
from collections.abc import Callable, Iterator
from typing import Any

os.environ["MAVLINK20"] = "1"

import pytest  # noqa: E402
from pymavlink import mavutil  # noqa: E402

from panodock.clock import LockstepClock  # noqa: E402
from panodock.params.wire import MAV_PARAM_TYPE_INT32, MAV_PARAM_TYPE_REAL32  # noqa: E402
from panodock.harness.px4 import modes as m  # noqa: E402
from panodock.harness.px4.model import Px4Model  # noqa: E402
from panodock.harness.px4.params import PX4_PARAM_DEFS  # noqa: E402
from panodock.harness.px4.vehicle import SimulatedPx4  # noqa: E402

POS_ONLY = 3576
TICK = 0.01


def free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def int_as_wire(value: int) -> float:
    return struct.unpack("<f", struct.pack("<i", value))[0]


def wire_as_int(value: float) -> int:
    return struct.unpack("<i", struct.pack("<f", value))[0]


class Companion:
    """A companion computer: pymavlink link, 1 Hz heartbeat, optional 20 Hz setpoint stream."""

    def __init__(self, url: str, clock: LockstepClock) -> None:
        self.clock = clock
        self.conn = mavutil.mavlink_connection(url, source_system=1, source_component=191)
        self.setpoint: tuple[float, float, float] | None = None
        self.last_setpoint_at: float | None = None
        self.messages: list[tuple[float, Any]] = []
        self._next_hb = self._next_sp = clock.now()
        self.heartbeat()

    def heartbeat(self) -> None:
        self.conn.mav.heartbeat_send(18, 8, 0, 0, 4)  # MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID

    def pump(self) -> None:
        now = self.clock.now()
        while (msg := self.conn.recv_match(blocking=False)) is not None:
            self.messages.append((now, msg))
        if now >= self._next_hb:
            self.heartbeat()
            self._next_hb = now + 1.0
        if self.setpoint is not None and now >= self._next_sp:
            x, y, z = self.setpoint
            self.conn.mav.set_position_target_local_ned_send(
                int(now * 1000), 1, 1, 1, POS_ONLY, x, y, z, 0, 0, 0, 0, 0, 0, 0, 0
            )
            self.last_setpoint_at = now
            self._next_sp = now + 0.05

    def run(self, seconds: float, until: Callable[[], bool] | None = None) -> bool:
        end = self.clock.now() + seconds
        while self.clock.now() < end - 1e-9:
            assert not self.clock.stopped, "simulated time ran out"
            self.pump()
            if until is not None and until():
                return True
            self.clock.sleep(TICK)
        return until is None

    def of_type(self, kind: str, since: float = -1.0) -> list[Any]:
        return [msg for t, msg in self.messages if msg.get_type() == kind and t >= since]

    def last(self, kind: str) -> Any:
        found = self.of_type(kind)
        return found[-1] if found else None

    def command(self, command: int, *params: float, timeout: float = 3.0) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        seen = len(self.messages)
        self.conn.mav.command_long_send(1, 1, command, 0, *p)
        acks: list[Any] = []

        def acked() -> bool:
            acks[:] = [a for _, a in self.messages[seen:] if a.get_type() == "COMMAND_ACK" and a.command == command]
            return bool(acks)

        assert self.run(timeout, acked), f"no COMMAND_ACK for {command}"
        assert (acks[0].target_system, acks[0].target_component) == (1, 191)
        return acks[0].result

    def texts(self) -> list[str]:
        return [msg.text for msg in self.of_type("STATUSTEXT")]

    def mode(self) -> tuple[int, int, bool]:
        hb = self.last("HEARTBEAT")
        return ((hb.custom_mode >> 16) & 0xFF, (hb.custom_mode >> 24) & 0xFF, bool(hb.base_mode & 128))

    def close(self) -> None:
        self.conn.close()


@pytest.fixture
def clock() -> Iterator[LockstepClock]:
    clk = LockstepClock(max_time=600.0)
    clk.register()
    yield clk
    clk.unregister()


def fly(clock: LockstepClock, kind: str = "udpin", model: Px4Model | None = None) -> tuple[SimulatedPx4, Companion]:
    port = free_port()
    model = model if model is not None else Px4Model(noise=False, boot_time=clock.now())
    if kind == "udpin":  # the companion talks to the vehicle's port, the vehicle replies to it
        vehicle = SimulatedPx4(f"udpin:127.0.0.1:{port}", clock=clock, model=model)
        vehicle.start()
        return vehicle, Companion(f"udpout:127.0.0.1:{port}", clock)
    companion = Companion(f"udpin:127.0.0.1:{port}", clock)  # PX4 SITL style: the vehicle sends to 14540
    vehicle = SimulatedPx4(f"udpout:127.0.0.1:{port}", clock=clock, model=model)
    vehicle.start()
    return vehicle, companion


@pytest.fixture
def link(clock: LockstepClock) -> Iterator[tuple[SimulatedPx4, Companion]]:
    vehicle, companion = fly(clock)
    yield vehicle, companion
    assert vehicle.stop()
    companion.close()


def take_off(companion: Companion, height: float = 3.0) -> None:
    companion.run(4.2)
    companion.setpoint = (0.0, 0.0, -height)
    companion.run(1.5)
    assert companion.command(m.CMD_DO_SET_MODE, 1, m.MAIN_OFFBOARD) == m.MAV_RESULT_ACCEPTED
    assert companion.command(m.CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    def climbed() -> bool:
        lp = companion.last("LOCAL_POSITION_NED")
        return lp is not None and lp.z < -height + 0.1

    assert companion.run(20.0, climbed)


def test_heartbeat_identity_and_boot_state(link: tuple[SimulatedPx4, Companion]) -> None:
    vehicle, companion = link
    companion.run(2.05)
    hb = companion.last("HEARTBEAT")
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert (hb.type, hb.autopilot, hb.system_status) == (2, 12, m.MAV_STATE_STANDBY)
    assert hb.base_mode & 1 and not hb.base_mode & 128
    assert companion.mode() == (m.MAIN_AUTO, m.SUB_AUTO_LOITER, False)
    assert len(companion.of_type("HEARTBEAT")) in (2, 3)
    assert companion.last("EXTENDED_SYS_STATE").landed_state == m.LANDED_STATE_ON_GROUND
    assert companion.conn.mavlink20()
    assert companion.last("HEARTBEAT").get_msgbuf()[0] == 0xFD  # MAVLink 2 frames


def test_full_offboard_flight_climb_move_land_auto_disarm(link: tuple[SimulatedPx4, Companion]) -> None:
    vehicle, companion = link
    take_off(companion)
    states = [msg.landed_state for msg in companion.of_type("EXTENDED_SYS_STATE")]
    assert states[0] == m.LANDED_STATE_ON_GROUND and m.LANDED_STATE_IN_AIR in states
    assert m.LANDED_STATE_TAKEOFF not in states  # PX4: TAKEOFF in AUTO.TAKEOFF only
    assert companion.mode() == (m.MAIN_OFFBOARD, 0, True)
    companion.setpoint = (4.0, 2.0, -3.0)
    assert companion.run(10.0, lambda: abs(companion.last("LOCAL_POSITION_NED").x - 4.0) < 0.05)
    assert companion.command(m.CMD_NAV_LAND) == m.MAV_RESULT_ACCEPTED
    companion.setpoint = None  # the companion stops commanding once PX4 lands
    assert companion.run(2.0, lambda: companion.mode()[:2] == (m.MAIN_AUTO, m.SUB_AUTO_LAND))
    assert companion.run(3.0, lambda: companion.last("EXTENDED_SYS_STATE").landed_state == m.LANDED_STATE_LANDING)
    assert companion.run(15.0, lambda: not companion.mode()[2])
    lp = companion.last("LOCAL_POSITION_NED")
    assert (lp.x, lp.y, lp.z) == pytest.approx((4.0, 2.0, 0.0), abs=0.05)
    assert companion.last("EXTENDED_SYS_STATE").landed_state == m.LANDED_STATE_ON_GROUND
    texts = companion.texts()
    assert texts.index("Landing detected") < texts.index("Disarmed by landing")
    assert companion.mode() == (m.MAIN_OFFBOARD, 0, False)  # as seen in SITL after NAV_LAND


def test_refusals_offboard_without_stream_arm_in_prearm_and_unsupported(link: tuple[SimulatedPx4, Companion]) -> None:
    vehicle, companion = link
    assert companion.command(m.CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_TEMPORARILY_REJECTED
    text = companion.last("STATUSTEXT")
    assert (text.severity, text.text) == (m.SEVERITY_CRITICAL, "Preflight Fail: heading estimate not stable")
    companion.run(4.5)
    # disarmed, PX4 accepts OFFBOARD with no stream, then refuses to arm until a setpoint comes
    assert companion.command(m.CMD_DO_SET_MODE, 1, m.MAIN_OFFBOARD) == m.MAV_RESULT_ACCEPTED
    assert companion.command(m.CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_TEMPORARILY_REJECTED
    assert companion.command(m.CMD_DO_SET_MODE, 1, m.MAIN_AUTO, m.SUB_AUTO_LOITER) == m.MAV_RESULT_ACCEPTED
    companion.run(1.1)
    assert companion.mode() == (m.MAIN_AUTO, m.SUB_AUTO_LOITER, False)
    assert companion.command(183) == m.MAV_RESULT_UNSUPPORTED  # MAV_CMD_DO_SET_SERVO
    assert companion.command(m.CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED


def test_offboard_loss_failsafe_within_loss_timeout_plus_one_cycle(link: tuple[SimulatedPx4, Companion]) -> None:
    vehicle, companion = link
    assert companion.command(m.CMD_SET_MESSAGE_INTERVAL, 0, 10000) == m.MAV_RESULT_ACCEPTED  # 100 Hz heartbeat
    take_off(companion)
    companion.setpoint = None
    stopped = companion.last_setpoint_at
    assert companion.run(3.0, lambda: companion.mode()[0] != m.MAIN_OFFBOARD)
    hb_time = next(t for t, msg in companion.messages if msg.get_type() == "HEARTBEAT"
                   and t > stopped and (msg.custom_mode >> 16) & 0xFF != m.MAIN_OFFBOARD)
    assert 1.0 < hb_time - stopped <= 1.0 + 3 * TICK
    assert companion.mode() == (m.MAIN_POSCTL, 0, True)
    assert "Failsafe activated" in companion.texts()
    companion.run(2.0)
    lp = companion.last("LOCAL_POSITION_NED")
    assert lp.z == pytest.approx(-3.0, abs=0.1)  # Position mode holds


def test_params_take_effect_int32_bytewise_and_loss_action(link: tuple[SimulatedPx4, Companion]) -> None:
    vehicle, companion = link
    companion.conn.mav.param_set_send(1, 1, b"COM_OBL_RC_ACT", int_as_wire(4), MAV_PARAM_TYPE_INT32)
    companion.conn.mav.param_set_send(1, 1, b"COM_OF_LOSS_T", 0.5, MAV_PARAM_TYPE_REAL32)
    companion.run(0.1)
    values = {v.param_id: v for v in companion.of_type("PARAM_VALUE")}
    assert wire_as_int(values["COM_OBL_RC_ACT"].param_value) == 4
    assert values["COM_OF_LOSS_T"].param_value == 0.5
    take_off(companion)
    companion.setpoint = None
    stopped = companion.last_setpoint_at
    assert companion.run(2.0, lambda: "Failsafe activated" in companion.texts())
    assert 0.5 < companion.clock.now() - stopped <= 0.5 + 3 * TICK  # the new COM_OF_LOSS_T
    assert companion.run(1.1, lambda: companion.mode() == (m.MAIN_AUTO, m.SUB_AUTO_LAND, True))


def test_param_list_read_and_set(link: tuple[SimulatedPx4, Companion]) -> None:
    vehicle, companion = link
    companion.conn.mav.param_request_list_send(1, 0)  # QGC addresses MAV_COMP_ID_ALL
    companion.run(1.5)
    values = companion.of_type("PARAM_VALUE")
    assert values[-1].param_id == "_HASH_CHECK" and values[-1].param_index == 0xFFFF  # as PX4 ends a list
    values = values[:-1]
    assert len(values) == len(PX4_PARAM_DEFS) == 888
    assert {v.param_count for v in values} == {len(PX4_PARAM_DEFS)}
    assert sorted(v.param_index for v in values) == list(range(len(PX4_PARAM_DEFS)))
    by_name = {v.param_id: v for v in values}
    assert by_name["COM_OF_LOSS_T"].param_value == 1.0
    assert by_name["COM_OF_LOSS_T"].param_type == MAV_PARAM_TYPE_REAL32
    assert by_name["COM_OBL_RC_ACT"].param_type == MAV_PARAM_TYPE_INT32
    assert wire_as_int(by_name["COM_OBL_RC_ACT"].param_value) == 0
    assert wire_as_int(by_name["COM_LOW_BAT_ACT"].param_value) == 3  # SIH airframe's live default
    assert by_name["RTL_RETURN_ALT"].param_value == 30.0 and "LNDMC_TRIG_TIME" not in by_name
    assert by_name["MPC_LAND_SPEED"].param_value == pytest.approx(0.7)
    assert by_name["COM_DISARM_PRFLT"].param_value == 10.0  # a 16-character name
    start = companion.clock.now()
    companion.conn.mav.param_request_read_send(1, 1, b"MIS_TAKEOFF_ALT", -1)
    companion.conn.mav.param_request_read_send(1, 1, b"", by_name["BAT_CRIT_THR"].param_index)
    companion.conn.mav.param_request_read_send(1, 7, b"MIS_TAKEOFF_ALT", -1)  # another component: ignored
    companion.run(0.1)
    reads = companion.of_type("PARAM_VALUE", start)
    assert [(r.param_id, round(r.param_value, 3)) for r in reads] == [("MIS_TAKEOFF_ALT", 2.5), ("BAT_CRIT_THR", 0.07)]
    start = companion.clock.now()
    companion.conn.mav.param_set_send(1, 1, b"COM_OBL_RC_ACT", int_as_wire(3), MAV_PARAM_TYPE_INT32)
    companion.conn.mav.param_set_send(1, 1, b"COM_OBL_RC_ACT", 4.0, MAV_PARAM_TYPE_REAL32)  # wrong type: refused
    companion.conn.mav.param_set_send(1, 1, b"COM_DISARM_PRFLT", 5.0, MAV_PARAM_TYPE_REAL32)
    companion.conn.mav.param_set_send(1, 1, b"MPC_XY_P", int_as_wire(3), MAV_PARAM_TYPE_INT32)  # wrong type
    companion.conn.mav.param_set_send(1, 1, b"BAT_LOW_THR", 0.9, MAV_PARAM_TYPE_REAL32)  # out of range: PX4 stores
    companion.run(0.1)
    sets = [(r.param_id, r.param_value) for r in companion.of_type("PARAM_VALUE", start)]
    assert [(n, wire_as_int(v)) for n, v in sets[:2]] == [("COM_OBL_RC_ACT", 3), ("COM_OBL_RC_ACT", 3)]
    assert sets[2] == ("COM_DISARM_PRFLT", 5.0)
    assert sets[3][0] == "MPC_XY_P" and sets[3][1] == pytest.approx(0.95)
    assert sets[4][0] == "BAT_LOW_THR" and sets[4][1] == pytest.approx(0.9)
    assert vehicle.model.params["COM_DISARM_PRFLT"] == 5.0


def test_udpout_stream_intervals_and_request_message(clock: LockstepClock) -> None:
    vehicle, companion = fly(clock, "udpout")
    try:
        companion.run(3.05)  # the vehicle talks first, like PX4 SITL on 14540
        assert len(companion.of_type("HEARTBEAT")) in (3, 4)
        assert 85 <= len(companion.of_type("LOCAL_POSITION_NED")) <= 95
        assert companion.command(m.CMD_SET_MESSAGE_INTERVAL, 32, -1) == m.MAV_RESULT_ACCEPTED
        assert companion.command(m.CMD_SET_MESSAGE_INTERVAL, 245, 100000) == m.MAV_RESULT_ACCEPTED
        assert companion.command(m.CMD_SET_MESSAGE_INTERVAL, 9999, 100000) == m.MAV_RESULT_FAILED
        start = companion.clock.now() + 0.05
        companion.run(2.05)
        assert companion.of_type("LOCAL_POSITION_NED", start) == []
        assert 19 <= len(companion.of_type("EXTENDED_SYS_STATE", start)) <= 21
        start = companion.clock.now()
        assert companion.command(m.CMD_REQUEST_MESSAGE, 242) == m.MAV_RESULT_ACCEPTED
        companion.run(0.05)
        home = companion.of_type("HOME_POSITION", start)
        assert len(home) == 1 and (home[0].x, home[0].y, home[0].z) == (0.0, 0.0, 0.0)
        assert home[0].latitude == 473977420 and home[0].altitude == 488000
        assert companion.command(m.CMD_REQUEST_MESSAGE, 148) == m.MAV_RESULT_ACCEPTED
        companion.run(0.05)
        assert companion.last("AUTOPILOT_VERSION").capabilities & 0x2000  # MAVLINK2
        assert companion.command(m.CMD_REQUEST_MESSAGE, 9999) == m.MAV_RESULT_DENIED
    finally:
        vehicle.stop()
        companion.close()


def test_command_int_takeoff_relative_altitude(link: tuple[SimulatedPx4, Companion]) -> None:
    vehicle, companion = link
    companion.run(4.5)
    companion.conn.mav.command_int_send(1, 1, 0, m.CMD_COMPONENT_ARM_DISARM, 0, 0, 1, 0, 0, 0, 0, 0, 0)
    companion.conn.mav.command_int_send(1, 1, 3, m.CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 0, 0, 5.0)
    companion.run(0.1)
    assert [a.result for a in companion.of_type("COMMAND_ACK")] == [0, 0]
    assert companion.run(1.1, lambda: companion.mode()[:2] == (m.MAIN_AUTO, m.SUB_AUTO_TAKEOFF))
    assert companion.run(20.0, lambda: companion.mode()[:2] == (m.MAIN_AUTO, m.SUB_AUTO_LOITER))
    assert companion.last("LOCAL_POSITION_NED").z < -4.0  # PX4 calls it done within 0.8 m
    companion.run(5.0)
    assert companion.last("LOCAL_POSITION_NED").z == pytest.approx(-5.0, abs=0.1)


def test_malformed_bytes_are_counted_and_dropped(link: tuple[SimulatedPx4, Companion]) -> None:
    vehicle, companion = link
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    raw.sendto(b"\x00\x01garbage\xfd\x09\x00\x00\x07\x01\x01\x00\x00\x00\xff\xff", ("127.0.0.1", vehicle.local_port))
    bad = bytearray(companion.conn.mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(companion.conn.mav))
    bad[-1] ^= 0xFF  # bad CRC
    raw.sendto(bytes(bad), ("127.0.0.1", vehicle.local_port))
    raw.close()
    companion.run(0.2)
    assert vehicle.stats.malformed >= 2
    assert companion.command(m.CMD_RUN_PREARM_CHECKS) == m.MAV_RESULT_ACCEPTED  # still alive
    assert companion.of_type("COMMAND_ACK")[0].command == m.CMD_RUN_PREARM_CHECKS  # the bad ARM was dropped


def test_hooks_pilot_battery_and_link(link: tuple[SimulatedPx4, Companion]) -> None:
    vehicle, companion = link
    take_off(companion)
    assert vehicle.pilot_set_mode(m.MAIN_POSCTL)
    assert companion.run(1.5, lambda: companion.mode()[0] == m.MAIN_POSCTL)
    vehicle.set_battery(0.10)
    assert companion.run(3.0, lambda: companion.last("BATTERY_STATUS").charge_state == m.CHARGE_STATE_LOW)
    assert companion.last("BATTERY_STATUS").battery_remaining == 10
    assert companion.run(1.0, lambda: companion.last("SYS_STATUS").battery_remaining == 10)
    vehicle.set_battery(0.04)
    assert companion.run(3.0, lambda: companion.last("BATTERY_STATUS").charge_state == m.CHARGE_STATE_EMERGENCY)
    vehicle.set_link(delay_s=0.3)
    start = companion.clock.now()
    companion.conn.mav.command_long_send(1, 1, m.CMD_RUN_PREARM_CHECKS, 0, 0, 0, 0, 0, 0, 0, 0)
    assert companion.run(2.0, lambda: bool([a for a in companion.of_type("COMMAND_ACK", start) if a.command == 401]))
    assert companion.clock.now() - start >= 0.6 - 1e-6  # delayed both ways
    vehicle.set_link(drop=True)
    companion.run(0.5)
    start = companion.clock.now()
    companion.run(1.0)
    assert companion.messages[-1][0] < start
    assert vehicle.stats.dropped > 0
    vehicle.set_link()
    assert companion.run(1.0, lambda: companion.messages[-1][0] >= start)
    with pytest.raises(ValueError, match="link delay"):
        vehicle.set_link(delay_s=-1.0)


def test_bad_url_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="udpin:HOST:PORT"):
        SimulatedPx4("tcp:127.0.0.1:5760")


def test_real_time_clock_link() -> None:
    import time

    from panodock.clock import RealClock

    clock = RealClock()
    port = free_port()
    vehicle = SimulatedPx4(
        f"udpin:127.0.0.1:{port}", clock=clock, model=Px4Model(prearm_delay=0.3, boot_time=clock.now(), noise=False)
    )
    vehicle.start()
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1, source_component=191)
    try:
        conn.mav.heartbeat_send(18, 8, 0, 0, 4)
        deadline = time.monotonic() + 5.0
        hb = None
        while hb is None and time.monotonic() < deadline:
            hb = conn.recv_match(type="HEARTBEAT", blocking=False) or time.sleep(0.01)
        assert hb is not None and hb.autopilot == 12
        while vehicle.model.in_prearm(clock.now()):
            time.sleep(0.02)
        conn.mav.command_long_send(1, 1, m.CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=5.0)
        assert ack is not None and (ack.command, ack.result) == (400, m.MAV_RESULT_ACCEPTED)
    finally:
        vehicle.stop()
        conn.close()


def test_cli_prints_where_it_listens(capsys: pytest.CaptureFixture[str]) -> None:
    import argparse

    from panodock.harness.cli import sim_vehicle

    parser = argparse.ArgumentParser()
    sim_vehicle.add_arguments(parser)
    args = parser.parse_args(["--url", "udpin:127.0.0.1:0", "--duration", "0.2", "--param", "COM_OF_LOSS_T=2"])
    assert args.param == [("COM_OF_LOSS_T", 2.0)]
    assert sim_vehicle.run(args) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and "listening on 127.0.0.1:" in out[0] and "(udpin)" in out[0]
    with pytest.raises(SystemExit):
        parser.parse_args(["--param", "COM_OF_LOSS_T"])


def test_a_descent_setpoint_holds_north_east_and_commands_down_by_velocity():
    """The descent PX4's land detector recognises: x, y position and vz (type_mask 4060, yaw ignored)."""
    from air.mission_types import Setpoint
    from air.vehicle import setpoint_fields

    mask, pos, vel, _ = setpoint_fields(Setpoint((1.0, 2.0, -0.3), velocity=(0.0, 0.0, 0.5), down_by_velocity=True))
    assert mask == 4060 and pos[:2] == (1.0, 2.0) and vel[2] == 0.5


def test_sys_status_prearm_bit_and_no_rc_when_none_connected(clock: LockstepClock) -> None:
    model = Px4Model(noise=False, rc_present=False, prearm_delay=1.0, boot_time=clock.now())
    vehicle, companion = fly(clock, model=model)
    try:
        companion.run(0.6)
        early = companion.last("SYS_STATUS")
        assert early.onboard_control_sensors_present & 0x10000000
        assert not early.onboard_control_sensors_health & 0x10000000  # pre-arm not passed yet
        assert not early.onboard_control_sensors_present & 0x10000  # no RC receiver
        companion.run(1.0)
        assert companion.last("SYS_STATUS").onboard_control_sensors_health & 0x10000000
    finally:
        companion.close()
        vehicle.stop()
