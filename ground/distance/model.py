"""The trained distance regressor: an XGBoost model in XGBoost's JSON format plus a metadata sidecar.

``distance.json`` is written by XGBoost itself (``save_model``), never pickled; ``distance.meta.json``
beside it says which features the model reads (in order), for which image size and calibration it
was trained, with which hyperparameters, on which recordings, and how it scored on the held-out one.
Loading checks the two agree.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ground.distance.features import FEATURE_SETS, compute
from panodock.fisheye import FisheyeCamera

META_FORMAT = "panodock-distance/1"
MODELS_DIR = Path(__file__).resolve().parent / "models"
DEFAULT_MODEL = MODELS_DIR / "distance_fisheye.json"

#: The paper's tuned hyperparameters (its Section 4.4), the defaults of ``panodock train distance``.
PAPER_HYPERPARAMETERS: dict[str, float | int] = {
    "max_depth": 3, "learning_rate": 0.05, "n_estimators": 500,
    "colsample_bytree": 0.5, "colsample_bylevel": 0.8, "subsample": 0.6,
}


class DistanceModelError(ValueError):
    """A distance model file or its sidecar is missing, unreadable or inconsistent."""


def sidecar_path(model_path: str | Path) -> Path:
    """``x.json`` -> ``x.meta.json``."""
    p = Path(model_path)
    return p.with_name(p.stem + ".meta.json")


@dataclass(frozen=True)
class DistanceMeta:
    """What the sidecar holds."""

    feature_set: str
    features: tuple[str, ...]
    image_size: tuple[int, int]
    hyperparameters: Mapping[str, Any]
    calibrations: Mapping[str, Any] = field(default_factory=dict)
    training: Mapping[str, Any] = field(default_factory=dict)
    metrics: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"format": META_FORMAT, "feature_set": self.feature_set, "features": list(self.features),
                "image_size": list(self.image_size), "hyperparameters": dict(self.hyperparameters),
                "calibrations": dict(self.calibrations), "training": dict(self.training),
                "metrics": dict(self.metrics)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str) -> DistanceMeta:
        if data.get("format") != META_FORMAT:
            raise DistanceModelError(f"{where}: not a {META_FORMAT} sidecar (format {data.get('format')!r})")
        try:
            meta = cls(str(data["feature_set"]), tuple(str(f) for f in data["features"]),
                       (int(data["image_size"][0]), int(data["image_size"][1])),
                       dict(data.get("hyperparameters", {})), dict(data.get("calibrations", {})),
                       dict(data.get("training", {})), dict(data.get("metrics", {})))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise DistanceModelError(f"{where}: incomplete sidecar: {exc!r}") from None
        expected = FEATURE_SETS.get(meta.feature_set)
        if expected is None or expected != meta.features:
            raise DistanceModelError(
                f"{where}: features {list(meta.features)} do not match feature set {meta.feature_set!r} "
                f"({list(expected) if expected else 'unknown'})")
        return meta


class DistanceModel:
    """Predicts ground distances (m) from pixel boxes with a trained XGBoost booster."""

    def __init__(self, booster: Any, meta: DistanceMeta, *, max_distance_m: float = 12.7) -> None:
        self.booster = booster
        self.meta = meta
        self.max_distance_m = max_distance_m

    @property
    def name(self) -> str:
        return f"XGBoost ({self.meta.feature_set} features)"

    @property
    def feature_set(self) -> str:
        return self.meta.feature_set

    def with_metrics(self, metrics: Mapping[str, Any]) -> DistanceModel:
        """The same model with ``metrics`` recorded in its sidecar."""
        return DistanceModel(self.booster, replace(self.meta, metrics=dict(metrics)),
                             max_distance_m=self.max_distance_m)

    def predict_features(self, features: ArrayLike) -> NDArray[np.float64]:
        x = np.asarray(features, dtype=np.float32).reshape(-1, len(self.meta.features))
        if len(x) == 0:
            return np.zeros(0)
        out = np.asarray(self.booster.inplace_predict(x), dtype=float).reshape(-1)
        return np.clip(out, 0.0, self.max_distance_m)

    def predict(self, boxes: ArrayLike, camera: FisheyeCamera) -> NDArray[np.float64]:
        """Ground distances of pixel boxes ``(N, 4)`` (x1, y1, x2, y2) seen by ``camera``."""
        return self.predict_features(compute(self.meta.feature_set, boxes, camera))

    def save(self, path: str | Path) -> Path:
        """Write the booster (XGBoost JSON) and the sidecar; returns the model path."""
        p = Path(path)
        if p.suffix != ".json":
            raise DistanceModelError(f"{p}: distance models are saved as XGBoost JSON (.json)")
        p.parent.mkdir(parents=True, exist_ok=True)
        self.booster.save_model(str(p))
        sidecar_path(p).write_text(json.dumps(self.meta.to_dict(), indent=1, sort_keys=True) + "\n")
        return p

    @classmethod
    def load(cls, path: str | Path) -> DistanceModel:
        """Read a model and its sidecar; raises :class:`DistanceModelError` with the reason."""
        import xgboost as xgb

        p = Path(path)
        meta_p = sidecar_path(p)
        if not p.is_file():
            raise DistanceModelError(f"{p}: no such distance model")
        if not meta_p.is_file():
            raise DistanceModelError(f"{p}: its metadata sidecar {meta_p.name} is missing")
        try:
            meta = DistanceMeta.from_dict(json.loads(meta_p.read_text()), str(meta_p))
        except json.JSONDecodeError as exc:
            raise DistanceModelError(f"{meta_p}: not valid JSON: {exc}") from None
        booster = xgb.Booster()
        try:
            booster.load_model(str(p))
        except xgb.core.XGBoostError as exc:
            raise DistanceModelError(f"{p}: XGBoost cannot read it: {str(exc).splitlines()[0]}") from None
        if booster.num_features() != len(meta.features):
            raise DistanceModelError(
                f"{p}: the booster reads {booster.num_features()} features, the sidecar names {len(meta.features)}")
        return cls(booster, meta)
