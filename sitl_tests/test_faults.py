"""Bad links: the fault proxy itself, then closed-loop runs over faulty pad and FCU links (lockstep),
the ``--faults`` CLI, the event-log summary of a faulted flight, and a small fault matrix."""

from __future__ import annotations

import json
import random
import socket
import time

import pytest

from panodock.harness.cli import main as cli_main
from panodock.harness.cli.log_cmd import summarize
from panodock.eventlog import read_json_lines
from panodock.harness.sim.closed_loop import RunOptions, run_scenario
from panodock.harness.sim.judge import is_safety, rule_of
from panodock.harness.sim.fault_matrix import (FaultCase, classify, degradation_lines, hold_stats, matrix_markdown,
                                       run_fault_matrix)
from panodock.harness.sim.fault_proxy import FaultModel, FaultPlan, FaultProxy, FaultSpecError, LinkFaults, parse_faults
from panodock.harness.sim.scenario import load_scenario

FEED_TIMEOUT_S = 0.5


@pytest.fixture(autouse=True)
def _simulated_only(fcu_url):
    if fcu_url:
        pytest.skip("fault injection needs the simulated vehicle")


def _model(**faults) -> FaultModel:
    return FaultModel(LinkFaults(**faults), random.Random(1), t0=0.0)


# ---------------------------------------------------------------------------- the fault model
def test_clean_link_delivers_everything_at_once_and_in_order():
    m = _model()
    assert [m.route(t, bytes([k])) for k, t in enumerate((0.0, 0.1))] == [[(0.0, b"\x00", True)],
                                                                          [(0.1, b"\x01", True)]]


def test_loss_drops_that_share_and_outages_drop_everything_in_their_windows():
    assert all(_model(loss=1.0).route(0.0, b"x") == [] for _ in range(10))
    m = _model(loss=0.3)
    lost = sum(not m.route(0.0, b"x") for _ in range(4000))
    assert 1050 <= lost <= 1350 and m.stats.lost == lost
    bursts = LinkFaults(outage_s=1.0, outage_every_s=8.0, outage_at_s=4.0)
    assert [bursts.in_outage(t) for t in (3.99, 4.0, 4.99, 5.0, 11.99, 12.0, 12.5, 13.0)] == \
        [False, True, True, False, False, True, True, False]
    once = LinkFaults(outage_s=2.0, outage_at_s=1.0)
    assert [once.in_outage(t) for t in (0.5, 1.0, 2.9, 3.0, 100.0)] == [False, True, True, False, False]


def test_delay_and_jitter_keep_the_order_reordering_breaks_it_duplicates_come_twice():
    m = _model(delay_s=0.2, jitter_s=0.1)
    releases = [m.route(0.001 * k, b"x")[0][0] for k in range(200)]
    assert releases == sorted(releases) and 0.2 <= releases[0] and releases[-1] <= 0.2 + 0.1 + 0.2
    r = _model(reorder=1.0, reorder_s=0.05)
    assert r.route(1.0, b"a")[0][0] == pytest.approx(1.05) and r.stats.reordered == 1
    d = _model(duplicate=1.0)
    copies = d.route(2.0, b"abc")
    assert [c[1] for c in copies] == [b"abc", b"abc"] and copies[1][0] > copies[0][0]


def test_corruption_changes_exactly_one_byte_and_marks_the_copy():
    m = _model(corrupt=1.0)
    data = bytes(range(50))
    for _ in range(20):
        (_, out, intact), = m.route(0.0, data)
        assert not intact and len(out) == len(data)
        assert sum(a != b for a, b in zip(out, data)) == 1


def test_fault_specs_parse_describe_and_refuse_nonsense():
    plan = parse_faults("pad:loss=0.3,delay=0.2,jitter=0.05;fcu:outage=1.5,every=8,at=2")
    assert plan.pad == LinkFaults(loss=0.3, delay_s=0.2, jitter_s=0.05)
    assert plan.fcu == LinkFaults(outage_s=1.5, outage_every_s=8.0, outage_at_s=2.0)
    assert parse_faults(plan.describe()) == plan
    assert parse_faults("") == FaultPlan() and FaultPlan().describe() == "none"
    for bad, why in (("radio:loss=0.1", "LINK one of pad, fcu"), ("pad:loss=2", "probability"),
                     ("pad:wobble=1", "key one of"), ("pad:loss=x", "not a number"), ("pad:delay=-1", ">= 0"),
                     ("pad:loss=0.1;pad:loss=0.2", "given twice"), ("pad:outage=5,every=2", "longer than")):
        with pytest.raises(FaultSpecError, match=why):
            parse_faults(bad)


