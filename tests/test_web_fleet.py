"""``panodock view``: the fleet page from a real Mosquitto broker (the pads publish with the ground
unit's own MQTT bridge), in headless Chromium, and a recorded flight replayed into the same page."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from ground.broadcaster import PadHealth
from ground.mqtt import MqttBridge, persons_payload, status_payload
from ground.web.access import WebAddress
from ground.web.feed import PadFeed
from ground.web.fleet import FleetListener
from ground.web.server import WebServer
from panodock.dialect import mavlink
from panodock.persons_codec import PadPerson
from tests.test_mqtt import MOSQUITTO, _wait_until
from tests.web_browser import chromium_or_skip, wait_for

ROOT = Path(__file__).resolve().parents[1]
needs_broker = pytest.mark.skipif(not Path(MOSQUITTO).exists(), reason="mosquitto is not installed")


def test_fleet_listener_refuses_what_no_pad_publishes():
    feeds: dict = {}
    fleet = FleetListener("mqtt://127.0.0.1:1", feeds)
    assert not fleet.handle("panodock/1/launch", b"{}")
    assert not fleet.handle("panodock/0/status", b"{}")
    assert not fleet.handle("panodock/abc/status", b"{}")
    assert not fleet.handle("panodock/2/persons", b"{not json")
    assert not fleet.handle("panodock/2/persons", b"[1, 2]")
    assert not fleet.handle("panodock/2/persons", b"x" * (70 * 1024))
    assert fleet.rejected == 6 and feeds == {}
    assert fleet.handle("panodock/2/persons", json.dumps({"persons": [{"track_id": 1, "north": 1, "east": 2}]}).encode())
    assert list(feeds) == ["2"] and feeds["2"].snapshot()["persons"][0]["east"] == 2.0


@needs_broker
def test_fleet_page_shows_a_card_per_pad_and_opens_one(broker):
    bridges = [MqttBridge(f"mqtt://127.0.0.1:{broker.port}", pad).start() for pad in (3, 7)]
    feeds: dict[str, PadFeed] = {}
    listener = FleetListener(f"mqtt://127.0.0.1:{broker.port}", feeds).start()
    server = WebServer(feeds, WebAddress("127.0.0.1", 0), token="t", fleet=True, title="test fleet").start()
    driver = chromium_or_skip()
    try:
        assert _wait_until(lambda: listener.connected and all(b.connected for b in bridges), timeout=30.0)
        healthy = PadHealth(health=mavlink.PANODOCK_PAD_HEALTH_HEALTHY, detector_rate_hz=15.0, latency_ms=40)
        people = {3: (PadPerson(1.0, 2.0, 0.9, 4),), 7: (PadPerson(-2.5, 0.5, 0.8, 1), PadPerson(0.3, 0.2, 0.7, 2))}

        def publish() -> None:
            for bridge in bridges:
                bridge.publish_status(status_payload(bridge.pad_id, healthy, persons_rate_hz=15.0))
                bridge.publish_persons(persons_payload(bridge.pad_id, people[bridge.pad_id], frame_seq=1, latency_ms=40))

        publish()
        assert _wait_until(lambda: set(feeds) == {"3", "7"}, timeout=30.0)
        driver.get(server.url)
        cards = wait_for(driver, "const f = window.panodock.fleet; return f && f.pads.length === 2 && "
                         "f.pads.map(p => p.key + ':' + p.health + ':' + p.persons).sort().join(' ')", what="two cards")
        assert cards == "3:HEALTHY:1 7:HEALTHY:2"
        driver.find_element("id", "card-7").click()
        wait_for(driver, "return location.pathname === '/pad/7'", what="the pad page")
        for _ in range(20):  # keep publishing, as a pad does, while the page opens
            publish()
            if driver.execute_script("const s = window.panodock.state; return s && s.persons.length === 2"):
                break
            time.sleep(0.2)
        state = driver.execute_script("return window.panodock.state")
        assert state["key"] == "7" and sorted(p["track_id"] for p in state["persons"]) == [1, 2]
        assert state["status"]["health"] == "HEALTHY" and state["editable"] is False
        assert driver.execute_script("return document.getElementById('params-card').hidden") is True
    finally:
        driver.quit()
        server.stop()
        listener.stop()
        for bridge in bridges:
            bridge.stop()


def _flight_log(path: Path) -> Path:
    lines = [{"event": "links_started", "t": 0.0},
             {"event": "start", "pad_position": [1.0, 1.0, 0.0], "t": 0.0},
             {"event": "transition", "from": "INIT", "to": "TAKEOFF", "reason": "armed in OFFBOARD: taking off",
              "t": 0.1, "data": {"takeoff_point": [1.0, 1.0, -2.5]}},
             {"event": "transition", "from": "TAKEOFF", "to": "HOVER", "reason": "person at 1.40 m: hovering",
              "t": 0.3, "data": {"position": [1.0, 1.0, -2.5], "nearest_m": 1.4}},
             {"event": "transition", "from": "HOVER", "to": "EMERGENCY_LANDING", "t": 0.6,
              "reason": "landing spot (-1.00, 0.00) chosen: optimum on the search rim",
              "data": {"spot": [-1.0, 0.0]}},
             {"event": "transition", "from": "EMERGENCY_LANDING", "to": "LANDED", "reason": "disarmed on the ground",
              "t": 1.0, "data": {"position": [0.0, 1.0, 0.0]}}]
    text = "\n".join(json.dumps(x) for x in lines) + '\n{"event": "transition", "t": 1.2, "to": "LAN'  # torn line
    path.write_text(text)
    return path


def test_replay_plays_states_reasons_vehicle_spot_and_recorded_frames(tmp_path):
    from ground.datasets.recordings import RecordingWriter
    from panodock.harness.view.replay import ReplayPlayer, load_flight, vehicle_at

    flight = load_flight(_flight_log(tmp_path / "air_events.jsonl"))
    assert [k.state for k in flight.frames] == ["TAKEOFF", "HOVER", "EMERGENCY_LANDING", "LANDED"]
    assert flight.skipped == 1 and flight.frames[2].spot == (-1.0, 0.0)
    assert vehicle_at(flight, 0.65) == pytest.approx((-0.5, 0.0, -1.25))  # pad at (1, 1, 0) subtracted
    with RecordingWriter(tmp_path / "rec", "rec") as writer:
        for k in range(3):
            writer.add(np.full((64, 64, 3), 40 * k, np.uint8), t=0.2 * k)
    player = ReplayPlayer(flight, recording=tmp_path / "rec", speed=4.0)
    feed = PadFeed("replay", title="replay", clock=player.clock)
    player.start(feed)
    assert _wait_until(lambda: not player._thread.is_alive(), timeout=20)
    snap = feed.snapshot()
    assert snap["landing"]["state"] == "LANDED" and snap["landing"]["spot"] == [-1.0, 0.0]
    assert [e["text"] for e in snap["timeline"] if e["kind"] == "state"][-1] == \
        "EMERGENCY_LANDING -> LANDED: disarmed on the ground"
    assert snap["camera"]["available"] and snap["status"]["health"] == "REPLAY"
    assert [t for t, _ in snap["bands"]["state"]][:2] == pytest.approx([0.1, 0.3], abs=0.45)  # the flight's times


def test_view_command_refuses_a_missing_log_and_a_remote_host(tmp_path):
    def view(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "panodock", "view", *args], cwd=ROOT, capture_output=True,
                              text=True, timeout=60)

    out = view("--log", str(tmp_path / "none.jsonl"), "--web", "127.0.0.1:0")
    assert out.returncode == 2 and "panodock view: error:" in out.stderr and "none.jsonl" in out.stderr
    out = view("--log", str(_flight_log(tmp_path / "f.jsonl")), "--web", "0.0.0.0:0")
    assert out.returncode == 2 and "--web-remote" in out.stderr
    out = view("--log", str(_flight_log(tmp_path / "f.jsonl")), "--web", "127.0.0.1:0", "--duration", "1")
    assert out.returncode == 0 and "replay of f.jsonl on http://127.0.0.1:" in out.stdout
