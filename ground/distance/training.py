"""Training and comparing distance estimators on recordings, one recording held out.

The paper's protocol (its Section 4.4): a randomized hyperparameter search with cross-validation on
the training recordings (here the folds are whole recordings, so a fold never validates on frames of
a recording it trained on), then default and tuned models scored on one held-out recording with
MAE, MedAE, MaxErr and explained variance. Beyond it, the same held-out recording scores the
rotation-invariant fisheye features and the geometric height-prior estimate.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ground.distance.features import FEATURE_SETS, FISHEYE, PAPER
from ground.distance.geometric import DEFAULT_PERSON_HEIGHT_M, HeightPriorEstimator
from ground.distance.model import PAPER_HYPERPARAMETERS, DistanceMeta, DistanceModel
from ground.distance.training_data import DistanceSet

#: Near/far threshold (m) for the safe/unsafe accuracy column: the paper's scan radius r_s.
SAFE_RANGE_M = 3.0

SEARCH_SPACE: dict[str, Sequence[float | int]] = {
    "max_depth": (2, 3, 4, 5, 6, 8),
    "learning_rate": (0.01, 0.02, 0.05, 0.1, 0.2, 0.3),
    "n_estimators": (100, 200, 300, 500, 800),
    "colsample_bytree": (0.5, 0.6, 0.8, 1.0),
    "colsample_bylevel": (0.5, 0.6, 0.8, 1.0),
    "subsample": (0.5, 0.6, 0.8, 1.0),
    "min_child_weight": (1, 3, 5, 10),
}


@dataclass(frozen=True)
class RegressionMetrics:
    """The paper's four metrics plus how often near/far (at :data:`SAFE_RANGE_M`) comes out right."""

    mae: float
    medae: float
    maxerr: float
    expvar: float
    safe_accuracy: float
    count: int

    def row(self) -> tuple[float, float, float, float, float]:
        return (self.mae, self.medae, self.maxerr, self.expvar, self.safe_accuracy)


def regression_metrics(truth: NDArray[np.float64], predicted: NDArray[np.float64]) -> RegressionMetrics:
    """MAE, MedAE, MaxErr, ExpVar (scikit-learn's definitions) and near/far accuracy."""
    from sklearn.metrics import explained_variance_score, max_error, mean_absolute_error, median_absolute_error

    y, p = np.asarray(truth, dtype=float), np.asarray(predicted, dtype=float)
    if y.shape != p.shape or y.size == 0:
        raise ValueError(f"need equally long non-empty truth and predictions, got {y.shape} and {p.shape}")
    return RegressionMetrics(float(mean_absolute_error(y, p)), float(median_absolute_error(y, p)),
                             float(max_error(y, p)), float(explained_variance_score(y, p)),
                             float(np.mean((y <= SAFE_RANGE_M) == (p <= SAFE_RANGE_M))), int(y.size))


def _regressor(params: Mapping[str, Any], seed: int, threads: int) -> Any:
    import xgboost as xgb

    return xgb.XGBRegressor(**dict(params), random_state=seed, n_jobs=threads, tree_method="hist")


def fit_model(data: DistanceSet, feature_set: str, params: Mapping[str, Any], *, seed: int = 0,
              threads: int = 2, training: Mapping[str, Any] | None = None) -> DistanceModel:
    """An XGBoost regressor on ``feature_set`` of all of ``data``."""
    reg = _regressor(params, seed, threads)
    reg.fit(data.features(feature_set).astype(np.float32), data.distances)
    any_cam = next(iter(data.setups.values())).camera
    meta = DistanceMeta(
        feature_set, FEATURE_SETS[feature_set], (any_cam.width, any_cam.height), dict(params),
        {rec: s.camera.to_dict() for rec, s in sorted(data.setups.items())},
        {"recordings": sorted(data.setups), "examples": len(data), "seed": seed, **dict(training or {})})
    return DistanceModel(reg.get_booster(), meta)


@dataclass(frozen=True)
class SearchResult:
    best_params: dict[str, float | int]
    best_cv_mae: float
    paper_cv_mae: float
    folds: int
    iterations: int


def search(data: DistanceSet, feature_set: str, *, iterations: int = 20, folds: int = 5, seed: int = 0,
           threads: int = 2) -> SearchResult:
    """RandomizedSearchCV over :data:`SEARCH_SPACE`, folds grouped by recording (MAE scoring)."""
    from sklearn.model_selection import GroupKFold, RandomizedSearchCV, cross_val_score

    groups = data.recordings
    n_groups = len(np.unique(groups))
    if n_groups < 2:
        raise ValueError("a grouped search needs at least two training recordings")
    k = min(folds, n_groups)
    x = data.features(feature_set).astype(np.float32)
    cv = GroupKFold(n_splits=k)
    searcher = RandomizedSearchCV(_regressor({}, seed, threads), dict(SEARCH_SPACE), n_iter=iterations, cv=cv,
                                  scoring="neg_mean_absolute_error", random_state=seed, n_jobs=1, refit=False)
    searcher.fit(x, data.distances, groups=groups)
    paper = cross_val_score(_regressor(PAPER_HYPERPARAMETERS, seed, threads), x, data.distances, groups=groups,
                            cv=cv, scoring="neg_mean_absolute_error")
    best = {key: (int(v) if isinstance(v, (int, np.integer)) else float(v))
            for key, v in searcher.best_params_.items()}
    return SearchResult(best, float(-searcher.best_score_), float(-paper.mean()), k, iterations)


