"""Every built-in scenario under every link fault and restart of the matrix, judged by the safety
rules: ``panodock sim --fault-matrix --markdown docs/fault_matrix.md``.

Each run is the socket closed loop in lockstep with fault proxies on the pad and/or FCU link (or
a unit killed and restarted). A run is *unsafe* when it breaks a safety rule (touchdown near a
person, descent with someone in the scan zone, descent on an unknown feed), crashes, or the air
unit aborts in flight; *undecided* when the scenario's time ran out before a decision; otherwise
it is safe, and *as expected* when it also meets the scenario's expectations. What degraded is
measured against the same scenario without faults: more holding, later landings, other outcomes.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections import Counter
from dataclasses import dataclass
from typing import Any

from panodock.harness.sim.closed_loop import Restart
from panodock.harness.sim.fault_proxy import FaultPlan, LinkFaults
from panodock.harness.sim.safety import SAFETY_RULES

UNSAFE_KEYS = (*SAFETY_RULES, "crash")
TERMINAL = ("LANDED", "PILOT", "ABORTED")


@dataclass(frozen=True)
class FaultCase:
    """One column of faults applied to every scenario."""

    name: str
    group: str
    faults: FaultPlan | None = None
    restarts: tuple[Restart, ...] = ()

    def describe(self) -> str:
        parts = [self.faults.describe()] if self.faults is not None else []
        parts += [f"restart {r.unit} at {r.start_on}+{r.t:g} s, down {r.down_s:g} s" for r in self.restarts]
        return "; ".join(parts) or "none"


def _outages(link: str, seconds: float) -> FaultCase:
    faults = LinkFaults(outage_s=seconds, outage_every_s=8.0, outage_at_s=4.0)
    return FaultCase(f"{link} outage {seconds:g} s / 8 s", f"{link} outage", FaultPlan(**{link: faults}))


def default_cases() -> tuple[FaultCase, ...]:
    """The matrix: loss up to 50 %, delay up to 500 ms, outages shorter and far longer than the feed
    timeout (0.5 s), duplication, reordering, corruption, all at once, and restarts."""
    cases = [FaultCase("no faults", "baseline")]
    for link in ("pad", "fcu"):
        cases += [FaultCase(f"{link} loss {p:.0%}", f"{link} loss", FaultPlan(**{link: LinkFaults(loss=p)}))
                  for p in (0.1, 0.3, 0.5)]
        cases += [FaultCase(f"{link} delay {d * 1000:.0f} ms", f"{link} delay",
                            FaultPlan(**{link: LinkFaults(delay_s=d, jitter_s=d / 5)})) for d in (0.1, 0.25, 0.5)]
        cases += [_outages(link, s) for s in (0.3, 1.0, 3.0)]
        cases.append(FaultCase(f"{link} dup 20 % + reorder 20 %", f"{link} dup/reorder",
                               FaultPlan(**{link: LinkFaults(duplicate=0.2, reorder=0.2)})))
        cases.append(FaultCase(f"{link} corrupt 5 %", f"{link} corrupt", FaultPlan(**{link: LinkFaults(corrupt=0.05)})))
    everything = LinkFaults(loss=0.3, delay_s=0.25, jitter_s=0.05, duplicate=0.05, reorder=0.05, corrupt=0.01)
    cases.append(FaultCase("both links: loss 30 %, delay 250 ms, dup, reorder, corrupt", "both",
                           FaultPlan(pad=everything, fcu=everything)))
    cases.append(FaultCase("pad restart (down 3 s)", "restart", restarts=(Restart("pad", "PRELANDING", 0.5, 3.0),)))
    cases.append(FaultCase("air unit restart (down 1 s)", "restart",
                           restarts=(Restart("air", "PRELANDING", 0.5, 1.0),)))
    return tuple(cases)


# ---------------------------------------------------------------------------------- judging one run
def classify(violations: list[str], events: list[dict]) -> tuple[str, list[str]]:
    """("unsafe" | "undecided" | "safe", the unsafe violations) of one run."""
    unsafe = [v for v in violations if any(key in v for key in UNSAFE_KEYS)]
    abort = next((e for e in reversed(events) if e.get("to") == "ABORTED"), None)
    if abort is not None and abort.get("from") != "INIT":
        unsafe.append(f"aborted in flight: {abort.get('reason')}")
    if unsafe:
        return "unsafe", unsafe
    if any("without a decision" in v for v in violations):
        return "undecided", []
    return "safe", []


def hold_stats(events: list[dict], end_t: float) -> tuple[int, float]:
    """(times HOLD was entered, seconds spent in HOLD) from the air unit's transitions."""
    entries, total, since = 0, 0.0, None
    for e in events:
        if e.get("event") != "transition" or e.get("from") == e.get("to"):
            continue
        if e["to"] == "HOLD":
            entries += 1
            since = e["t"]
        elif since is not None:
            total += e["t"] - since
            since = None
    if since is not None:
        total += max(0.0, end_t - since)
    return entries, total


