"""The simulated PX4's two links, its extra commands, default telemetry and the mission protocol,
over real MAVLink 2 on 127.0.0.1 UDP with plain pymavlink as the client (LockstepClock)."""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

from panodock.clock import LockstepClock
from panodock.harness.px4 import modes as m
from panodock.harness.px4.model import Px4Model
from panodock.harness.px4.vehicle import SimulatedPx4
from tests.test_px4_vehicle import Companion, free_port

LAT0, LON0 = 47.397742, 8.545594


@pytest.fixture
def clock() -> Iterator[LockstepClock]:
    clk = LockstepClock(max_time=900.0)
    clk.register()
    yield clk
    clk.unregister()


@pytest.fixture
def two(clock: LockstepClock) -> Iterator[tuple[SimulatedPx4, Companion, Companion]]:
    api_port, gcs_port, gcs_local = free_port(), free_port(), free_port()
    api = Companion(f"udpin:127.0.0.1:{api_port}", clock)
    gcs = Companion(f"udpin:127.0.0.1:{gcs_port}", clock)
    gcs.conn.mav.srcComponent = 190
    model = Px4Model(noise=False, rc_present=False, boot_time=clock.now())
    vehicle = SimulatedPx4(f"udpout:127.0.0.1:{api_port}", gcs_url=f"udpout:127.0.0.1:{gcs_port}",
                           gcs_local_port=gcs_local, clock=clock, model=model)
    vehicle.start()
    yield vehicle, api, gcs
    assert vehicle.stop()
    api.close()
    gcs.close()


def pump_both(api: Companion, gcs: Companion, seconds: float) -> None:
    end = api.clock.now() + seconds
    while api.clock.now() < end:
        gcs.pump()
        api.run(0.05)


def rate(c: Companion, kind: str, since: float, until: float) -> float:
    return len([1 for t, msg in c.messages if msg.get_type() == kind and since <= t < until]) / (until - since)


def test_two_links_with_their_own_profiles_and_intervals(two: tuple[SimulatedPx4, Companion, Companion]) -> None:
    vehicle, api, gcs = two
    pump_both(api, gcs, 5.0)
    t0, t1 = 1.0, 5.0
    assert rate(api, "ATTITUDE", t0, t1) == pytest.approx(100, rel=0.05)  # Onboard profile
    assert rate(gcs, "ATTITUDE", t0, t1) == pytest.approx(50, rel=0.05)  # Normal profile
    for kind in ("GPS_RAW_INT", "VFR_HUD", "ALTITUDE", "ATTITUDE_QUATERNION", "SYSTEM_TIME", "MISSION_CURRENT",
                 "HOME_POSITION", "ESTIMATOR_STATUS", "GPS_GLOBAL_ORIGIN", "HEARTBEAT"):
        assert api.of_type(kind), kind
    assert not api.of_type("RC_CHANNELS") and not gcs.of_type("RC_CHANNELS")  # no RC connected
    assert not gcs.last("SYS_STATUS").onboard_control_sensors_present & 0x10000
    origin = api.last("GPS_GLOBAL_ORIGIN")
    assert (origin.latitude, origin.longitude) == (int(LAT0 * 1e7), int(LON0 * 1e7))
    current = api.last("MISSION_CURRENT")
    assert (current.total, current.mission_state, current.mission_mode) == (0xFFFF, 1, 2)  # as PX4 SITL
    # SET_MESSAGE_INTERVAL on the GCS link changes that link only
    gcs.conn.mav.command_long_send(1, 1, m.CMD_SET_MESSAGE_INTERVAL, 0, 30, -1, 0, 0, 0, 0, 0)
    pump_both(api, gcs, 1.0)
    t = api.clock.now()
    pump_both(api, gcs, 2.0)
    assert rate(gcs, "ATTITUDE", t, t + 2.0) == 0.0
    assert rate(api, "ATTITUDE", t, t + 2.0) > 90
    assert [a.result for a in gcs.of_type("COMMAND_ACK") if a.command == m.CMD_SET_MESSAGE_INTERVAL] == [0]
    assert not [a for a in api.of_type("COMMAND_ACK") if a.command == m.CMD_SET_MESSAGE_INTERVAL]


