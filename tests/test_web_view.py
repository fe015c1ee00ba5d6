"""The operator page's pure parts: the bind address, the same-origin rules, the view model."""

from __future__ import annotations

import pytest

from ground.web.access import WebAddress, change_refusal, new_token, parse_web_address, token_from_key, view_refusal
from ground.web.view_model import DroneFix, PadView, Zones, camera_overlay


def test_the_page_binds_to_loopback_unless_a_remote_host_is_allowed():
    assert parse_web_address("8080") == WebAddress("127.0.0.1", 8080)
    assert parse_web_address(":0") == WebAddress("127.0.0.1", 0)
    assert parse_web_address("localhost:9000") == WebAddress("localhost", 9000)
    assert parse_web_address("[::1]:9000") == WebAddress("::1", 9000)
    with pytest.raises(ValueError, match="0.0.0.0 is not a loopback address.*--web-remote"):
        parse_web_address("0.0.0.0:8080")
    assert parse_web_address("0.0.0.0:8080", allow_remote=True) == WebAddress("0.0.0.0", 8080)
    for bad in ("host", "1.2.3.4:http", "127.0.0.1:70000"):
        with pytest.raises(ValueError, match="--web"):
            parse_web_address(bad)


def test_the_ground_cli_refuses_a_remote_web_host_without_web_remote(tmp_path, capsys):
    from ground.cli import main

    assert main(["--source", "synthetic", "--link", "none", "--params", str(tmp_path / "p.json"),
                 "--web", "0.0.0.0:8080"]) == 2
    err = capsys.readouterr().err
    assert "0.0.0.0 is not a loopback address" in err and "--web-remote" in err
    assert not (tmp_path / "p.json").exists()


def test_changes_need_same_origin_a_loopback_host_and_the_token():
    bound = WebAddress("127.0.0.1", 8080)
    ok = {"Host": "127.0.0.1:8080", "Origin": "http://127.0.0.1:8080", "Authorization": "Bearer T"}
    assert change_refusal(ok, "T", bound) is None
    assert change_refusal({**ok, "Authorization": "Bearer X"}, "T", bound)[0] == 403
    assert change_refusal({k: v for k, v in ok.items() if k != "Authorization"}, "T", bound)[0] == 401
    assert change_refusal({**ok, "Origin": "http://127.0.0.1:8081"}, "T", bound)[0] == 403
    assert change_refusal({**ok, "Host": "rebound.example:8080", "Origin": "http://rebound.example:8080"},
                          "T", bound)[0] == 403
    remote = WebAddress("0.0.0.0", 8080)
    assert change_refusal({**ok, "Host": "pad7.local:8080", "Origin": "http://pad7.local:8080"}, "T", remote) is None
    assert view_refusal({"Host": "127.0.0.1:8080"}, bound) is None  # a plain page load has no Origin
    assert view_refusal({"Host": "127.0.0.1:8080", "Origin": "http://evil.example"}, bound) is not None


def test_the_view_keeps_short_trails_a_timeline_and_the_landing_state():
    view = PadView(key="1", title="pad 1", zones=Zones(3.0, 1.0, 0.5), started_at=100.0)
    view.on_status({"health": "HEALTHY", "faults": ["SIMULATED"], "online": True}, 100.5)
    for k in range(50):
        t = 101.0 + 0.1 * k
        view.on_persons({"persons": [{"track_id": 2, "north": 0.1 * k, "east": 1.0, "distance": 1.0,
                                      "confidence": 0.8}], "frame_seq": k, "latency_ms": 30}, t)
    view.on_landing_state({"state": "HOVER", "spot_north": None, "spot_east": None, "vehicle_north": 0.5,
                           "vehicle_east": 0.0, "vehicle_down": -2.5, "nearest_person_m": 1.4}, 106.0)
    view.on_landing_state({"state": "EMERGENCY_LANDING", "spot_north": -1.0, "spot_east": 0.0,
                           "vehicle_north": 0.5, "vehicle_east": 0.0, "vehicle_down": -2.5}, 107.0,
                          reason="hover timeout")
    view.drone_fix(DroneFix(0.4, 0.1, 2.4, t=107.0))
    snap = view.snapshot(107.0)
    person = snap["persons"][0]
    assert person["track_id"] == 2 and 29 <= len(person["trail"]) <= 31  # the last 3 s only
    assert snap["landing"]["state"] == "EMERGENCY_LANDING" and snap["landing"]["spot"] == [-1.0, 0.0]
    assert snap["landing"]["reason"] == "hover timeout" and "landing spot" in snap["landing"]["meaning"]
    assert snap["landing"]["vehicle"] == [0.5, 0.0, -2.5]
    assert snap["drone_fix"]["north"] == 0.4
    assert [e["text"] for e in snap["timeline"]] == ["health START -> HEALTHY (SIMULATED)", "START -> HOVER",
                                                     "HOVER -> EMERGENCY_LANDING: hover timeout"]
    assert snap["bands"]["state"] == [[6.0, "HOVER"], [7.0, "EMERGENCY_LANDING"]]
    assert snap["zones"] == {"r_scan": 3.0, "r_search": 1.0, "r_danger": 0.5, "range": None}
    assert snap["feed"]["stale"] is False and view.snapshot(108.5)["feed"]["stale"] is True  # 2.6 s without persons
    assert view.summary(107.0)["state"] == "EMERGENCY_LANDING"


def test_persons_with_bad_numbers_are_left_out():
    view = PadView(key="1", title="pad 1")
    view.on_persons({"persons": [{"track_id": 1, "north": float("nan"), "east": 0.0}, {"track_id": 2, "north": "x"},
                                 {"track_id": 3, "north": 1.0, "east": 1.0}]}, 1.0)
    assert [p["track_id"] for p in view.snapshot(1.0)["persons"]] == [3]


def test_the_overlay_labels_each_box_with_its_distance_and_nearest_track():
    from types import SimpleNamespace as NS

    from ground.pipeline.types import DetectedBox

    tracks = (NS(track_id=5, distance=2.0, detected=True), NS(track_id=9, distance=4.0, detected=True))
    processed = NS(seq=3, boxes=(DetectedBox(10, 20, 30, 60, 0.9), DetectedBox(100, 100, 120, 130, 0.7)),
                   distances=(3.9, 2.1), tracks=tracks, latency_s=0.025)
    overlay = camera_overlay(processed, NS(cx=160.0, cy=160.0, radius=150.0), 0.5)
    assert [(b["track_id"], b["distance"], b["x1"], b["y2"]) for b in overlay["boxes"]] == [(9, 3.9, 5.0, 30.0),
                                                                                         (5, 2.1, 50.0, 65.0)]
    assert overlay["circle"] == [80.0, 80.0, 75.0] and overlay["latency_ms"] == 25.0


def test_the_ground_cli_says_when_the_web_port_is_taken_and_stops(tmp_path, capsys):
    import socket

    from ground.cli import main

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert main(["--source", "synthetic", "--link", "none", "--params", str(tmp_path / "p.json"),
                     "--web", f"127.0.0.1:{port}", "--max-frames", "1"]) == 2
    err = capsys.readouterr().err
    assert f"web page on 127.0.0.1:{port}" in err and "address already in use" in err
    assert not (tmp_path / "p.json").exists()


def test_a_keyed_pad_keeps_its_token_and_a_keyless_one_gets_a_new_one():
    key = bytes(range(32))
    assert token_from_key(key) == token_from_key(bytes(range(32))) != token_from_key(bytes(32))
    assert key.hex() not in token_from_key(key) and len(token_from_key(key)) == 24
    assert new_token() != new_token()
