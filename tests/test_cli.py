"""The ``panodock`` umbrella: --help on every subcommand; bad arguments give one line and exit 2."""

from __future__ import annotations

import argparse

import pytest

from panodock.harness.cli import build_parser, main


def _commands(parser: argparse.ArgumentParser, prefix=()):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield prefix + (name,)
                yield from _commands(sub, prefix + (name,))


COMMANDS = sorted(set(_commands(build_parser())))


def test_the_expected_commands_exist():
    names = {c[0] for c in COMMANDS}
    assert {"params", "keygen", "dialect", "bench", "sim", "air"} <= names
    assert ("sim", "vehicle") in COMMANDS and ("params", "set") in COMMANDS
    # the model targets are named by module path strings: a stale one would drop its command
    assert {("ground",), ("train", "detector"), ("train", "distance"), ("eval", "detector"), ("eval", "distance"),
            ("eval", "localization"), ("export", "onnx")} <= set(COMMANDS)


@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_every_subcommand_has_help(command, capsys):
    with pytest.raises(SystemExit) as done:
        main([*command, "--help"])
    assert done.value.code == 0
    assert "usage:" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["nope"], ["params", "set", "--unit", "air"], ["bench", "warp"],
                                  ["sim", "--seed", "x"], ["params", "list", "--unit", "moon"]])
def test_bad_arguments_exit_2_with_one_line(argv, capsys):
    with pytest.raises(SystemExit) as done:
        main(argv)
    assert done.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("panodock") and "error:" in err[0]


def test_user_errors_are_one_line(tmp_path, capsys):
    assert main(["params", "set", "--unit", "air", "--file", str(tmp_path / "a.json"), "PDA_R_SCAN", "99"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["panodock params: error: PDA_R_SCAN: 99 outside the allowed range [0.5, 12] m"]
    assert main(["sim", "--scenario", str(tmp_path / "none.json")]) == 2
    assert "no such scenario" in capsys.readouterr().err


def test_record_saves_timestamped_frames_from_a_video(tmp_path, capsys):
    import json

    import cv2
    import numpy as np

    video = tmp_path / "pad.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 64))
    for k in range(12):
        writer.write(np.full((64, 64, 3), k * 20, np.uint8))
    writer.release()
    assert main(["record", "--source", str(video), "--out", str(tmp_path / "rec"), "--every", "3"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 4
    assert summary["first_t"] == 0.0 and abs(summary["last_t"] - 0.9) < 1e-6


def test_air_refuses_a_real_time_priority_out_of_range(tmp_path, capsys):
    from air.cli import main as air_main
    from panodock.signing import write_new_key

    write_new_key(tmp_path / "pad.key")
    argv = ["--key", str(tmp_path / "pad.key"), "--params", str(tmp_path / "air.json"), "--log",
            str(tmp_path / "events.jsonl"), "--rt-priority", "100"]
    assert air_main(argv) == 2
    assert capsys.readouterr().err.strip() == "panodock air: error: --rt-priority must be 0 (off) to 99, got 100"