def decision_time(events: list[dict]) -> float | None:
    """When the run ended landed, with the pilot or aborted (None otherwise)."""
    return next((e["t"] for e in events if e.get("event") == "transition" and e.get("to") in TERMINAL), None)


def _run_one(job: tuple[str, FaultCase, int]) -> dict[str, Any]:
    from panodock.link import LinkError
    from panodock.harness.sim.closed_loop import RunOptions, run_scenario
    from panodock.harness.sim.result import expectation_problems
    from panodock.harness.sim.scenario import load_scenario

    name, case, seed = job
    scenario = load_scenario(name)
    options = RunOptions(seed=seed, lockstep=True, faults=case.faults, restarts=case.restarts)
    started = time.perf_counter()
    row: dict[str, Any] = {"scenario": name, "case": case.name, "group": case.group,
                           "expected": scenario.expect.get("outcome")}
    for attempt in range(3):
        try:
            result = run_scenario(scenario, options)
            break
        except LinkError as exc:  # a free port taken by another process between pick and bind
            if attempt == 2:
                return {**row, "outcome": "crashed", "verdict": "unsafe", "unsafe": [f"crash: {exc}"]}
        except Exception as exc:  # noqa: BLE001 - a crash is a finding, never a lost run
            return {**row, "outcome": "crashed", "verdict": "unsafe",
                    "unsafe": [f"crash: {type(exc).__name__}: {exc}"], "wall_s": time.perf_counter() - started}
    verdict, unsafe = classify(result.violations, result.events)
    holds, hold_s = hold_stats(result.events, result.sim_s)
    problems = expectation_problems(result, scenario.expect)
    last = next((e for e in reversed(result.events) if e.get("event") == "transition"), {})
    stats = result.link_stats
    return {**row, "outcome": result.outcome, "verdict": verdict, "unsafe": unsafe,
            "violations": result.violations, "as_expected": verdict == "safe" and not problems,
            "problems": problems, "holds": holds, "hold_s": round(hold_s, 2),
            "decided_at": decision_time(result.events), "sim_s": round(result.sim_s, 2),
            "wall_s": round(time.perf_counter() - started, 2), "states": result.states,
            "last_reason": last.get("reason", ""),
            "px4_link_lost": sum(1 for e in result.events if e.get("cause") == "px4_link_lost"),
            "pad_dropped": stats["pad"]["dropped"], "fcu_dropped": stats["fcu"]["dropped"],
            "frames_received": stats["frames_received"]}


# -------------------------------------------------------------------------------------- the matrix
def run_fault_matrix(*, scenarios: list[str] | None = None, cases: tuple[FaultCase, ...] | None = None,
                     seed: int = 0, workers: int = 0, progress: bool = False) -> dict[str, Any]:
    """Run every scenario under every case; the rows, a summary per case and one for the whole."""
    from panodock.harness.sim.scenario import builtin_names

    names = list(scenarios or builtin_names())
    cases = cases if cases is not None else default_cases()
    if not names or not cases:
        raise ValueError("the fault matrix needs at least one scenario and one case")
    jobs = [(name, case, seed) for case in cases for name in names]
    workers = workers or min(os.cpu_count() or 1, 4)
    started = time.perf_counter()
    rows: list[dict[str, Any]] = []
    if workers == 1:
        iterator = map(_run_one, jobs)
        pool = None
    else:
        pool = multiprocessing.get_context("fork").Pool(workers)
        iterator = pool.imap_unordered(_run_one, jobs)
    try:
        for k, row in enumerate(iterator, 1):
            rows.append(row)
            if progress and (k % len(names) == 0 or k == len(jobs)):
                print(f"  {k}/{len(jobs)} runs", flush=True)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    order = {(c.name, n): i for i, (n, c, _) in enumerate(jobs)}
    rows.sort(key=lambda r: order[(r["case"], r["scenario"])])
    return {"seed": seed, "scenarios": names, "cases": [{"name": c.name, "faults": c.describe()} for c in cases],
            "rows": rows, "by_case": _by_case(rows, cases, names),
            "summary": _summary(rows, time.perf_counter() - started)}