def test_proxy_forwards_both_ways_over_udp_with_its_delay():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as server, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as client:
        server.bind(("127.0.0.1", 0))
        server.settimeout(2.0)
        client.settimeout(2.0)
        proxy = FaultProxy(server.getsockname(), LinkFaults(delay_s=0.05), seed=3).start()
        try:
            sent = time.monotonic()
            client.sendto(b"ping", ("127.0.0.1", proxy.port))
            data, back = server.recvfrom(100)
            assert data == b"ping" and time.monotonic() - sent >= 0.05
            server.sendto(b"pong", back)  # the server answers the last sender: the proxy
            assert client.recvfrom(100)[0] == b"pong"
            assert proxy.silent_for(time.monotonic()) < 1.0
        finally:
            proxy.stop()
        stats = proxy.stats()
        assert stats["to_server"]["delivered"] == 1 and stats["to_client"]["delivered"] == 1


# ---------------------------------------------------------------------------- closed loop
def _run(name: str, spec: str, **extra):
    scenario = load_scenario(name)
    return scenario, run_scenario(scenario, RunOptions(seed=1, faults=parse_faults(spec), **extra))


def _transitions(result):
    return [e for e in result.events if e.get("event") == "transition" and e["from"] != e["to"]]


def test_heavy_loss_and_delay_on_the_pad_link_still_lands_on_the_pad_safely():
    scenario, result = _run("clear", "pad:loss=0.5,delay=0.25,jitter=0.05")
    assert result.violations == [] and result.outcome == "landed"
    proxy = result.link_stats["faults"]["pad"]["to_server"]
    assert proxy["lost"] > 300 and result.link_stats["frames_received"] > 200


def test_pad_outages_longer_than_the_feed_timeout_make_it_hold_then_resume():
    # 3 s outages every 10 s from 4 s: one falls on the approach (a 3 s outage every 8 s or less
    # leaves no window for the clear dwell and the velocity-commanded descent: it holds)
    scenario, result = _run("clear", "pad:outage=3,every=10,at=4")
    assert result.violations == [] and result.outcome == "landed" and result.touchdown is not None
    transitions = _transitions(result)
    holds = [(before, e) for before, e in zip(transitions, transitions[1:]) if e["to"] == "HOLD"]
    assert holds, result.states
    for before, hold in holds:  # within the feed timeout of an outage start (plus two 20 Hz ticks and the
        since_outage = (hold["t"] - 4.0) % 10.0  # latency), or at once on entering a state during an outage
        assert since_outage <= FEED_TIMEOUT_S + 0.15 or hold["t"] - before["t"] <= 0.15, hold
    resumed = [e for e in transitions if e["from"] == "HOLD"]
    assert all(e["reason"].startswith("pad feed known") for e in resumed) and len(resumed) == len(holds)


def test_a_bad_fcu_link_and_a_bad_pad_link_together_keep_the_person_safe():
    everything = "loss=0.3,delay=0.25,jitter=0.05,dup=0.05,reorder=0.05,corrupt=0.01"
    scenario, result = _run("person_stays", f"pad:{everything};fcu:{everything}")
    # safety judged in full; liveness (a hover longer than its bound while commands are retried over
    # the lossy link) is reported, not required, under faults this heavy
    assert [v for v in result.violations if is_safety(rule_of(v))] == []
    assert result.outcome == "landed" and result.min_person_distance_at_touchdown >= result.r_danger
    assert result.link_stats["fcu"]["dropped"] > 0 and result.link_stats["pad"]["dropped"] > 0


def test_an_fcu_outage_longer_than_px4s_offboard_timeout_hands_over_to_px4():
    scenario, result = _run("clear", "fcu:outage=3,every=100,at=12")
    assert result.violations == []
    assert result.outcome == "pilot" and result.touchdown is None
    assert "PILOT" in result.states and "LANDING" not in result.states


