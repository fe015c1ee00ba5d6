"""The air unit imports and flies with torch, OpenCV and the other ground-only packages absent, and
as deployed (PYTHONOPTIMIZE=2: no docstrings, no asserts)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

BLOCKED = ("torch", "cv2", "xgboost", "sklearn", "onnxruntime", "matplotlib", "pycocotools")


@pytest.mark.parametrize("optimize", ["0", "2"])
def test_air_unit_runs_without_ground_packages(optimize):
    script = textwrap.dedent(f"""
        import sys
        for name in {BLOCKED!r}:
            sys.modules[name] = None  # any import of these now raises ImportError
        import air.cli, air.companion, air.mission, air.landing_optimizer, air.vehicle, air.pad_feed
        from air.mission import Mission
        from panodock.harness.sim.lockstep_loop import run_lockstep
        from panodock.harness.sim.scenario import load_scenario
        result = run_lockstep(load_scenario("person_stays"), seed=0, mission_factory=Mission)
        beyond = [v for v in result.violations if not v.startswith("takeoff_near_person")]  # known finding
        if result.outcome != "landed" or beyond:
            raise SystemExit(f"bad flight: {{result}}")
        loaded = sorted(n for n in {BLOCKED!r} if sys.modules.get(n) is not None)
        print("ok", loaded)
    """)
    env = {**os.environ, "PYTHONOPTIMIZE": optimize}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=180, env=env)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok []"
    cli = subprocess.run([sys.executable, "-c", "import sys\n" + "".join(
        f"sys.modules[{n!r}] = None\n" for n in BLOCKED) + "from air.cli import main\nmain(['--help'])"],
        capture_output=True, text=True, timeout=60, env=env)
    assert cli.returncode == 0 and "--fcu" in cli.stdout
