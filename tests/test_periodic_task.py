"""PeriodicTask's real-time priority: granted to its own thread only, or refused and reported."""

from __future__ import annotations

import os
import threading

import pytest

from panodock.clock import PeriodicTask


def _policy_seen_by_body(priority: int) -> tuple[PeriodicTask, list[int]]:
    seen: list[int] = []
    done = threading.Event()

    def body() -> None:
        seen.append(os.sched_getscheduler(0))
        done.set()

    task = PeriodicTask(body, 0.01, realtime_priority=priority).start()
    done.wait(2.0)
    task.stop()
    return task, seen


@pytest.mark.skipif(not hasattr(os, "SCHED_FIFO"), reason="Linux scheduling policies")
def test_realtime_priority_is_the_tasks_thread_only_or_reported_when_refused():
    task, seen = _policy_seen_by_body(0)
    assert task.wait_realtime_result() is None and seen[0] == os.SCHED_OTHER
    before = os.sched_getscheduler(0)
    task, seen = _policy_seen_by_body(10)
    result = task.wait_realtime_result()
    if result == "SCHED_FIFO 10":  # allowed here (root, CAP_SYS_NICE or RLIMIT_RTPRIO)
        assert seen[0] == os.SCHED_FIFO
    else:
        assert result.startswith("not real-time (PermissionError") and seen[0] == os.SCHED_OTHER
    assert os.sched_getscheduler(0) == before  # the caller's thread is untouched


@pytest.mark.skipif(not hasattr(os, "SCHED_FIFO"), reason="Linux scheduling policies")
def test_a_refused_priority_is_reported_and_the_task_runs_on(monkeypatch):
    def refuse(pid, policy, param):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    task, seen = _policy_seen_by_body(20)
    assert task.wait_realtime_result() == "not real-time (PermissionError: [Errno 1] Operation not permitted)"
    assert seen[0] == os.SCHED_OTHER


def test_realtime_priority_out_of_range_is_refused():
    with pytest.raises(ValueError, match="0 \\(off\\) to 99"):
        PeriodicTask(lambda: None, 0.1, realtime_priority=100)