def test_gcs_link_replies_to_the_last_sender_and_serves_parameters(
        two: tuple[SimulatedPx4, Companion, Companion], clock: LockstepClock) -> None:
    vehicle, api, gcs = two
    other = Companion(f"udpout:127.0.0.1:{vehicle.gcs.local_port}", clock)  # type: ignore[union-attr]
    try:
        other.conn.mav.param_request_read_send(1, 1, b"COM_OF_LOSS_T", -1)
        other.run(1.5)
        assert other.last("PARAM_VALUE").param_id == "COM_OF_LOSS_T"
        assert other.last("HEARTBEAT") is not None  # the GCS link now streams to the last sender
        from pymavlink import mavutil

        from panodock.harness.px4.telemetry_extra import MAVLinkProtocolVersionMessage

        # this pymavlink's dialects lack PROTOCOL_VERSION (300): teach the client's one
        mavutil.mavlink.mavlink_map.setdefault(300, MAVLinkProtocolVersionMessage)
        assert other.command(m.CMD_REQUEST_PROTOCOL_VERSION) == m.MAV_RESULT_ACCEPTED
        assert other.run(0.5, lambda: other.last("PROTOCOL_VERSION") is not None)
        other.conn.mav.command_long_send(1, 1, m.CMD_REQUEST_MESSAGE, 0, 300, 0, 0, 0, 0, 0, 0)
        assert other.run(0.5, lambda: len(other.of_type("PROTOCOL_VERSION")) == 2)
        assert other.last("PROTOCOL_VERSION").max_version == 200
    finally:
        other.close()


def upload(c: Companion, items: list[tuple[int, int, float, float, float]], mission_type: int = 0) -> int:
    """Upload (command, frame, lat, lon, alt) items; the MISSION_ACK result."""
    seen = len(c.messages)
    c.conn.mav.mission_count_send(1, 1, len(items), mission_type)
    sent: set[int] = set()
    for _ in range(400):
        c.run(0.02)
        new = [msg for _, msg in c.messages[seen:]]
        acks = [msg for msg in new if msg.get_type() == "MISSION_ACK"]
        if acks:
            return acks[-1].type
        for req in [msg for msg in new if msg.get_type() == "MISSION_REQUEST_INT"]:
            if req.seq not in sent:
                cmd, frame, lat, lon, alt = items[req.seq]
                c.conn.mav.mission_item_int_send(1, 1, req.seq, frame, cmd, 0, 1, 0, 0, 0, math.nan,
                                                 int(lat * 1e7), int(lon * 1e7), alt, mission_type)
                sent.add(req.seq)
    raise AssertionError("no MISSION_ACK")


def test_mission_upload_download_clear_set_current_and_fence(two: tuple[SimulatedPx4, Companion, Companion]) -> None:
    vehicle, api, gcs = two
    api.run(1.0)
    items = [(22, 6, 0, 0, 5.0), (16, 6, LAT0 + 0.0001, LON0, 5.0), (21, 6, LAT0 + 0.0001, LON0, 0.0)]
    assert upload(api, items) == 0
    seen = len(api.messages)
    api.conn.mav.mission_request_list_send(1, 1, 0)
    assert api.run(1.0, lambda: bool([x for _, x in api.messages[seen:] if x.get_type() == "MISSION_COUNT"]))
    assert api.last("MISSION_COUNT").count == 3
    api.conn.mav.mission_request_int_send(1, 1, 1, 0)
    assert api.run(1.0, lambda: api.last("MISSION_ITEM_INT") is not None)
    item = api.last("MISSION_ITEM_INT")
    assert (item.seq, item.command, item.x) == (1, 16, int((LAT0 + 0.0001) * 1e7))
    api.conn.mav.mission_ack_send(1, 1, 0, 0)
    api.conn.mav.mission_set_current_send(1, 1, 1)
    assert api.run(1.0, lambda: api.last("MISSION_CURRENT").seq == 1)
    assert upload(api, [(5001, 0, LAT0, LON0, 0.0)], mission_type=1) == 0  # a fence plan is kept too
    seen = len(api.messages)
    api.conn.mav.mission_request_list_send(1, 1, 2)  # rally: empty
    assert api.run(1.0, lambda: bool([x for _, x in api.messages[seen:] if x.get_type() == "MISSION_COUNT"]))
    assert (api.last("MISSION_COUNT").count, api.last("MISSION_COUNT").mission_type) == (0, 2)
    api.conn.mav.mission_clear_all_send(1, 1, 0)
    assert api.run(1.0, lambda: api.last("MISSION_ACK").mission_type == 0 and vehicle.model.mission.items(0) == [])
    assert vehicle.model.mission.items(1)


