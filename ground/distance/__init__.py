"""Distance from a person's box: XGBoost on box features (the paper's and fisheye ones), a height prior.

Public API::

    DistanceModel.load(path) / .predict(boxes_px, camera) / .save(path)
    HeightPriorEstimator(person_height_m, camera_height_m).predict(boxes_px, camera)
    load_default_model()           the shipped model (fisheye features, paper's hyperparameters)
    features.compute(feature_set, boxes_px, camera)
"""

from __future__ import annotations

from ground.distance.geometric import HeightPriorEstimator
from ground.distance.model import DEFAULT_MODEL, PAPER_HYPERPARAMETERS, DistanceModel, DistanceModelError


def load_default_model() -> DistanceModel:
    """The model that ships in ``ground/distance/models/``."""
    return DistanceModel.load(DEFAULT_MODEL)


__all__ = ["DEFAULT_MODEL", "PAPER_HYPERPARAMETERS", "DistanceModel", "DistanceModelError",
           "HeightPriorEstimator", "load_default_model"]