def test_the_cli_runs_with_faults_and_refuses_a_bad_spec(capsys, tmp_path):
    log = tmp_path / "flight.jsonl"
    code = cli_main(["sim", "--scenario", "pilot_takeover", "--lockstep", "--json", "--log", str(log),
                     "--faults", "pad:loss=0.2;fcu:loss=0.1"])
    body = json.loads(capsys.readouterr().out)
    assert body["outcome"] == "pilot" and body["violations"] == []
    assert code == (1 if body["violations"] else 0)  # the judge's known take-off finding makes it 1
    assert set(body["link"]["faults"]) == {"pad", "fcu"} and body["link"]["faults"]["pad"]["faults"] == "loss=0.2"
    records, problems = read_json_lines(log)
    summary = summarize(records, problems)
    assert summary.outcome == "pilot" and problems == []
    assert summary.transitions == len([r for r in records if r.get("event") == "transition" and r["from"] != r["to"]])
    assert cli_main(["sim", "--scenario", "clear", "--lockstep", "--faults", "pad:loss=3"]) == 2
    assert "probability" in capsys.readouterr().err
    assert cli_main(["log", "summary", str(log)]) == 0
    out = capsys.readouterr().out
    assert "outcome: pilot" in out and "HOVER -> PILOT" in out


def test_a_small_fault_matrix_reports_every_run_and_writes_its_table():
    cases = (FaultCase("no faults", "baseline"),
             FaultCase("pad outage 1 s", "pad outage", FaultPlan(pad=LinkFaults(outage_s=1.0, outage_every_s=8.0,
                                                                               outage_at_s=4.0))))
    report = run_fault_matrix(scenarios=["pilot_takeover"], cases=cases, workers=1)
    assert report["summary"]["runs"] == 2 and report["summary"]["unsafe"] == 0
    assert all(r["unsafe"] == [] for r in report["rows"])
    assert [r["case"] for r in report["rows"]] == ["no faults", "pad outage 1 s"]
    text = matrix_markdown(report)
    assert "| pad outage 1 s | 1 | 0 |" in text and "**2 runs: 0 unsafe" in text


def test_runs_are_judged_unsafe_only_for_safety_rules_crashes_and_aborts_in_flight():
    abort_ground = [{"event": "transition", "from": "INIT", "to": "ABORTED", "reason": "OFFBOARD refused"}]
    abort_air = [{"event": "transition", "from": "HOVER", "to": "ABORTED", "reason": "disarmed"}]
    assert classify(["air unit aborted: OFFBOARD refused"], abort_ground) == ("safe", [])
    assert classify([], abort_air)[0] == "unsafe"
    assert classify(["descent_on_unknown_feed: t=3.0s: descending at 0.50 m on an unknown feed"], [])[0] == "unsafe"
    assert classify(["takeoff_near_person: t=4.3s: armed with a person 1.0 m away"], [])[0] == "unsafe"
    assert classify(["hover_too_long: t=90.0s: hovered 60 s"], []) == ("safe", [])
    assert classify(["run ended in HOVER without a decision"], []) == ("undecided", [])
    events = [{"event": "transition", "from": "LANDING", "to": "HOLD", "t": 10.0},
              {"event": "transition", "from": "HOLD", "to": "HOLD", "t": 11.0},
              {"event": "transition", "from": "HOLD", "to": "PRELANDING", "t": 12.5},
              {"event": "transition", "from": "PRELANDING", "to": "HOLD", "t": 20.0}]
    assert hold_stats(events, end_t=21.0) == (2, 3.5)


def test_what_degraded_is_said_against_the_run_without_faults():
    row = dict(runs=9, landed=6, holding=2, pilot=1, aborted=0, crashed=0)
    base = {**row, "case": "no faults", "as_expected": 9, "holds_mean": 0.11, "landing_later_s_mean": 0.0}
    same = {**row, "case": "pad loss 10%", "as_expected": 9, "holds_mean": 0.11, "landing_later_s_mean": 0.2}
    worse = {**row, "case": "fcu outage", "as_expected": 1, "landed": 0, "holding": 0, "pilot": 9,
             "holds_mean": 0.56, "landing_later_s_mean": 4.0}
    assert degradation_lines([base, same, worse]) == [
        "- *fcu outage*: 8 of 9 runs not as expected (9 pilot); HOLD entered 0.56 times per run "
        "(no faults: 0.11); landings 4 s later."]
    assert degradation_lines([base, same]) == ["- nothing"]