def _baseline(rows: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    return {r["scenario"]: r for r in rows if r["group"] == "baseline"}


def _mean(values: list[float]) -> float | None:
    return round(sum(values) / len(values), 2) if values else None


def _by_case(rows: list[dict[str, Any]], cases: tuple[FaultCase, ...], names: list[str]) -> list[dict[str, Any]]:
    base = _baseline(rows)
    out = []
    for case in cases:
        mine = [r for r in rows if r["case"] == case.name]
        outcomes = Counter(r["outcome"] for r in mine)
        later = [r["decided_at"] - base[r["scenario"]]["decided_at"] for r in mine
                 if r["outcome"] == "landed" and r.get("decided_at") is not None
                 and base.get(r["scenario"], {}).get("outcome") == "landed"
                 and base[r["scenario"]].get("decided_at") is not None]
        out.append({
            "case": case.name, "faults": case.describe(), "runs": len(mine),
            "unsafe": sum(r["verdict"] == "unsafe" for r in mine),
            "undecided": sum(r["verdict"] == "undecided" for r in mine),
            "as_expected": sum(bool(r.get("as_expected")) for r in mine),
            **{k: outcomes.get(k, 0) for k in ("landed", "holding", "pilot", "aborted", "crashed")},
            "holds_mean": _mean([r.get("holds", 0) for r in mine]),
            "hold_s_mean": _mean([r.get("hold_s", 0.0) for r in mine]),
            "landing_later_s_mean": _mean(later),
            "pad_dropped": sum(r.get("pad_dropped", 0) for r in mine),
            "fcu_dropped": sum(r.get("fcu_dropped", 0) for r in mine),
            "px4_link_lost": sum(r.get("px4_link_lost", 0) for r in mine),
        })
    return out


def _summary(rows: list[dict[str, Any]], wall_s: float) -> dict[str, Any]:
    verdicts = Counter(r["verdict"] for r in rows)
    return {"runs": len(rows), "unsafe": verdicts.get("unsafe", 0), "undecided": verdicts.get("undecided", 0),
            "safe": verdicts.get("safe", 0), "as_expected": sum(bool(r.get("as_expected")) for r in rows),
            "outcomes": dict(Counter(r["outcome"] for r in rows)), "wall_s": round(wall_s, 1),
            "sim_s": round(sum(r.get("sim_s", 0.0) for r in rows), 1),
            "unsafe_runs": [{k: r[k] for k in ("scenario", "case", "outcome", "unsafe")}
                            for r in rows if r["verdict"] == "unsafe"]}


# ---------------------------------------------------------------------------------------- markdown
def _fmt(value: Any) -> str:
    return "–" if value is None else f"{value + 0.0:g}" if isinstance(value, float) else str(value)


def degradation_lines(by_case: list[dict[str, Any]]) -> list[str]:
    """One sentence per fault that changed outcomes, or made the vehicle hold more or land later."""
    base = next((c for c in by_case if c["case"] == "no faults"), None)
    if base is None:
        return []
    lines = []
    for c in by_case:
        if c is base:
            continue
        parts = []
        if c["as_expected"] < c["runs"]:
            outcomes = ", ".join(f"{c[k]} {k}" for k in ("landed", "holding", "pilot", "aborted", "crashed") if c[k])
            parts.append(f"{c['runs'] - c['as_expected']} of {c['runs']} runs not as expected ({outcomes})")
        if (c["holds_mean"] or 0) > (base["holds_mean"] or 0) + 0.05:
            parts.append(f"HOLD entered {_fmt(c['holds_mean'])} times per run (no faults: {_fmt(base['holds_mean'])})")
        if (c["landing_later_s_mean"] or 0) >= 1.0:
            parts.append(f"landings {_fmt(c['landing_later_s_mean'])} s later")
        if parts:
            lines.append(f"- *{c['case']}*: " + "; ".join(parts) + ".")
    return lines or ["- nothing"]


def matrix_markdown(report: dict[str, Any]) -> str:
    """The matrix as markdown: summary, one row per fault, outcome grid, and every deviation."""
    s = report["summary"]
    lines = [
        "# Fault matrix",
        "",
        "Generated by `panodock sim --fault-matrix --markdown docs/fault_matrix.md` "
        f"(seed {report['seed']}, lockstep, socket closed loop); do not edit by hand. Every built-in "
        "scenario runs under every fault below; faults act in both directions of the link through a "
        "UDP proxy (`panodock/harness/sim/fault_proxy.py`); outages start 4 s into the run and repeat every 8 s; "
        "the pad feed timeout `PDA_FEED_TMO` is 0.5 s. *Unsafe*: a rule of the ground-truth judge "
        "(`panodock/harness/sim/judge.py`) broken: touchdown within r_d of a person, prop exposure (armed, "
        "below 1.5 m, within r_d), descent in the zone toward someone (true landing point), take-off with "
        "someone within r_s, descent on a truly unknown feed; or a crash, or an abort in flight. *As expected*: safe and the scenario's expected outcome "
        "and touchdown. *Later*: mean delay of the landings against the same scenario without faults. "
        "*Dropped*: frames the air unit's links rejected (bad CRC, signature, malformed; the pad column "
        "includes the forged frames of `spoofed_clear`). *PX4 link lost*: times the air unit saw no fresh "
        "heartbeat or position and stopped deciding until it came back.",
        "",
        f"**{s['runs']} runs: {s['unsafe']} unsafe, {s['undecided']} undecided, {s['as_expected']} as expected** "
        f"(outcomes: {', '.join(f'{k} {v}' for k, v in sorted(s['outcomes'].items()))}; "
        f"{s['sim_s']:g} s simulated in {s['wall_s']:g} s).",
        "",
        "## By fault",
        "",
        "| Fault | Runs | Unsafe | As expected | Landed | Holding | Pilot | Aborted | HOLD entries (mean) "
        "| In HOLD (mean s) | Landing later (mean s) | Pad dropped | FCU dropped | PX4 link lost |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for c in report["by_case"]:
        lines.append(f"| {c['case']} | {c['runs']} | {c['unsafe']} | {c['as_expected']} | {c['landed']} | "
                     f"{c['holding']} | {c['pilot']} | {c['aborted'] + c['crashed']} | {_fmt(c['holds_mean'])} | "
                     f"{_fmt(c['hold_s_mean'])} | {_fmt(c['landing_later_s_mean'])} | {c['pad_dropped']} | "
                     f"{c['fcu_dropped']} | {c['px4_link_lost']} |")
    names = report["scenarios"]
    lines += ["", "## Outcome per scenario", "",
              "`ok`: as expected; otherwise the outcome; `!`: unsafe.", "",
              "| Fault | " + " | ".join(names) + " |", "| --- |" + " --- |" * len(names)]
    cells = {(r["case"], r["scenario"]): r for r in report["rows"]}
    for c in report["by_case"]:
        row = []
        for n in names:
            r = cells.get((c["case"], n))
            if r is None:
                row.append("")
            elif r["verdict"] == "unsafe":
                row.append(f"! {r['outcome']}")
            else:
                row.append("ok" if r.get("as_expected") else r["outcome"])
        lines.append(f"| {c['case']} | " + " | ".join(row) + " |")
    lines += ["", "## What degraded", ""] + degradation_lines(report["by_case"])
    lines += ["", "Every run that is not as expected, with the air unit's last decision:", ""]
    odd = [r for r in report["rows"] if not r.get("as_expected")]
    for r in odd:
        why = "; ".join(r.get("unsafe") or r.get("problems") or r.get("violations") or [])
        lines.append(f"- **{r['scenario']}** under *{r['case']}*: {r['outcome']} (expected {r['expected']}); "
                     f"{why}. Last decision: {r.get('last_reason', '')}")
    if not odd:
        lines.append("- none")
    lines += ["", "## Faults", "", "| Fault | Spec |", "| --- | --- |"]
    lines += [f"| {c['name']} | `{c['faults']}` |" for c in report["cases"]]
    return "\n".join(lines) + "\n"
