"""The real-PX4 harness pieces that need no PX4: finding the build, restoring its command links,
reading run-sih's start line, SIH's ground truth over real UDP, and the differential comparison."""

from __future__ import annotations

import os
import socket
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from panodock.harness import px4_differential as diff
from panodock.harness import px4_sitl as sitl


def _fake_build(root):
    (root / "bin").mkdir(parents=True)
    (root / "bin" / "px4").write_bytes(b"#!/bin/sh\necho px4\n")
    (root / "bin" / "px4").chmod(0o755)
    for alias in ("px4-param", "px4-commander"):
        (root / "bin" / alias).write_bytes(b"px4")
        (root / "bin" / alias).chmod(0o444)
    (root / "bin" / "px4-alias.sh").write_text("# a real script, not a lost link\n" * 4)
    (root / "run-sih").write_text("#!/bin/sh\n")
    return root


def test_missing_build_says_where_it_looked(tmp_path):
    looked = [tmp_path / "a", tmp_path / "b"]
    with pytest.raises(sitl.Px4SitlMissing) as err:
        sitl.find_px4_sitl(looked)
    assert str(tmp_path / "a") in str(err.value) and str(tmp_path / "b") in str(err.value)
    assert sitl.ENV_VAR in str(err.value)


def test_environment_variable_is_looked_at_first(tmp_path, monkeypatch):
    build = _fake_build(tmp_path / "px4")
    monkeypatch.setenv(sitl.ENV_VAR, str(build))
    assert sitl.candidate_paths()[0] == build
    assert sitl.find_px4_sitl() == build


def test_lost_command_links_are_restored_in_a_private_copy(tmp_path):
    build = _fake_build(tmp_path / "px4")
    copy = sitl.runnable_tree(build, cache=tmp_path / "cache")
    assert copy != build and copy.parent == tmp_path / "cache"
    for alias in ("px4-param", "px4-commander"):
        assert (copy / "bin" / alias).is_symlink() and os.readlink(copy / "bin" / alias) == "px4"
        assert not (build / "bin" / alias).is_symlink()  # the source is left as it is
    assert not (copy / "bin" / "px4-alias.sh").is_symlink()
    assert os.access(copy / "run-sih", os.X_OK)
    assert sitl.runnable_tree(build, cache=tmp_path / "cache") == copy  # made once
    assert sitl.runnable_tree(copy, cache=tmp_path / "other") == copy  # a runnable tree is used as it is


def test_start_line_is_parsed_and_a_short_one_refused():
    line = "pid=41 instance=2 api_port=14542 sys_id=3 workdir=/tmp/w log=/tmp/w/px4.log"
    fields = sitl.parse_start_line(line)
    assert fields["pid"] == "41" and fields["sys_id"] == "3" and fields["workdir"] == "/tmp/w"
    inst = sitl.SitlInstance(pid=41, instance=2, sys_id=3, workdir=Path("/tmp/w"), log=Path("/tmp/w/px4.log"))
    assert inst.fcu_url == "udpin:0.0.0.0:14542"
    assert inst.gcs_url == "udpout:127.0.0.1:18572"
    assert inst.truth_port == 19412
    with pytest.raises(RuntimeError, match="missing"):
        sitl.parse_start_line("pid=41 instance=2")


def test_geodetic_to_ned_is_metres_from_the_origin():
    origin = (473977432, 85455942, 489399)
    n, e, d = sitl.ned_from_geodetic(473977432 + 90, 85455942, 489399 - 2500, origin)
    assert n == pytest.approx(1.0007, abs=1e-3)  # 90e-7 degrees of latitude
    assert e == 0.0 and d == 2.5
    n, e, d = sitl.ned_from_geodetic(473977432, 85455942 + 133, 489399, origin)
    assert e == pytest.approx(1.0, abs=2e-3) and n == 0.0  # longitude shrinks by cos(47.4°)


def test_truth_feed_reads_hil_state_quaternion_over_udp():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    feed = sitl.TruthFeed(port)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    try:
        def send(lat, alt, vz):
            msg = mavlink2.MAVLink_hil_state_quaternion_message(0, [1, 0, 0, 0], 0, 0, 0, lat, 85455942, alt,
                                                                   0, 0, vz, 0, 0, 0, 0, 0)
            sender.sendto(msg.pack(mav), ("127.0.0.1", port))

        send(473977432, 489399, 0)
        first = feed.wait(5.0)
        assert first.position == (0.0, 0.0, 0.0)
        send(473977432 + 90, 489399 + 1200, -50)  # 1.2 m up, climbing at 0.5 m/s
        deadline = time.monotonic() + 5.0
        while feed.latest().position == (0.0, 0.0, 0.0) and time.monotonic() < deadline:
            time.sleep(0.01)
        latest = feed.latest()
        assert latest.position[0] == pytest.approx(1.0007, abs=1e-3)
        assert latest.position[2] == pytest.approx(-1.2)
        assert latest.velocity == (0.0, 0.0, -0.5)
    finally:
        sender.close()
        feed.close()


