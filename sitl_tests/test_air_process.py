"""``panodock air`` as its own process (the real entry point), against the simulated PX4 and pad
over UDP in real time: it lands on a clear pad, and on SIGTERM mid-flight it leaves PX4 in Hold."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from panodock.clock import RealClock
from panodock.harness.sim.closed_loop import free_udp_port
from panodock.harness.sim.pad_sim import PadSimulator
from panodock.harness.sim.pad_world import PadWorld
from panodock.harness.px4.vehicle import SimulatedPx4
from panodock.harness.sim.scenario import scenario_from_dict
from panodock.signing import write_new_key

pytestmark = pytest.mark.slow


def _start(tmp_path: Path, people: list):
    clock = RealClock()
    key_path = tmp_path / "pad.key"
    key = write_new_key(key_path)
    fcu_port, pad_port = free_udp_port(), free_udp_port()
    vehicle = SimulatedPx4(f"udpout:127.0.0.1:{fcu_port}", clock=clock, seed=0)
    world = PadWorld(scenario_from_dict({"name": "t", "people": people, "perception": {"latency_s": 0.03}}))
    pad = PadSimulator(world, url=f"udpout:127.0.0.1:{pad_port}", key=key, clock=clock)
    vehicle.start()
    pad.start()
    log = tmp_path / "events.jsonl"
    proc = subprocess.Popen([sys.executable, "-m", "air.cli", "--fcu", f"udpin:127.0.0.1:{fcu_port}",
                             "--pad", f"udpin:127.0.0.1:{pad_port}", "--key", str(key_path),
                             "--params", str(tmp_path / "air.json"), "--log", str(log)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return vehicle, pad, proc, log


def test_air_process_lands_on_a_clear_pad(tmp_path):
    vehicle, pad, proc, log = _start(tmp_path, [])
    try:
        out, err = proc.communicate(timeout=90)
    finally:
        pad.stop()
        vehicle.stop()
    assert proc.returncode == 0, err
    assert json.loads(out.strip().splitlines()[-1]) == {"outcome": "landed", "state": "LANDED"}
    model = vehicle.model
    assert not model.armed and model.landed_state == 1
    north, east, _ = model.true_position_ned
    assert (north ** 2 + east ** 2) ** 0.5 < 0.35
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert [r["to"] for r in records if r.get("event") == "transition" and r["to"] != r["from"]] == \
        ["TAKEOFF", "PRELANDING", "LANDING", "LANDED"]


def test_sigterm_mid_flight_leaves_px4_in_hold(tmp_path):
    arrives = {"id": 1, "start_on": "PRELANDING", "path": [[0, 6.0, 0.0], [3, 1.5, 0.0]]}  # after the take-off
    vehicle, pad, proc, log = _start(tmp_path, [arrives])
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (log.exists() and '"to": "HOVER"' in log.read_text()):
            time.sleep(0.2)
        assert '"to": "HOVER"' in log.read_text()
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=15)
        time.sleep(0.5)
        model = vehicle.model
        assert proc.returncode == 0
        assert model.armed and (model.main_mode, model.sub_mode) == (4, 3)  # AUTO.LOITER, not a failsafe
        assert any(json.loads(line).get("event") == "shutdown" for line in log.read_text().splitlines())
    finally:
        if proc.poll() is None:
            proc.kill()
        pad.stop()
        vehicle.stop()
