"""Distance tables from a generated synthetic set train a model whose held-out MAE is reported."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ground.distance.model import DistanceModel
from ground.distance.training import regression_metrics
from ground.distance.training_data import default_holdout, load_dataset
from ground.synth.generate import SynthConfig, generate
from panodock.harness.cli import main as panodock_main


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("distset")
    generate(SynthConfig(frames=90, seed=5, recordings=3, test_recordings=1, size=(320, 320), fps=2.0,
                         people=(2, 3)), root)
    return root


def test_metrics_match_their_definitions():
    m = regression_metrics(np.array([1.0, 2.0, 4.0, 5.0]), np.array([1.5, 2.0, 2.0, 5.0]))
    assert (m.mae, m.medae, m.maxerr) == (0.625, 0.25, 2.0)
    assert m.safe_accuracy == 0.75  # 4 m predicted as 2 m: near/far wrong at 3 m
    truth = np.array([1.0, 2.0, 3.0])
    assert regression_metrics(truth, truth + 1.0).expvar == pytest.approx(1.0)  # a constant offset explains all
    with pytest.raises(ValueError):
        regression_metrics(np.zeros(2), np.zeros(3))


def test_dataset_reads_boxes_in_pixels_with_each_recordings_calibration(dataset):
    data = load_dataset(dataset)
    assert sorted(data.setups) == ["rec0000", "rec0001", "rec0002"]
    assert default_holdout(data) == "rec0002"
    assert data.boxes.shape == (len(data), 4) and np.all(data.boxes[:, 2] > data.boxes[:, 0])
    assert data.features("paper").shape == (len(data), 4) and data.features("fisheye").shape == (len(data), 6)
    train, held = data.split_holdout("rec0002")
    assert set(held.recordings) == {"rec0002"} and "rec0002" not in set(train.recordings)
    with pytest.raises(ValueError, match="not in the set"):
        data.split_holdout("rec9999")


def test_train_cli_prints_table_trainedxgb_and_reports_held_out_mae(dataset, tmp_path, capsys):
    report = tmp_path / "report.json"
    code = panodock_main(["train", "distance", "--dataset", str(dataset), "--search-iter", "2", "--folds", "2",
                          "--out-dir", str(tmp_path / "models"), "--report", str(report), "--threads", "1"])
    out = capsys.readouterr().out
    assert code == 0
    assert "| Hyperparameters (paper features) | MAE | MedAE | MaxErr | ExpVar |" in out
    assert "| Hyperparameters (fisheye features) | MAE | MedAE | MaxErr | ExpVar |" in out
    body = json.loads(report.read_text())
    assert body["holdout"] == "rec0002" and body["train_recordings"] == ["rec0000", "rec0001"]
    rows = {(r["feature_set"], r["hyperparameters"]): r for r in body["rows"]}
    assert set(rows) == {(fs, h) for fs in ("paper", "fisheye")
                         for h in ("XGBoost defaults", "paper's tuned", "our search")} | {("fisheye", "H = 1.72 m")}
    tuned = rows[("fisheye", "paper's tuned")]
    with capsys.disabled():
        print(f"\nheld-out MAE (fisheye features, paper's tuned): {tuned['mae']:.3f} m over {tuned['count']} boxes")
    assert math.isfinite(tuned["mae"]) and 0 < tuned["mae"] < 1.5 and tuned["count"] == body["holdout_examples"]
    model = DistanceModel.load(tmp_path / "models" / "distance_fisheye.json")
    assert model.meta.metrics["mae"] == pytest.approx(tuned["mae"])
    assert model.meta.training["recordings"] == ["rec0000", "rec0001"] and model.meta.hyperparameters["max_depth"] == 3
    capsys.readouterr()
    code = panodock_main(["eval", "distance", "--dataset", str(dataset), "--model",
                          str(tmp_path / "models" / "distance_fisheye.json"), "--json"])
    scored = json.loads(capsys.readouterr().out)
    assert code == 0 and scored["recordings"] == ["rec0002"]
    assert scored["rows"]["XGBoost (fisheye features)"]["mae"] == pytest.approx(tuned["mae"], rel=1e-5)
