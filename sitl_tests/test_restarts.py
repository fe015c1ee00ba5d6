"""Restarts: the ground unit (pad) or the air unit killed mid-flight and started again, and files
written while a process is killed (the parameter file: old or new, never half; the event log: every
complete line kept)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from air.parameters import AIR_PARAMS
from panodock.harness.cli.log_cmd import summarize
from panodock.eventlog import read_json_lines
from panodock.params import ParamStore
from panodock.harness.sim.closed_loop import Restart, RunOptions, run_scenario
from panodock.harness.sim.result import SIM_TOUCHDOWN_TOLERANCE_M
from panodock.harness.sim.scenario import load_scenario
from panodock.harness.sim.safety import is_safety, rule_of

FEED_TIMEOUT_S = 0.5
REACTION_S = 0.15  # two 20 Hz ticks and the pad's 50 ms latency
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def simulated(fcu_url):
    if fcu_url:
        pytest.skip("restarts need the simulated vehicle and pad")


def _transitions(result, boot_from: float = -1.0):
    return [e for e in result.events if e.get("event") == "transition" and e["from"] != e["to"]
            and e["t"] >= boot_from]


def _restart_times(result, unit: str) -> tuple[float, float]:
    log = result.link_stats["restarts"]
    killed = next(r["t"] for r in log if r["unit"] == unit and r["event"] == "killed")
    started = next(r["t"] for r in log if r["unit"] == unit and r["event"] == "started")
    return killed, started


def test_pad_killed_during_the_landing_holds_within_the_feed_timeout_then_lands_on_fresh_data(simulated):
    scenario = load_scenario("clear")
    result = run_scenario(scenario, RunOptions(seed=1, restarts=(Restart("pad", "LANDING", 0.5, 3.0),)))
    killed, started = _restart_times(result, "pad")
    assert result.violations == []  # includes: no descent while the pad was down
    after = _transitions(result, killed)
    assert after[0]["from"] == "LANDING" and after[0]["to"] == "HOLD"
    assert after[0]["t"] - killed <= FEED_TIMEOUT_S + REACTION_S
    assert after[1]["from"] == "HOLD" and after[1]["reason"].startswith("pad feed known")
    assert started <= after[1]["t"] <= started + 1.0  # resumes on the restarted pad's first data
    assert [e["to"] for e in after[1:]] == ["PRELANDING", "LANDING", "LANDED"]
    assert result.outcome == "landed" and math.hypot(*result.touchdown) < SIM_TOUCHDOWN_TOLERANCE_M


def test_pad_restarted_faster_than_the_feed_timeout_still_lands(simulated):
    scenario = load_scenario("person_leaves")
    result = run_scenario(scenario, RunOptions(seed=1, restarts=(Restart("pad", "HOVER", 1.0, 0.2),)))
    assert result.violations == [] and result.outcome == "landed"
    killed, started = _restart_times(result, "pad")
    assert started - killed == pytest.approx(0.2, abs=0.11)
    assert result.link_stats["frames_received"] > 300  # the new pad's frames (counter from 0) are taken


def test_air_unit_restarted_in_flight_takes_the_flight_back_from_px4s_hold(simulated):
    scenario = load_scenario("person_stays")
    result = run_scenario(scenario, RunOptions(seed=1, restarts=(Restart("air", "HOVER", 2.0, 1.0),)))
    killed, started = _restart_times(result, "air")
    assert result.violations == []
    second = [e for e in result.events if e.get("t", -1) >= started]
    (takeback,) = [e for e in second if e.get("cause") == "airborne_start_takeback"]
    assert takeback["data"]["main_mode"] == 4  # PX4's Hold (COM_OBL_RC_ACT 5, set by the first boot's preflight)
    steps = [(e["from"], e["to"], e["cause"]) for e in _transitions(result, started)]
    assert steps[0] == ("INIT", "HOLD", "takeback_hold") and steps[1][:2] == ("HOLD", "PRELANDING")
    assert [e["kind"] for e in second if e.get("event") == "command"][:1] == ["set_offboard"]  # no arm, no take-off
    assert result.outcome == "landed" and result.min_person_distance_at_touchdown >= result.r_danger


def test_air_unit_restarted_while_px4_still_flies_offboard_holds_then_lands(simulated, tmp_path):
    log = tmp_path / "air.jsonl"
    scenario = load_scenario("clear")
    result = run_scenario(scenario, RunOptions(seed=1, event_log=log, px4_params=(("COM_OF_LOSS_T", 5.0),),
                                               restarts=(Restart("air", "PRELANDING", 0.5, 1.0),)))
    killed, started = _restart_times(result, "air")
    # holding for good (the operator decides) is a liveness failure by the judge's bound, not a breach
    assert [v for v in result.violations if is_safety(rule_of(v))] == []
    after = _transitions(result, started)
    assert [(e["from"], e["to"], e["cause"]) for e in after][:2] == [("INIT", "HOLD", "takeback_hold"),
                                                                      ("HOLD", "PRELANDING", "feed_known")]
    assert not [e for e in result.events if e.get("t", -1) >= started and e.get("event") == "command"
                and e["kind"] in ("arm", "set_offboard")]  # already in OFFBOARD and armed: never takes off
    assert result.outcome == "landed"
    records, problems = read_json_lines(log)  # the event log has both boots
    summary = summarize(records, problems)
    assert len(summary.boots) == 2 and summary.boots[0].last_state == "PRELANDING"
    assert summary.outcome == "landed"


_SAVER = r"""
import sys
from pathlib import Path
from air.parameters import AIR_PARAMS
from panodock.params import ParamStore
store, _ = ParamStore.open(AIR_PARAMS, Path(sys.argv[1]))
n = 0
while True:
    n += 1
    store.set("PDA_R_SCAN", 3.0 + (n % 50) / 10.0)
    store.set("PDA_PAD_ID", 1 + n % 200)
    if n == 20:
        print("saving", flush=True)
