"""Train the XGBoost distance regressor (paper's features and fisheye features) and compare estimators.

    panodock train distance --dataset DATA --out-dir ground/distance/models

Reads ``DATA/distances/*.csv`` and ``DATA/recordings/*.json``, holds one recording out (default: the
first of the test split), runs a randomized hyperparameter search with folds grouped by recording
on the rest, and prints the paper's Table "trainedxgb" (XGBoost defaults, the paper's tuned
hyperparameters, our search) for each feature set, then every estimator, the geometric height prior
included, on the held-out recording. Writes one model per feature set (XGBoost JSON and its
``.meta.json`` sidecar) trained on every recording but the held-out one.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

from panodock.errors import CliError

CHOICES = ("xgboost", "paper", "search")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dataset", type=Path, required=True, help="data set folder (panodock synth layout)")
    p.add_argument("--holdout", default=None, help="recording to hold out (default: first test recording)")
    p.add_argument("--features", choices=("paper", "fisheye", "both"), default="both",
                   help="feature set(s) to train (default both)")
    p.add_argument("--search-iter", type=int, default=20,
                   help="RandomizedSearchCV iterations per feature set (0 = no search; default 20)")
    p.add_argument("--folds", type=int, default=5, help="grouped cross-validation folds (default 5)")
    p.add_argument("--params", choices=CHOICES, default="paper",
                   help="hyperparameters of the saved models: XGBoost's defaults, the paper's tuned ones "
                        "(default) or the best of our search")
    p.add_argument("--person-height", type=float, default=1.72, help="height prior of the geometric estimate (m)")
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--threads", type=int, default=2, help="XGBoost threads")
    p.add_argument("--out-dir", type=Path, default=None, help="write distance_<features>.json models here")
    p.add_argument("--report", type=Path, default=None, help="write the comparison as JSON here")
    p.add_argument("--figure", type=Path, default=None, help="write predicted-vs-true scatter plots here (PNG)")


def run(args: argparse.Namespace) -> int:
    from ground.distance.figures import plot_predictions
    from ground.distance.training import compare, comparison_table, trainedxgb_table
    from ground.distance.training_data import default_holdout, load_dataset

    if args.search_iter < 0 or args.folds < 2:
        raise CliError("--search-iter must be >= 0 and --folds >= 2")
    if args.params == "search" and args.search_iter == 0:
        raise CliError("--params search needs --search-iter > 0")
    try:
        data = load_dataset(args.dataset)
        holdout = args.holdout or default_holdout(data)
        feature_sets = ("paper", "fisheye") if args.features == "both" else (args.features,)
        result = compare(data, holdout, feature_sets=feature_sets, iterations=args.search_iter, folds=args.folds,
                         seed=args.seed, threads=args.threads, person_height_m=args.person_height)
    except (FileNotFoundError, ValueError) as exc:
        raise CliError(str(exc)) from None
    print(f"held-out recording {holdout}: {result.truth.size} boxes; trained on "
          f"{result.train_examples} boxes of {len(result.train_recordings)} recordings")
    for fs in feature_sets:
        found = result.searches.get(fs)
        if found is not None:
            print(f"\n{fs} features: grouped {found.folds}-fold CV MAE, our search {found.best_cv_mae:.3f} m, "
                  f"paper's tuned {found.paper_cv_mae:.3f} m; best {found.best_params}")
        print("\n" + trainedxgb_table(result, fs))
    print("\nAll estimators on the held-out recording:\n" + comparison_table(result))
    label = {"xgboost": "XGBoost defaults", "paper": "paper's tuned", "search": "our search"}[args.params]
    if args.out_dir is not None:
        for fs in feature_sets:
            model = result.models[f"{fs}/{label}"]
            row = next(r for r in result.rows if r.feature_set == fs and r.hyperparameters == label)
            model = model.with_metrics({"holdout": holdout, **asdict(row.metrics)})
            path = model.save(args.out_dir / f"distance_{fs}.json")
            print(f"wrote {path} (+ {path.stem}.meta.json)")
    if args.report is not None:
        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(json.dumps(result.to_dict(), indent=1) + "\n")
    if args.figure is not None:
        shown = {f"XGBoost {fs}": result.predictions[f"{fs}/{label}"] for fs in feature_sets}
        shown["height prior"] = result.predictions["height prior"]
        plot_predictions(result.truth, shown, args.figure, title=f"held-out recording {holdout}")
        print(f"wrote {args.figure}")
    return 0