def test_mission_start_flies_takeoff_waypoint_land(two: tuple[SimulatedPx4, Companion, Companion]) -> None:
    vehicle, api, gcs = two
    api.run(5.0)
    assert api.command(m.CMD_MISSION_START) == m.MAV_RESULT_DENIED
    assert "Mission start denied! No valid mission" in api.texts()
    items = [(22, 6, 0, 0, 5.0), (16, 6, LAT0 + 0.00005, LON0, 5.0), (21, 6, LAT0 + 0.00005, LON0, 0.0)]
    assert upload(api, items) == 0
    assert api.command(m.CMD_MISSION_START, 0, 2) == m.MAV_RESULT_ACCEPTED
    assert api.run(2.0, lambda: api.mode() == (m.MAIN_AUTO, m.SUB_AUTO_MISSION, True))
    assert api.run(20.0, lambda: api.last("LOCAL_POSITION_NED").z < -4.0)
    assert api.run(40.0, lambda: 1 in [x.seq for x in api.of_type("MISSION_ITEM_REACHED")])
    assert api.last("LOCAL_POSITION_NED").x == pytest.approx(5.56, abs=2.5)
    assert api.run(60.0, lambda: not api.mode()[2])  # landed and disarmed
    assert api.last("LOCAL_POSITION_NED").z > -0.5


def test_mission_rtl_item_hands_over_to_return(two: tuple[SimulatedPx4, Companion, Companion]) -> None:
    vehicle, api, gcs = two
    api.run(5.0)
    assert upload(api, [(22, 6, 0, 0, 3.0), (20, 6, 0, 0, 0.0)]) == 0
    assert api.command(m.CMD_MISSION_START) == m.MAV_RESULT_ACCEPTED
    assert api.run(30.0, lambda: api.mode()[:2] == (m.MAIN_AUTO, m.SUB_AUTO_RTL))


