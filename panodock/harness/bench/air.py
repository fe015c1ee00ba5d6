"""``panodock bench air``: the air unit as a separate process, measured while its optimizer runs.

The air unit (``python -m air.cli``) flies the simulated PX4 in real time; a simulated pad shows it
eight people packed around the pad so that no landing spot is feasible and the unit re-solves the
landing problem every second while it hovers. Measured: resident memory (peak VmHWM of the air
process), start-up time (process spawn to its links running and heartbeating), and the setpoint
period jitter over 30 s of that hover (|period - 1/rate|, p50/p99). The process runs as deployed
(``PYTHONOPTIMIZE=2`` and ``--rt-priority 20``, as in deploy/panodock-air.service, where granted);
a second, short flight with plain Python gives ``rss_mb_plain_python``. The baseline sleep loop runs
at normal priority.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MEASURE_S = 30.0
PLAIN_MEASURE_S = 5.0  # the plain-Python run measures memory only
# deploy/panodock-air.service runs the unit with PYTHONOPTIMIZE=2 (no docstrings: ~6 MB less)
DEPLOYED_PYTHONOPTIMIZE = 2
DEPLOYED_RT_PRIORITY = 20  # --rt-priority in the same unit (SCHED_FIFO for the setpoint thread)
# A plain 20 Hz sleep loop in its own process, run over the same window: the floor that this
# machine's scheduler sets for any periodic task (shared cores add tens of ms here).
_BASELINE = """
import sys, time
end = time.monotonic() + float(sys.argv[1]); nxt = time.monotonic(); out = []
while nxt < end:
    nxt += 0.05; time.sleep(max(0.0, nxt - time.monotonic())); out.append(time.monotonic())
