"""Real parameter clients from PyPI against the units' parameter servers: MAVSDK-Python and MAVProxy.

Each session lists, sets, mis-types and sets out of range a PDA_* (air unit, companion compid 191)
and a PDG_* parameter (the pad, served on its GCS link as compid 100 of the vehicle's system, as
``panodock ground --gcs`` does), and checks what the client shows and what the unit stored.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import pytest

from air.parameters import AIR_COMPONENT_ID, AIR_PARAMS
from ground.parameters import GROUND_COMPONENT_ID, GROUND_PARAMS
from panodock.dialect import mavlink
from panodock.link import MavLink
from panodock.params import ParamStore
from panodock.params.server import ParamServer

UNITS = {"air": (AIR_PARAMS, AIR_COMPONENT_ID, "PDA_R_SCAN", "PDA_OFFB_RETRY", "PDA_ALPHA"),
         "ground": (GROUND_PARAMS, GROUND_COMPONENT_ID, "PDG_RANGE", "PDG_INPUT_SIZE", "PDG_CONF_THR")}


def _serve(unit: str, url: str):
    table, compid, *_ = UNITS[unit]
    store = ParamStore(table)
    refusals: list[str] = []
    link = MavLink(url, source_system=1, source_component=compid)
    server = ParamServer(link, store)
    server.protocol.on_refused = lambda _name, why: refusals.append(why)
    return store, link, server.start(), refusals


@pytest.mark.parametrize("unit", sorted(UNITS))
def test_mavsdk_lists_sets_and_sees_refusals(unit, udp_port):
    mavsdk = pytest.importorskip("mavsdk")
    from mavsdk.plugins.param.param import Param, ParamError, ParamResult, ProtocolVersion

    table, compid, float_name, int_name, other_float = UNITS[unit]
    sdk = mavsdk.Mavsdk(mavsdk.Configuration.create_with_component_type(mavsdk.ComponentType.GROUND_STATION))
    assert sdk.add_any_connection(f"udpin://127.0.0.1:{udp_port}") == mavsdk.ConnectionResult.SUCCESS
    store, link, server, refusals = _serve(unit, f"udpout:127.0.0.1:{udp_port}")
    try:
        deadline = time.monotonic() + 10
        while not sdk.get_systems() and time.monotonic() < deadline:
            time.sleep(0.05)
        system = sdk.get_systems()[0]
        assert system.get_system_id() == 1
        param = Param(system)
        try:  # this wrapper version reports UNKNOWN although the component is selected
            param.select_component(compid, ProtocolVersion.V1)
        except ParamError:
            pass
        listed = param.get_all_params()
        ints = {p.name: p.value for p in listed.int_params}
        floats = {p.name: p.value for p in listed.float_params}
        assert set(ints) | set(floats) == {s.name for s in table}
        assert ints[int_name] == table[int_name].default  # bytewise int32 read right
        assert floats[float_name] == pytest.approx(table[float_name].default)

        new_float = table[float_name].default - 0.5
        assert param.set_param_float(float_name, new_float) == ParamResult.SUCCESS
        assert store.get(float_name) == pytest.approx(new_float)
        assert param.set_param_int(int_name, int(table[int_name].min) + 32) == ParamResult.SUCCESS
        assert store.get(int_name) == int(table[int_name].min) + 32

        with pytest.raises(ParamError) as wrong_type:  # an int set on a float parameter
            param.set_param_int(other_float, 3)
        assert wrong_type.value.result == ParamResult.WRONG_TYPE
        assert store.get(other_float) == table[other_float].default

        with pytest.raises(ParamError) as out_of_range:
            param.set_param_float(float_name, table[float_name].max + 100)
        assert out_of_range.value.result == ParamResult.VALUE_OUT_OF_RANGE  # from PARAM_ERROR, at once
        assert store.get(float_name) == pytest.approx(new_float)
        assert any(float_name in why for why in refusals)
        if unit == "air":  # a rule between parameters, refused by the same check as preflight
            with pytest.raises(ParamError) as conflict:
                param.set_param_float("PDA_R_SEARCH", new_float + 1)
            assert conflict.value.result == ParamResult.VALUE_OUT_OF_RANGE
            assert store.get("PDA_R_SEARCH") == 1.0
    finally:
        server.stop()
        link.close()
        sdk.destroy()


class _MavProxy:
    """MAVProxy as a user runs it, typing commands; waits on what it prints (no fixed sleeps)."""

    def __init__(self, udp_port: int, compid: int) -> None:
        env = {k: v for k, v in os.environ.items() if k != "MAVLINK_DIALECT"}  # MAVProxy uses its own
        state = f"/tmp/panodock-mavproxy-{os.getpid()}-{udp_port}"
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "MAVProxy.mavproxy", f"--master=udpout:127.0.0.1:{udp_port}",
             "--target-system=1", f"--target-component={compid}", "--nowait", "--default-modules=param",
             f"--state-basedir={state}"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, cwd="/tmp")
        self.lines: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line)

    @property
    def out(self) -> str:
        return "".join(self.lines)

    def type(self, command: str) -> None:
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def wait_for(self, condition, timeout_s: float = 30.0) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if condition():
                return True
            time.sleep(0.05)
        return condition()

    def close(self) -> str:
        try:
            self.proc.stdin.close()
            self.proc.wait(timeout=20)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        return self.out


@pytest.mark.parametrize("unit", sorted(UNITS))
def test_mavproxy_lists_sets_and_shows_the_refusal_reason(unit, udp_port):
    pytest.importorskip("MAVProxy")
    table, compid, float_name, int_name, _ = UNITS[unit]
    store, link, server, refusals = _serve(unit, f"udpin:127.0.0.1:{udp_port}")
    stop = threading.Event()

    def autopilot_heartbeat() -> None:  # PX4 on the same system, as a GCS sees it through PX4's link
        px4 = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        while not stop.is_set():
            msg = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 0, 0, 3, 3)
            try:
                link._conn.write(msg.pack(px4))
            except OSError:
                pass
            stop.wait(0.5)

    threading.Thread(target=autopilot_heartbeat, daemon=True).start()
    new_float = table[float_name].default - 0.5
    too_big = table[float_name].max + 100
    client = _MavProxy(udp_port, compid)
    try:
        assert client.wait_for(lambda: f"Received {len(table)} parameters" in client.out), client.out
        client.type(f"param set {float_name} {new_float:g}")
        assert client.wait_for(lambda: store.get(float_name) == pytest.approx(new_float)), client.out
        client.type(f"param set {float_name} {too_big:g}")
        assert client.wait_for(lambda: f"Failed to set {float_name} to {too_big:g}" in client.out), client.out
        client.type(f"param set {int_name} 320")
        assert client.wait_for(lambda: f"{int_name}: is INT32, not REAL32" in client.out), client.out
        client.type(f"param show {float_name}")
        assert client.wait_for(lambda: any(l.startswith(f"MAV> {float_name}") or l.startswith(float_name)
                                           for l in client.lines)), client.out
    finally:
        stop.set()
        out = client.close()
        server.stop()
        link.close()
    assert f"Failed to set {float_name} to {new_float:g}" not in out  # the accepted set is not called failed
    # out of range: the old value comes back at once and the reason as a whole STATUSTEXT
    assert f"{float_name}: {too_big:g} not in {table[float_name].range_text()}" in out
    assert store.get(float_name) == pytest.approx(new_float)
    # MAVProxy 1.8 decodes PX4's bytewise int32 only for compid 1 (or 240) and sends its set as REAL32:
    # the unit refuses the wrong type (PX4's rule) and MAVProxy prints the reason; nothing is stored.
    assert store.get(int_name) == table[int_name].default
    assert {why.split(":")[0] for why in refusals} == {float_name, int_name}  # MAVProxy retries a refused set
