"""Distance features, the height-prior estimate and the model files (XGBoost JSON + sidecar)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ground.distance.features import (FEATURE_SETS, azimuth_span, compute, fisheye_features, normalised_to_pixels,
                                      paper_features, ray_extent)
from ground.distance.geometric import HeightPriorEstimator
from ground.distance.model import (DEFAULT_MODEL, DistanceMeta, DistanceModel, DistanceModelError, sidecar_path)
from panodock.fisheye import FisheyeCamera

CAM = FisheyeCamera.centred(640, 640, fov_deg=180.0)  # equidistant: theta = r / 320 * pi / 2


def test_paper_features_are_the_normalised_box():
    f = paper_features([[100.0, 200.0, 164.0, 328.0]], 640, 640)
    assert f.tolist() == [[0.20625, 0.4125, 0.1, 0.2]]
    back = normalised_to_pixels(f, 640, 640)
    np.testing.assert_allclose(back, [[100.0, 200.0, 164.0, 328.0]])
    with pytest.raises(ValueError, match="x2 >= x1"):
        paper_features([[10.0, 0.0, 5.0, 1.0]], 640, 640)
    with pytest.raises(ValueError, match="shape"):
        paper_features([[1.0, 2.0, 3.0]], 640, 640)


def test_ray_enters_and_leaves_a_box_on_the_line_through_its_centre():
    enter, leave, centre = ray_extent([[300.0, 80.0, 340.0, 160.0]], 320.0, 320.0)  # straight up
    assert (enter[0], leave[0], centre[0]) == (160.0, 240.0, 200.0)
    enter, leave, _ = ray_extent([[300.0, 300.0, 340.0, 340.0]], 320.0, 320.0)  # contains the centre
    assert enter[0] == 0.0 and leave[0] == pytest.approx(20.0)
    e, lv, c = ray_extent([[400.0, 400.0, 440.0, 440.0]], 320.0, 320.0)  # on the diagonal
    assert (e[0], lv[0], c[0]) == pytest.approx((80 * math.sqrt(2), 120 * math.sqrt(2), 100 * math.sqrt(2)))


def test_azimuth_span_of_a_box():
    assert azimuth_span([[300.0, 300.0, 340.0, 340.0]], 320.0, 320.0)[0] == pytest.approx(2 * math.pi)
    assert azimuth_span([[300.0, 100.0, 340.0, 120.0]], 320.0, 320.0)[0] == pytest.approx(2 * math.atan(20 / 200))


def test_fisheye_features_do_not_change_when_the_camera_turns_by_90_degrees():
    box = np.array([[380.0, 60.0, 420.0, 180.0]])
    rotated = np.array([[640 - 180.0, 380.0, 640 - 60.0, 420.0]])  # the same box turned 90 deg about the centre
    np.testing.assert_allclose(fisheye_features(box, CAM), fisheye_features(rotated, CAM), atol=1e-12)
    assert not np.allclose(paper_features(box, 640, 640), paper_features(rotated, 640, 640))
    f = fisheye_features([[300.0, 80.0, 340.0, 160.0]], CAM)[0]
    names = FEATURE_SETS["fisheye"]
    got = dict(zip(names, f))
    assert got["theta_inner"] == pytest.approx(160 / 320 * math.pi / 2)
    assert got["theta_outer"] == pytest.approx(240 / 320 * math.pi / 2)
    assert got["radius"] == pytest.approx(200 / 320) and got["obliqueness"] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="unknown feature set"):
        compute("polar", [[0.0, 0.0, 1.0, 1.0]], CAM)


def test_height_prior_inverts_the_head_elevation():
    est = HeightPriorEstimator(person_height_m=1.7, camera_height_m=0.2)
    # inner edge 160 px from the centre: theta 45 deg, elevation 45 deg -> d = 1.5 m
    assert est.predict([[300.0, 80.0, 340.0, 160.0]], CAM)[0] == pytest.approx(1.5)
    # inner edge at 240 px: theta 67.5 deg, elevation 22.5 deg
    assert est.predict([[300.0, 0.0, 340.0, 80.0]], CAM)[0] == pytest.approx(1.5 / math.tan(math.radians(22.5)))
    assert est.predict([[300.0, 300.0, 340.0, 340.0]], CAM)[0] == pytest.approx(0.0)  # overhead
    far = HeightPriorEstimator(1.7, 0.2, max_distance_m=5.0).predict([[0.0, 318.0, 2.0, 322.0]], CAM)
    assert far[0] == 5.0
    with pytest.raises(ValueError):
        HeightPriorEstimator(person_height_m=0.1, camera_height_m=0.2)


def _tiny_model(tmp_path):
    import xgboost as xgb

    rng = np.random.default_rng(0)
    x = rng.uniform(0, 1, (200, 4)).astype(np.float32)
    y = 1.0 + 5.0 * x[:, 0]
    reg = xgb.XGBRegressor(n_estimators=20, max_depth=3, n_jobs=1).fit(x, y)
    meta = DistanceMeta("paper", FEATURE_SETS["paper"], (640, 640), {"n_estimators": 20})
    return DistanceModel(reg.get_booster(), meta), x


def test_model_saves_as_xgboost_json_with_a_sidecar_and_loads_back(tmp_path):
    model, x = _tiny_model(tmp_path)
    path = model.save(tmp_path / "d.json")
    assert json.loads(path.read_text())["learner"]  # XGBoost's own JSON
    meta = json.loads(sidecar_path(path).read_text())
    assert meta["format"] == "panodock-distance/1" and meta["features"] == ["cx", "cy", "w", "h"]
    again = DistanceModel.load(path)
    np.testing.assert_allclose(again.predict_features(x), model.predict_features(x), rtol=1e-6)
    boxes = normalised_to_pixels(x[:3], 640, 640)
    np.testing.assert_allclose(again.predict(boxes, CAM), model.predict_features(x[:3]), rtol=1e-5)
    assert again.predict(np.zeros((0, 4)), CAM).shape == (0,)


def test_bad_model_files_are_refused_with_the_reason(tmp_path):
    model, _ = _tiny_model(tmp_path)
    path = model.save(tmp_path / "d.json")
    with pytest.raises(DistanceModelError, match="no such"):
        DistanceModel.load(tmp_path / "missing.json")
    with pytest.raises(DistanceModelError, match=".json"):
        model.save(tmp_path / "d.pkl")
    meta = json.loads(sidecar_path(path).read_text())
    sidecar_path(path).write_text(json.dumps({**meta, "feature_set": "fisheye"}))
    with pytest.raises(DistanceModelError, match="do not match"):
        DistanceModel.load(path)
    sidecar_path(path).unlink()
    with pytest.raises(DistanceModelError, match="sidecar"):
        DistanceModel.load(path)


def test_the_shipped_model_loads_and_predicts_plausible_distances():
    model = DistanceModel.load(DEFAULT_MODEL)
    assert model.feature_set == "fisheye" and model.meta.metrics["holdout"]
    cam = FisheyeCamera.centred(640, 640)
    near, far = model.predict([[250.0, 0.0, 390.0, 200.0], [305.0, 150.0, 335.0, 215.0]], cam)
    assert 0.3 < near < far < 8.0