open(sys.argv[2], "w").write("\\n".join(f"{t:.6f}" for t in out))
"""


def _jitter_ms(times: np.ndarray, period_s: float) -> np.ndarray:
    return np.abs(np.diff(times) - period_s) * 1000 if times.size > 2 else np.array([math.nan])


def _ring_scene() -> dict:
    # they stand 8 m out (outside the take-off zone) until PRELANDING, then walk in within 4 s
    def walk_in(pid: int, north: float, east: float, a: float) -> dict:
        return {"id": pid, "start_on": "PRELANDING",
                "path": [[0, round(8 * math.cos(a), 3), round(8 * math.sin(a), 3)], [4, north, east]]}

    people = [walk_in(1, 0.0, 0.0, 0.0)]
    for k in range(7):
        a = 2 * math.pi * k / 7
        people.append(walk_in(k + 2, round(0.8 * math.cos(a), 3), round(0.8 * math.sin(a), 3), a))
    return {"name": "bench_air", "duration_s": 600, "people": people,
            "perception": {"latency_s": 0.04}}


def _vm_hwm_kb(pid: int) -> int | None:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


@dataclass
class _Flight:
    hwm_kb: int
    spawned: float
    hover_started: float | None
    exit_code: int | None
    records: list[dict]
    setpoint_times: np.ndarray
    baseline_times: np.ndarray


def _fly(measure_s: float, *, python_optimize: int, realtime_priority: int, with_baseline: bool) -> _Flight:
    """One air-unit process flying the simulated PX4 until it has hovered ``measure_s`` seconds."""
    from panodock.clock import RealClock
    from panodock.harness.sim.closed_loop import free_udp_port
    from panodock.harness.sim.pad_sim import PadSimulator
    from panodock.harness.sim.pad_world import PadWorld
    from panodock.harness.px4.vehicle import SimulatedPx4
    from panodock.harness.sim.scenario import scenario_from_dict
    from panodock.signing import write_new_key

    clock = RealClock()
    with tempfile.TemporaryDirectory(prefix="panodock-bench-air-") as tmp:
        tmp_dir = Path(tmp)
        key_path = tmp_dir / "pad.key"
        key = write_new_key(key_path)
        params = tmp_dir / "air.json"
        params.write_text(json.dumps({"format": "panodock-params/1", "unit": "air",
                                      "params": {"PDA_HOVER_TMO": 2.0, "PDA_EMRG_RMAX": 1.0}}))
        fcu_port, pad_port = free_udp_port(), free_udp_port()
        vehicle = SimulatedPx4(f"udpout:127.0.0.1:{fcu_port}", clock=clock, seed=0)
        world = PadWorld(scenario_from_dict(_ring_scene()), seed=0)
        pad = PadSimulator(world, url=f"udpout:127.0.0.1:{pad_port}", key=key, clock=clock)
        log, times = tmp_dir / "events.jsonl", tmp_dir / "setpoints.txt"
        vehicle.start()
        pad.start()
        spawned = time.monotonic()
        proc = subprocess.Popen([sys.executable, "-m", "air.cli", "--fcu", f"udpin:127.0.0.1:{fcu_port}",
                                 "--pad", f"udpin:127.0.0.1:{pad_port}", "--key", str(key_path),
                                 "--params", str(params), "--log", str(log), "--setpoint-times", str(times),
                                 "--rt-priority", str(realtime_priority)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                env={**os.environ, "PYTHONOPTIMIZE": str(python_optimize)})
        hwm, hover_started, deadline = 0, None, time.monotonic() + 120
        baseline_file, baseline = tmp_dir / "baseline.txt", None
        try:
            while proc.poll() is None and time.monotonic() < deadline:
                hwm = max(hwm, _vm_hwm_kb(proc.pid) or 0)
                if hover_started is None and log.exists() and '"to": "EMERGENCY_LANDING"' in log.read_text():
                    hover_started = time.monotonic()
                    if with_baseline:
                        baseline = subprocess.Popen([sys.executable, "-c", _BASELINE, str(measure_s),
                                                     str(baseline_file)])
                if hover_started is not None and time.monotonic() - hover_started > measure_s:
                    break
                time.sleep(0.2)
            hwm = max(hwm, _vm_hwm_kb(proc.pid) or 0)
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=10)
            if baseline is not None:
                baseline.wait(timeout=measure_s + 10)
        finally:
            if proc.poll() is None:
                proc.kill()
            pad.stop()
            vehicle.stop()
        records = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
        sent = np.array([float(x) for x in times.read_text().split()]) if times.exists() else np.array([])
        base_times = np.array([float(x) for x in baseline_file.read_text().split()]) \
            if baseline_file.exists() else np.array([])
    return _Flight(hwm, spawned, hover_started, proc.returncode, records, sent, base_times)


def run(args: argparse.Namespace | None = None) -> dict:
    quick = bool(getattr(args, "quick", False))
    measure_s = 8.0 if quick else MEASURE_S
    flight = _fly(measure_s, python_optimize=DEPLOYED_PYTHONOPTIMIZE, realtime_priority=DEPLOYED_RT_PRIORITY,
                  with_baseline=True)
    plain = _fly(PLAIN_MEASURE_S, python_optimize=0, realtime_priority=0, with_baseline=False)
    records, sent, hover_started = flight.records, flight.setpoint_times, flight.hover_started
    if hover_started is None:
        ends = [r.get("reason") for r in records if r.get("to") in ("ABORTED", "LANDED", "HOLD")][-1:]
        raise RuntimeError(f"bench air: the flight never reached EMERGENCY_LANDING, so nothing was measured "
                           f"while the optimizer runs (exit code {flight.exit_code}; {ends or 'no end state'})")
    started = next((r["monotonic"] for r in records if r.get("event") == "links_started"), None)
    rate = 20.0
    window = sent[sent >= hover_started] if hover_started is not None and sent.size else sent
    jitter_ms = _jitter_ms(window, 1.0 / rate)
    base_ms = _jitter_ms(flight.baseline_times, 0.05)
    return {
        "rss_mb": round(flight.hwm_kb / 1024, 1),
        "python_optimize": DEPLOYED_PYTHONOPTIMIZE,
        "setpoint_scheduling": next((r.get("scheduling") for r in records if r.get("event") == "setpoint_thread"),
                                    "normal"),
        "rss_mb_plain_python": round(plain.hwm_kb / 1024, 1),
        "startup_s": round(started - flight.spawned, 3) if started is not None else None,
        "setpoint_jitter_p50_ms": round(float(np.percentile(jitter_ms, 50)), 3),
        "setpoint_jitter_p99_ms": round(float(np.percentile(jitter_ms, 99)), 3),
        "baseline_sleep_jitter_p50_ms": round(float(np.percentile(base_ms, 50)), 3),
        "baseline_sleep_jitter_p99_ms": round(float(np.percentile(base_ms, 99)), 3),
        "setpoint_period_max_ms": round(float(np.max(np.diff(window))) * 1000, 2) if window.size > 2 else None,
        "setpoint_rate_hz": round((window.size - 1) / (window[-1] - window[0]), 2) if window.size > 2 else None,
        "measured_s": round(float(window[-1] - window[0]), 1) if window.size > 2 else 0.0,
        "shutdown_exit_code": flight.exit_code,
        "shutdown_commanded_hold": any(r.get("event") == "shutdown" for r in records),
        "goals": {"rss_mb": 80, "startup_s": 1.5, "setpoint_jitter_p99_ms": 5},
    }
