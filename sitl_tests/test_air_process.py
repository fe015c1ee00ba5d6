"""``panodock air`` as its own process (the real entry point), against the simulated PX4 (or, with
``PANODOCK_FCU=px4-sitl``, a fresh real PX4 SITL judged from SIH's truth) and pad over UDP in real
time: it lands on a clear pad, and on SIGTERM mid-flight it leaves PX4 in Hold."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from air.parameters import AIR_PARAMS
from panodock.clock import RealClock
from panodock.harness.sim.closed_loop import free_udp_port
from panodock.harness.sim.pad_sim import PadSimulator
from panodock.harness.sim.pad_world import PadWorld
from panodock.harness.px4.vehicle import SimulatedPx4
from panodock.harness.sim.scenario import scenario_from_dict
from panodock.harness.sim.result import SIM_TOUCHDOWN_TOLERANCE_M
from panodock.params import ParamStore
from panodock.signing import write_new_key
from sitl_tests.conftest import REAL_PX4, REAL_PX4_TOUCHDOWN_TOLERANCE_M

pytestmark = pytest.mark.slow
REAL_PX4_INSTANCE = 13  # apart from the scenario pool's 11 and 12


class _RealVehicle:
    """The test's view of a fresh real PX4: SIH's truth and PX4's own report on the GCS link."""

    def __init__(self) -> None:
        from panodock.harness.sim import real_px4

        self.real = real_px4.start(REAL_PX4_INSTANCE)
        self.fcu_url = self.real.sitl.fcu_url

    def state(self):
        """(armed, (main, sub), landed_state, true north/east from the pad)."""
        view = self.real.view()
        sample = self.real.truth_feed.latest()
        return view.armed, (view.main_mode, view.sub_mode), view.landed_state, sample.position[:2]

    def stop(self) -> None:
        from panodock.harness.sim import real_px4

        real_px4.stop(self.real)


class _SimVehicle:
    def __init__(self, clock) -> None:
        port = free_udp_port()
        self.vehicle = SimulatedPx4(f"udpout:127.0.0.1:{port}", clock=clock, seed=0)
        self.fcu_url = f"udpin:127.0.0.1:{port}"
        self.vehicle.start()

    def state(self):
        model = self.vehicle.model
        return model.armed, (model.main_mode, model.sub_mode), model.landed_state, tuple(model.true_position_ned[:2])

    def stop(self) -> None:
        self.vehicle.stop()


def _start(tmp_path: Path, people: list):
    clock = RealClock()
    key_path = tmp_path / "pad.key"
    key = write_new_key(key_path)
    pad_port = free_udp_port()
    vehicle = _RealVehicle() if REAL_PX4 else _SimVehicle(clock)
    store = ParamStore(AIR_PARAMS, tmp_path / "air.json", AIR_PARAMS.defaults())
    if REAL_PX4:
        store.set("PDA_SYSID", vehicle.real.sitl.sys_id)
    store.save()
    world = PadWorld(scenario_from_dict({"name": "t", "people": people, "perception": {"latency_s": 0.03}}))
    pad = PadSimulator(world, url=f"udpout:127.0.0.1:{pad_port}", key=key, clock=clock)
    pad.start()
    log = tmp_path / "events.jsonl"
    proc = subprocess.Popen([sys.executable, "-m", "air.cli", "--fcu", vehicle.fcu_url,
                             "--pad", f"udpin:127.0.0.1:{pad_port}", "--key", str(key_path),
                             "--params", str(tmp_path / "air.json"), "--log", str(log)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return vehicle, pad, proc, log


def test_air_process_lands_on_a_clear_pad(tmp_path):
    vehicle, pad, proc, log = _start(tmp_path, [])
    try:
        out, err = proc.communicate(timeout=150 if REAL_PX4 else 90)
        time.sleep(1.0 if REAL_PX4 else 0.0)
        state = vehicle.state()
    finally:
        pad.stop()
        vehicle.stop()
    assert proc.returncode == 0, err
    assert json.loads(out.strip().splitlines()[-1]) == {"outcome": "landed", "state": "LANDED"}
    armed, _, landed_state, (north, east) = state
    assert not armed and landed_state == 1
    assert (north ** 2 + east ** 2) ** 0.5 < (REAL_PX4_TOUCHDOWN_TOLERANCE_M if REAL_PX4 else SIM_TOUCHDOWN_TOLERANCE_M)
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert [r["to"] for r in records if r.get("event") == "transition" and r["to"] != r["from"]] == \
        ["TAKEOFF", "PRELANDING", "LANDING", "LANDED"]


def test_sigterm_mid_flight_leaves_px4_in_hold(tmp_path):
    arrives = {"id": 1, "start_on": "PRELANDING", "path": [[0, 6.0, 0.0], [3, 1.5, 0.0]]}  # after the take-off
    vehicle, pad, proc, log = _start(tmp_path, [arrives])
    try:
        deadline = time.monotonic() + (120 if REAL_PX4 else 60)
        while time.monotonic() < deadline and not (log.exists() and '"to": "HOVER"' in log.read_text()):
            time.sleep(0.2)
        assert '"to": "HOVER"' in log.read_text()
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=15)
        time.sleep(1.5 if REAL_PX4 else 0.5)
        armed, mode, _, _ = vehicle.state()
        assert proc.returncode == 0
        assert armed and mode == (4, 3)  # AUTO.LOITER, not a failsafe
        assert any(json.loads(line).get("event") == "shutdown" for line in log.read_text().splitlines())
    finally:
        if proc.poll() is None:
            proc.kill()
        pad.stop()
        vehicle.stop()