def test_reposition_orbit_speed_home(two: tuple[SimulatedPx4, Companion, Companion]) -> None:
    vehicle, api, gcs = two
    api.run(5.0)
    assert api.command(m.CMD_DO_CHANGE_SPEED, 1, 3, -1) == m.MAV_RESULT_ACCEPTED
    assert api.command(m.CMD_DO_SET_HOME, 1) == m.MAV_RESULT_ACCEPTED
    assert api.command(m.CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    assert api.command(m.CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, math.nan) == 0
    assert api.run(20.0, lambda: api.mode()[:2] == (m.MAIN_AUTO, m.SUB_AUTO_LOITER)
                   and api.last("LOCAL_POSITION_NED").z < -2.0)
    seen = len(api.messages)
    api.conn.mav.command_int_send(1, 1, 0, m.CMD_DO_REPOSITION, 0, 0, -1, 1, 0, math.nan,
                                  int((LAT0 + 0.0001) * 1e7), int(LON0 * 1e7), 5.0)  # MAV_FRAME_GLOBAL
    assert api.run(1.0, lambda: [a.result for _, a in api.messages[seen:] if a.get_type() == "COMMAND_ACK"] == [9])
    seen = len(api.messages)
    api.conn.mav.command_int_send(1, 1, 6, m.CMD_DO_REPOSITION, 0, 0, -1, 1, 0, math.nan,
                                  int((LAT0 + 0.0001) * 1e7), int(LON0 * 1e7), 5.0)  # relative altitude
    assert api.run(1.0, lambda: [a.result for _, a in api.messages[seen:] if a.get_type() == "COMMAND_ACK"] == [0])
    assert api.run(20.0, lambda: abs(api.last("LOCAL_POSITION_NED").x - 11.1) < 1.0
                   and abs(api.last("LOCAL_POSITION_NED").z + 5.0) < 0.5)
    assert api.command(m.CMD_DO_ORBIT, 5, 2, math.nan, 0, math.nan, math.nan, math.nan) == m.MAV_RESULT_ACCEPTED
    assert api.run(1.0, lambda: api.mode()[:2] == (m.MAIN_POSCTL, m.SUB_POSCTL_ORBIT))
    xs = []
    api.run(20.0, lambda: bool(xs.append(api.last("LOCAL_POSITION_NED").y)) and False)
    assert max(xs) - min(xs) > 8.0  # circling a 5 m radius


def test_reboot_refused_armed_and_restarts_boot_state(two: tuple[SimulatedPx4, Companion, Companion]) -> None:
    vehicle, api, gcs = two
    api.run(5.0)
    assert api.command(m.CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_ACCEPTED
    assert api.command(m.CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == m.MAV_RESULT_DENIED
    assert api.command(m.CMD_COMPONENT_ARM_DISARM, 0) == m.MAV_RESULT_ACCEPTED
    api.conn.mav.param_set_send(1, 1, b"COM_OF_LOSS_T", 2.5, 9)
    api.run(0.5)
    assert api.command(m.CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == m.MAV_RESULT_ACCEPTED
    assert vehicle.reboots == 1
    assert api.command(m.CMD_COMPONENT_ARM_DISARM, 1) == m.MAV_RESULT_TEMPORARILY_REJECTED  # pre-arm again
    assert vehicle.model.params["COM_OF_LOSS_T"] == 2.5  # parameters survive a reboot
    assert api.last("SYSTEM_TIME").time_boot_ms < 2000


def test_sim_vehicle_cli_has_gcs_link_and_no_rc_by_default() -> None:
    import argparse

    from panodock.harness.cli import sim_vehicle

    parser = argparse.ArgumentParser()
    sim_vehicle.add_arguments(parser)
    args = parser.parse_args(["--gcs-url", "udpout:127.0.0.1:14550", "--gcs-local-port", "18570"])
    assert (args.gcs_url, args.gcs_local_port, args.rc) == ("udpout:127.0.0.1:14550", 18570, False)


def test_mavsdk_uploads_and_downloads_a_mission() -> None:
    """MAVSDK (native binding, v4) finds the autopilot and runs the mission protocol against it."""
    mavsdk = pytest.importorskip("mavsdk", reason="MAVSDK-Python is not installed in this environment")
    try:
        from mavsdk.plugins.mission_raw import MissionItem, MissionRaw
    except ImportError as exc:  # the gRPC-based MAVSDK-Python (< v4) has another API
        pytest.skip(f"MAVSDK without the native mission_raw plugin: {exc}")
    from panodock.clock import RealClock

    port = free_port()
    clock = RealClock()
    vehicle = SimulatedPx4(f"udpout:127.0.0.1:{port}", clock=clock,
                           model=Px4Model(noise=False, boot_time=clock.now()))
    vehicle.start()
    sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(f"udpin://0.0.0.0:{port}")
        system = sdk.first_autopilot(10.0)
        assert system is not None, "MAVSDK found no autopilot"
        mission = MissionRaw(system)
        items = [MissionItem(0, 6, 22, 1, 1, 0, 0, 0, math.nan, int(LAT0 * 1e7), int(LON0 * 1e7), 5.0, 0),
                 MissionItem(1, 6, 16, 0, 1, 0, 0, 0, math.nan, int((LAT0 + 1e-4) * 1e7), int(LON0 * 1e7), 5.0, 0)]
        mission.upload_mission(items)
        got = mission.download_mission()
        assert [(i.seq, i.command, i.x) for i in got] == [(0, 22, int(LAT0 * 1e7)), (1, 16, int((LAT0 + 1e-4) * 1e7))]
        assert len(vehicle.model.mission.items(0)) == 2
    finally:
        sdk.destroy()
        assert vehicle.stop()
