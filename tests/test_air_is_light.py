"""The air unit imports and flies with torch, OpenCV and the other ground-only packages absent."""

from __future__ import annotations

import subprocess
import sys
import textwrap

BLOCKED = ("torch", "cv2", "xgboost", "sklearn", "onnxruntime", "matplotlib", "pycocotools")


def test_air_unit_runs_without_ground_packages():
    script = textwrap.dedent(f"""
        import sys
        for name in {BLOCKED!r}:
            sys.modules[name] = None  # any import of these now raises ImportError
        import air.cli, air.companion, air.mission, air.landing_optimizer, air.vehicle, air.pad_feed
        from air.mission import Mission
        from panodock.sim.lockstep_loop import run_lockstep
        from panodock.sim.scenario import load_scenario
        result = run_lockstep(load_scenario("person_stays"), seed=0, mission_factory=Mission)
        assert result.outcome == "landed" and result.violations == [], result
        loaded = sorted(n for n in {BLOCKED!r} if sys.modules.get(n) is not None)
        print("ok", loaded)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok []"
    cli = subprocess.run([sys.executable, "-c", "import sys\n" + "".join(
        f"sys.modules[{n!r}] = None\n" for n in BLOCKED) + "from air.cli import main\nmain(['--help'])"],
        capture_output=True, text=True, timeout=60)
    assert cli.returncode == 0 and "--fcu" in cli.stdout