def _timeline(**kw) -> diff.Timeline:
    base = dict(offboard_accepted_s=0.5, first_arm_accepted_s=3.0, takeoff_detected_s=5.0, reached_climb_s=9.0,
                descent_start_s=15.0, ground_contact_s=18.0, land_detected_s=21.5, disarmed_s=23.7,
                hover_horizontal_error_p95=0.3, hover_vertical_error_max=0.2)
    return diff.Timeline(vehicle="x", **(base | kw))


def test_comparison_states_each_quantity_and_its_tolerance():
    rows = {r["quantity"]: r for r in diff.compare(_timeline(), _timeline())}
    assert set(rows) == set(diff.TOLERANCES) and all(r["ok"] for r in rows.values())
    assert rows["land_detected_after_contact_s"]["px4"] == 3.5
    assert rows["reached_climb_after_arm_s"]["tolerance"] == "±30%"


def test_comparison_fails_where_the_simulated_px4_differs():
    sim = _timeline(offboard_accepted_s=None, land_detected_s=None, disarmed_s=None, takeoff_detected_s=8.0)
    rows = {r["quantity"]: r for r in diff.compare(_timeline(), sim)}
    assert not rows["offboard_accepted"]["ok"]
    assert not rows["land_detected_after_contact_s"]["ok"]  # PX4 detected it, the simulated one never did
    assert not rows["takeoff_detected_after_arm_s"]["ok"]  # 5 s vs 2 s, tolerance 0.6 s
    assert rows["first_arm_accepted_s"]["ok"]
    table = diff.markdown_table(list(rows.values()))
    assert "| offboard_accepted | 1 | – | both | **no** |" in table


def test_instances_above_nine_are_reached_on_px4s_own_api_port():
    """PX4's start-up script sends every instance above 9's API link to 14549: the companion sends
    to PX4's own port instead (PX4 answers the last sender)."""
    def instance(i):
        return sitl.SitlInstance(pid=1, instance=i, sys_id=i + 1, workdir=Path("/tmp/x"), log=Path("/tmp/x/log"))

    assert instance(2).fcu_url == "udpin:0.0.0.0:14542"
    assert instance(11).fcu_url == "udpout:127.0.0.1:14591"
    assert instance(11).gcs_url == "udpout:127.0.0.1:18581" and instance(11).truth_port == 19421


def test_sim_cli_without_px4_says_where_it_looked_and_exits_2(tmp_path, monkeypatch, capsys):
    from panodock.harness.cli import main

    monkeypatch.setattr(sitl, "candidate_paths", lambda: [tmp_path / "nowhere"])
    assert main(["sim", "--fcu", "px4-sitl", "--scenario", "clear", "--json"]) == 2
    assert str(tmp_path / "nowhere") in capsys.readouterr().err


def test_a_px4_armed_or_in_the_air_is_never_flown_from():
    from panodock.harness.sim.real_px4 import GcsView, Px4NotAtRest, at_rest_problem
    from panodock.errors import CliError

    assert at_rest_problem(GcsView(1.0, False, 4, 3, 1)) is None
    assert "already armed" in at_rest_problem(GcsView(1.0, True, 6, 0, 1))
    assert "in the air" in at_rest_problem(GcsView(1.0, False, 4, 3, 2))
    assert "no PX4 heartbeat" in at_rest_problem(GcsView(None, False, 0, 0, 0))
    assert issubclass(Px4NotAtRest, CliError)


def test_the_scripted_client_leaves_the_process_dialect_alone():
    """mavutil.mavlink_connection(dialect=...) switches the dialect for the whole process: after the
    differential client connected, every later link would drop the pad's messages as unknown."""
    from pymavlink import mavutil

    import panodock.dialect  # noqa: F401  (the project's dialect, common.xml included)

    before = mavutil.mavlink.__name__
    client = diff._Client("udpin:127.0.0.1:0", lambda: None, diff.Timeline(vehicle="x"))
    client.conn.close()
    assert mavutil.mavlink.__name__ == before == "panodock.dialect.panodock"


def test_a_stopped_vehicle_keeps_its_flight_logs_where_asked(tmp_path):
    """``stop_instance(keep_logs_in=...)`` copies the ULogs and px4.log out before the work dir goes."""
    import subprocess

    work = tmp_path / "px4-sih.abc"
    (work / "rootfs" / "log" / "2026-12-15").mkdir(parents=True)
    (work / "rootfs" / "log" / "2026-12-15" / "07_00_00.ulg").write_bytes(b"ULog")
    (work / "px4.log").write_text("INFO  [px4] startup\n")
    proc = subprocess.Popen(["sleep", "30"], start_new_session=True)  # its own process group, as PX4's
    vehicle = sitl.SitlInstance(pid=proc.pid, instance=11, sys_id=12, workdir=work, log=work / "px4.log")
    sitl.stop_instance(vehicle, keep_logs_in=tmp_path / "kept")
    assert proc.wait(timeout=5) != 0 and not work.exists()
    assert sorted(p.name for p in (tmp_path / "kept" / "px4-sih.abc").iterdir()) == ["07_00_00.ulg", "px4.log"]
