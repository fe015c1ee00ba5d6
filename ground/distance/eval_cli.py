"""Score a trained distance model (and the geometric height prior) on recordings of a data set.

    panodock eval distance --dataset DATA [--model M.json] [--recording rec0007]

Prints MAE, MedAE, MaxErr, explained variance and near/far accuracy at 3 m for the model and for
the height-prior estimate on the same boxes. Default model: the one that ships; default
recordings: the test split.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

from panodock.errors import CliError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dataset", type=Path, required=True, help="data set folder (panodock synth layout)")
    p.add_argument("--model", type=Path, default=None, help="distance model .json (default: the shipped one)")
    p.add_argument("--recording", action="append", default=None,
                   help="recording(s) to score (repeatable; default: every test-split recording)")
    p.add_argument("--person-height", type=float, default=1.72, help="height prior of the geometric estimate (m)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from ground.distance.geometric import HeightPriorEstimator
    from ground.distance.model import DEFAULT_MODEL, DistanceModel, DistanceModelError
    from ground.distance.training import SAFE_RANGE_M, regression_metrics
    from ground.distance.training_data import load_dataset

    try:
        model = DistanceModel.load(args.model or DEFAULT_MODEL)
        data = load_dataset(args.dataset)
    except (DistanceModelError, FileNotFoundError, ValueError) as exc:
        raise CliError(str(exc)) from None
    wanted = args.recording or sorted(r for r, s in data.setups.items() if s.split == "test")
    unknown = sorted(set(wanted) - set(data.setups))
    if not wanted or unknown:
        raise CliError(f"no such recording(s) {unknown or wanted}; have {sorted(data.setups)}")
    test = data.subset(np.isin(data.recordings, wanted))
    pred = model.predict_features(test.features(model.feature_set))
    geo = np.zeros(len(test))
    for rec, setup in test.setups.items():
        sel = test.recordings == rec
        geo[sel] = HeightPriorEstimator(args.person_height, setup.camera_height_m).predict(test.boxes[sel], setup.camera)
    rows = {model.name: regression_metrics(test.distances, pred),
            f"height prior (H = {args.person_height:.2f} m)": regression_metrics(test.distances, geo)}
    if args.json:
        print(json.dumps({"recordings": wanted, "rows": {k: asdict(v) for k, v in rows.items()}}, indent=1))
        return 0
    print(f"recordings {', '.join(wanted)}: {len(test)} boxes")
    print(f"| Estimator | MAE | MedAE | MaxErr | ExpVar | near/far @ {SAFE_RANGE_M:g} m |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    for name, m in rows.items():
        print(f"| {name} | {m.mae:.3f} | {m.medae:.3f} | {m.maxerr:.3f} | {m.expvar:.3f} | {100 * m.safe_accuracy:.1f} % |")
    return 0
