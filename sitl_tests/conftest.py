"""Closed-loop tests over real sockets.

By default the air unit flies the simulated PX4 in lockstep (simulated time).

``PANODOCK_FCU=px4-sitl`` flies every scenario test against a fresh real PX4 SITL per flight (SIH,
:mod:`panodock.harness.sim.real_px4`), two flights at a time on instances 11 and 12, judged from SIH's
ground truth; the scenario's battery and pilot hooks act through PX4's own battery and its GCS link.
The scenario flights are all submitted when the first is asked for, so two run while the tests wait.

``PANODOCK_FCU_URL`` (e.g. ``udpin:0.0.0.0:14540``) flies another running MAVLink vehicle instead,
one flight at a time, in real time; tests that need simulator hooks (the pilot's RC switch, the
battery) are skipped with the reason.
"""

from __future__ import annotations

import os

import pytest

from panodock.harness.sim.real_px4 import TOUCHDOWN_TOLERANCE_M

FCU = os.environ.get("PANODOCK_FCU") or None
FCU_URL = os.environ.get("PANODOCK_FCU_URL") or None
REAL_PX4 = FCU == "px4-sitl"
if FCU not in (None, "px4-sitl"):
    raise pytest.UsageError(f"PANODOCK_FCU must be px4-sitl, got {FCU!r}")
# On a real PX4 "on the pad / on the spot" is judged within this distance of the truth (see there).
REAL_PX4_TOUCHDOWN_TOLERANCE_M = TOUCHDOWN_TOLERANCE_M


@pytest.fixture(scope="session")
def fcu_url() -> str | None:
    """Another running vehicle's url (PANODOCK_FCU_URL); with PANODOCK_FCU=px4-sitl, "px4-sitl"."""
    return "px4-sitl" if REAL_PX4 else FCU_URL


@pytest.fixture(scope="session", autouse=True)
def real_time_priority():
    """Real PX4 flies in real time: this process and its children (PX4, the flight workers, the
    air-unit process) run before batch work where allowed (see real_px4.run_before_batch_work)."""
    if REAL_PX4:
        from panodock.harness.sim.real_px4 import run_before_batch_work

        run_before_batch_work()
    yield


@pytest.fixture(scope="session")
def px4_pool(real_time_priority):
    if not REAL_PX4:
        yield None
        return
    from panodock.harness.sim.real_px4 import FlightPool

    pool = FlightPool()
    yield pool
    pool.close()


def _keep_flight_log(name, options, result) -> None:
    """With ``PANODOCK_FLIGHT_LOGS=DIR``, each flight's result, event log and true track as JSON there."""
    folder = os.environ.get("PANODOCK_FLIGHT_LOGS")
    if not folder:
        return
    import json
    from pathlib import Path

    path = Path(folder) / f"{name}-seed{options.seed}-{options.perception}-{options.detector}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    track = result.track
    body = result.to_json() | {"events": result.events,
                               "track": [[round(t, 2), [round(x, 3) for x in v], s]
                                         for t, v, s in zip(track.t, track.vehicle, track.state)]}
    path.write_text(json.dumps(body, default=str, indent=1))


@pytest.fixture
def fly(fcu_url, px4_pool):
    """``fly(name, options)``: the SimResult of the built-in scenario ``name`` with ``options`` (a
    RunOptions; on a real PX4 its instance and real time are the pool's)."""
    from panodock.harness.sim.closed_loop import run_scenario
    from panodock.harness.sim.scenario import load_scenario

    def run(name, options):
        if px4_pool is None:
            result = run_scenario(load_scenario(name), options)
        else:
            result = px4_pool.submit(name, options).result()
        _keep_flight_log(name, options, result)
        return result

    return run