"""


def test_parameter_file_written_during_a_crash_is_old_or_new_never_half(tmp_path):
    path = tmp_path / "air_params.json"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    seen = set()
    for attempt in range(6):
        child = subprocess.Popen([sys.executable, "-c", _SAVER, str(path)], stdout=subprocess.PIPE, env=env,
                                 cwd=REPO)
        try:
            assert child.stdout.readline().strip() == b"saving"
            time.sleep(0.013 * (attempt + 1))  # somewhere in the middle of many saves
        finally:
            child.send_signal(signal.SIGKILL)
            child.wait(timeout=10)
        body = json.loads(path.read_text(encoding="utf-8"))  # complete JSON, never torn
        assert body["format"] == "panodock-params/1" and body["unit"] == "air"
        params = body["params"]
        assert set(params) == {"PDA_R_SCAN", "PDA_PAD_ID"}  # only what was set is saved
        assert 3.0 <= params["PDA_R_SCAN"] <= 7.9 and 1 <= params["PDA_PAD_ID"] <= 200
        seen.add((params["PDA_R_SCAN"], params["PDA_PAD_ID"]))
        store, report = ParamStore.open(AIR_PARAMS, path)
        assert report.problems == () and report.loaded == 2
    assert len(seen) >= 2  # the kills landed at different points of the save loop


_LOGGER = r"""
import sys
from panodock.eventlog import JsonLinesLog
log = JsonLinesLog(sys.argv[1])
n = 0
while True:
    n += 1
    log.write({"event": "transition", "t": n * 0.05, "from": "HOVER", "to": "HOVER", "reason": "x" * 300, "n": n})
    if n == 20:
        print("logging", flush=True)
"""


def test_event_log_keeps_every_complete_line_when_the_writer_is_killed(tmp_path):
    path = tmp_path / "air.jsonl"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    child = subprocess.Popen([sys.executable, "-c", _LOGGER, str(path)], stdout=subprocess.PIPE, env=env, cwd=REPO)
    try:
        assert child.stdout.readline().strip() == b"logging"
        time.sleep(0.2)
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(timeout=10)
    records, problems = read_json_lines(path)
    assert len(problems) <= 1  # at most the line being written
    assert [r["n"] for r in records] == list(range(1, len(records) + 1)) and len(records) >= 20
    summary = summarize(records, problems)
    assert summary.decisions == len(records) and summary.outcome.startswith("no decision")
