"""``panodock eval localization``: on a generated recording and on hand-written trajectory files."""

from __future__ import annotations

import json

import pytest

from ground.synth.generate import SynthConfig, generate
from panodock.harness.cli import main as panodock_main


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("locset")
    generate(SynthConfig(frames=40, seed=11, recordings=2, test_recordings=1, size=(320, 320), fps=2.0,
                         people=(2, 2)), root)
    return root


def test_dataset_mode_scores_the_held_out_recording_and_plots_it(dataset, tmp_path, capsys):
    figure = tmp_path / "vislocal.png"
    pred_csv = tmp_path / "pred.csv"
    code = panodock_main(["eval", "localization", "--dataset", str(dataset), "--json", "--figure", str(figure),
                          "--write-predicted", str(pred_csv)])
    body = json.loads(capsys.readouterr().out)
    assert code == 0 and list(body) == ["rec0001"]
    labelled = json.loads((dataset / "annotations" / "test.json").read_text())["annotations"]
    rep = body["rec0001"]
    assert rep["overall"]["frames"] == len(labelled)  # every labelled box scored, by its track id
    assert rep["overall"]["frames"] + rep["overall"]["missed"] == 2 * 20  # 2 people x 20 frames
    assert rep["unmatched_predictions"] == 0
    assert 0 < rep["overall"]["ape"] < 1.5 and rep["overall"]["cossim"] > 0.95
    assert figure.stat().st_size > 10_000 and pred_csv.read_text().startswith("t,id,x,y")


def test_predicted_and_truth_files_are_compared_by_nearest_person(tmp_path, capsys):
    truth = tmp_path / "truth.csv"
    truth.write_text("t,id,x,y\n0,1,2.0,0.0\n1,1,3.0,0.0\n2,1,4.0,0.0\n")
    pred = tmp_path / "pred.csv"
    pred.write_text("time,track,north,east\n0,7,2.0,0.5\n2,7,4.0,-0.5\n")  # frame at t=1 missed
    code = panodock_main(["eval", "localization", "--predicted", str(pred), "--truth", str(truth), "--json"])
    body = json.loads(capsys.readouterr().out)["pred.csv"]
    assert code == 0 and body["overall"]["ape"] == pytest.approx(0.5) and body["overall"]["frames"] == 2
    assert body["tracks"][0]["missed"] == 0  # only the predicted times are frames here
    assert panodock_main(["eval", "localization"]) == 2
