"""Every mistake a user can make on a command line: one line on stderr, exit 2, never a traceback.

The table runs the CLIs in process (an exception would fail the test); the air-only install (no
OpenCV, torch, tqdm, matplotlib) runs in a subprocess with those packages blocked.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from air import cli as air_cli
from ground import cli as ground_cli
from panodock.harness.cli import main

BAD = "udpout:127.0.0.1:99999"


def _table(tmp):
    corrupt = tmp / "corrupt.json"
    corrupt.write_text('{"format": "panodock-params/1", "unit"')
    folder = tmp / "folder.json"
    folder.mkdir(exist_ok=True)
    nokey = ["--key", str(tmp / "missing.key")]
    return [
        # panodock sim
        (main, ["sim", "--alpha", "-3"]), (main, ["sim", "--alpha", "nan"]), (main, ["sim", "--monte-carlo", "0"]),
        (main, ["sim", "--monte-carlo", "-1"]), (main, ["sim", "--monte-carlo", "x"]), (main, ["sim", "--seed", "x"]),
        (main, ["sim", "--scenario", str(tmp / "none.json")]), (main, ["sim", "--workers", "-2"]),
        (main, ["sim", "--perception", "psychic"]), (main, ["sim", "--bogus"]),
        # panodock params
        (main, ["params", "get", "PDA_NOPE"]), (main, ["params", "get", "XYZ_R_SCAN"]),
        (main, ["params", "get", "--file", str(corrupt), "PDA_R_SCAN"]),
        (main, ["params", "list", "--unit", "air", "--file", str(corrupt)]),
        (main, ["params", "set", "--file", str(folder), "PDA_R_SCAN", "4"]),
        (main, ["params", "set", "--file", "/proc/panodock-x.json", "PDA_R_SCAN", "4"]),
        (main, ["params", "set", "--file", str(tmp / "a.json"), "PDA_R_SCAN", "99"]),
        (main, ["params", "set", "--file", str(tmp / "a.json"), "PDA_R_SEARCH", "5"]),
        (main, ["params", "set", "--file", str(tmp / "a.json"), "PDA_OFFB_RETRY", "2.5"]),
        (main, ["params", "set", "--file", str(tmp / "a.json"), "PDA_R_SCAN", "four"]),
        (main, ["params", "set", "--unit", "ground", "--file", str(tmp / "a.json"), "PDA_R_SCAN", "4"]),
        (main, ["params", "list", "--unit", "moon"]), (main, ["params", "set", "--unit", "air"]),
        # panodock air / panodock-air
        (main, ["air", "--params", str(corrupt)]),
        (air_cli.main, ["--params", str(tmp / "a.json"), *nokey]),
        (air_cli.main, ["--params", str(tmp / "a.json"), "--rt-priority", "200", *nokey]),
        (air_cli.main, ["--status-period"]),
        # panodock ground / panodock-ground
        (ground_cli.main, ["--params", str(tmp / "g.json"), "--link", BAD]),
        (ground_cli.main, ["--params", str(tmp / "g.json"), "--weights", str(tmp / "missing.onnx")]),
        (ground_cli.main, ["--params", str(tmp / "g.json"), "--link", "udpout:127.0.0.1:14600"]),  # no key
        (ground_cli.main, ["--params", str(tmp / "g.json"), "--set", "PDG_NOPE=1"]),
        (ground_cli.main, ["--params", str(tmp / "g.json"), "--set", "PDG_RANGE"]),
        (ground_cli.main, ["--params", str(tmp / "g.json"), "--mqtt", "mqtt://127.0.0.1:1", "--link", "none"]),
        (ground_cli.main, ["--params", str(tmp / "g.json"), "--link", "none", "--size", "wide"]),
        (ground_cli.main, ["--params", str(corrupt)]),
        (main, ["ground", "--backend", "quantum"]),
        # synth, bench, keygen, log, the umbrella
        (main, ["synth", "--frames", "3"]), (main, ["synth", "--out", str(tmp / "s"), "--frames", "x"]),
        (main, ["bench", "warp"]), (main, ["bench"]),
        (main, ["keygen"]), (main, ["keygen", "--out", str(folder)]),
        (main, ["log", "summary", str(tmp / "none.jsonl")]), (main, ["log"]),
        (main, ["nope"]), (main, []),
    ]


def test_every_bad_argument_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path))  # default parameter files land here, not in the user's
    table = _table(tmp_path)
    assert len(table) >= 30
    failures = []
    for entry, argv in table:
        try:
            code = entry(argv)
        except SystemExit as done:
            code = done.code
        err = capsys.readouterr().err.strip().splitlines()
        if code != 2 or len(err) != 1 or "error" not in err[0] or "Traceback" in err[0]:
            failures.append((argv, code, err))
    assert not failures, "\n".join(f"{argv}: exit {code}: {err}" for argv, code, err in failures)
    print(f"{len(table)} bad-argument cases")


def test_reads_never_move_a_corrupt_file(tmp_path, capsys):
    corrupt = tmp_path / "corrupt.json"
    corrupt.write_text("{not json")
    assert main(["params", "get", "--file", str(corrupt), "PDA_R_SCAN"]) == 2
    assert str(corrupt) in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["corrupt.json"] and corrupt.read_text() == "{not json"


def test_params_get_finds_the_unit_and_set_says_when_it_applies(tmp_path, capsys):
    path = tmp_path / "g.json"
    assert main(["params", "get", "--file", str(path), "PDG_RANGE"]) == 0
    assert capsys.readouterr().out.strip() == "6.0"
    assert main(["params", "set", "--file", str(path), "PDG_SYSID", "201"]) == 0
    assert "takes effect after a restart" in capsys.readouterr().out
    assert main(["params", "set", "--file", str(path), "PDG_RANGE", "7"]) == 0
    assert "applies it at once" in capsys.readouterr().out
    assert main(["params", "set", "--file", str(tmp_path / "a.json"), "PDA_ALPHA", "2"]) == 0
    assert "takes effect after a restart" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["--version"]])
def test_version_on_every_command(argv, capsys):
    for entry in (main, air_cli.main, ground_cli.main):
        with pytest.raises(SystemExit) as done:
            entry(argv)
        assert done.value.code == 0
    out = capsys.readouterr().out.split("\n")
    assert [line.split()[0] for line in out if line] == ["panodock", "panodock-air", "panodock-ground"]


BLOCKED = ("torch", "cv2", "tqdm", "xgboost", "sklearn", "onnxruntime", "matplotlib", "pycocotools")


@pytest.mark.parametrize("argv, extra", [(["ground", "--link", "none"], "ground"),
                                         (["synth", "--out", "OUT", "--frames", "2"], "ground"),
                                         (["sim", "--plot", "OUT.png"], "sim")])
def test_the_air_only_install_says_what_to_install(argv, extra, tmp_path):
    argv = [a.replace("OUT", str(tmp_path / "out")) for a in argv]
    script = "import sys\n" + "".join(f"sys.modules[{n!r}] = None\n" for n in BLOCKED) + textwrap.dedent(f"""
        from panodock.harness.cli import main
        sys.exit(main({argv!r}))
    """)
    env = {**os.environ, "HOME": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, env=env)
    err = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(err) == 1 and "Traceback" not in done.stderr, done.stderr
    assert f"install '.[{extra}]' for this" in err[0]