@dataclass
class ComparisonRow:
    method: str
    feature_set: str
    hyperparameters: str
    metrics: RegressionMetrics


@dataclass
class Comparison:
    """Every estimator scored on the same held-out recording."""

    holdout: str
    train_recordings: list[str]
    train_examples: int
    rows: list[ComparisonRow] = field(default_factory=list)
    searches: dict[str, SearchResult] = field(default_factory=dict)
    models: dict[str, DistanceModel] = field(default_factory=dict)
    predictions: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    truth: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    def to_dict(self) -> dict[str, Any]:
        return {
            "holdout": self.holdout, "train_recordings": self.train_recordings,
            "train_examples": self.train_examples, "holdout_examples": int(self.truth.size),
            "rows": [{"method": r.method, "feature_set": r.feature_set, "hyperparameters": r.hyperparameters,
                      **asdict(r.metrics)} for r in self.rows],
            "searches": {k: asdict(v) for k, v in self.searches.items()},
        }


def compare(data: DistanceSet, holdout: str, *, feature_sets: Sequence[str] = (PAPER, FISHEYE),
            iterations: int = 20, folds: int = 5, seed: int = 0, threads: int = 2,
            person_height_m: float = DEFAULT_PERSON_HEIGHT_M) -> Comparison:
    """Default / paper-tuned / searched XGBoost per feature set, and the height prior, on ``holdout``."""
    train, test = data.split_holdout(holdout)
    result = Comparison(holdout, sorted(train.setups), len(train), truth=test.distances)
    for fs in feature_sets:
        found = search(train, fs, iterations=iterations, folds=folds, seed=seed, threads=threads) if iterations else None
        variants: list[tuple[str, Mapping[str, Any]]] = [("XGBoost defaults", {}), ("paper's tuned", PAPER_HYPERPARAMETERS)]
        if found is not None:
            result.searches[fs] = found
            variants.append(("our search", found.best_params))
        for label, params in variants:
            model = fit_model(train, fs, params, seed=seed, threads=threads,
                              training={"holdout": holdout, "hyperparameters_from": label})
            pred = model.predict_features(test.features(fs))
            key = f"{fs}/{label}"
            result.models[key] = model
            result.predictions[key] = pred
            result.rows.append(ComparisonRow("XGBoost", fs, label, regression_metrics(test.distances, pred)))
    geo_pred = np.zeros(len(test))
    for rec, setup in test.setups.items():
        sel = test.recordings == rec
        est = HeightPriorEstimator(person_height_m, setup.camera_height_m)
        geo_pred[sel] = est.predict(test.boxes[sel], setup.camera)
    result.predictions["height prior"] = geo_pred
    result.rows.append(ComparisonRow("height prior", "fisheye", f"H = {person_height_m:.2f} m",
                                     regression_metrics(test.distances, geo_pred)))
    return result


def trainedxgb_table(comparison: Comparison, feature_set: str = PAPER) -> str:
    """The paper's Table "trainedxgb" for one feature set (Markdown)."""
    lines = [f"| Hyperparameters ({feature_set} features) | MAE | MedAE | MaxErr | ExpVar |",
             "| --- | ---: | ---: | ---: | ---: |"]
    for r in comparison.rows:
        if r.method == "XGBoost" and r.feature_set == feature_set:
            m = r.metrics
            lines.append(f"| {r.hyperparameters} | {m.mae:.3f} | {m.medae:.3f} | {m.maxerr:.3f} | {m.expvar:.3f} |")
    return "\n".join(lines)


def comparison_table(comparison: Comparison) -> str:
    """Every estimator on the held-out recording (Markdown), with near/far accuracy at r_s."""
    lines = [f"| Estimator | Features | Hyperparameters | MAE | MedAE | MaxErr | ExpVar | near/far @ {SAFE_RANGE_M:g} m |",
             "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: |"]
    for r in comparison.rows:
        m = r.metrics
        lines.append(f"| {r.method} | {r.feature_set} | {r.hyperparameters} | {m.mae:.3f} | {m.medae:.3f} | "
                     f"{m.maxerr:.3f} | {m.expvar:.3f} | {100 * m.safe_accuracy:.1f} % |")
    return "\n".join(lines)
