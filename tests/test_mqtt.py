"""The MQTT path against a real Mosquitto broker started here: topics, JSON, retained status,
last will, and a bridge that survives the broker going away and reconnects by itself."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from ground.broadcaster import PadHealth
from ground.mqtt import (MqttBridge, landing_state_payload, parse_broker_url, persons_payload, status_payload,
                         topic)
from panodock.dialect import mavlink
from panodock.persons_codec import PadPerson

MOSQUITTO = shutil.which("mosquitto") or "/usr/sbin/mosquitto"
pytestmark = pytest.mark.skipif(not Path(MOSQUITTO).exists(), reason="mosquitto is not installed")


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_until(predicate, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.02)
    return predicate()


class Broker:
    def __init__(self, tmp: Path) -> None:
        self.port = _free_tcp_port()
        self.conf = tmp / "mosquitto.conf"
        self.conf.write_text(f"listener {self.port} 127.0.0.1\nallow_anonymous true\npersistence false\n")
        self.proc: subprocess.Popen | None = None

    def start(self) -> None:
        self.proc = subprocess.Popen([MOSQUITTO, "-c", str(self.conf)], stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)

        def accepting() -> bool:
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    return True
            except OSError:
                return False

        assert _wait_until(accepting), "mosquitto did not start"

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.terminate()
            self.proc.wait(5)
            self.proc = None


class Subscriber:
    """A plain paho client collecting (topic, payload, retain) for ``panodock/#``."""

    def __init__(self, port: int) -> None:
        import paho.mqtt.client as mqtt

        self.messages: list[tuple[str, dict, bool]] = []
        self._lock = threading.Lock()
        self.client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id=f"sub-{port}-{time.monotonic_ns()}")
        self.client.on_message = self._on_message
        self.client.on_connect = lambda c, *_: c.subscribe("panodock/#", qos=1)
        self.client.connect("127.0.0.1", port)
        self.client.loop_start()

    def _on_message(self, _c, _u, msg) -> None:
        with self._lock:
            self.messages.append((msg.topic, json.loads(msg.payload), bool(msg.retain)))

    def on(self, name: str) -> list[tuple[dict, bool]]:
        with self._lock:
            return [(p, r) for t, p, r in self.messages if t == name]

    def close(self) -> None:
        self.client.loop_stop()
        self.client.disconnect()


HEALTHY = PadHealth(mavlink.PANODOCK_PAD_HEALTH_HEALTHY, 0, 29.5, 41)


def test_payloads_are_plain_json_with_names():
    st = status_payload(3, PadHealth(mavlink.PANODOCK_PAD_HEALTH_UNHEALTHY,
                                     mavlink.PANODOCK_PAD_FAULT_CAMERA_STALLED | mavlink.PANODOCK_PAD_FAULT_SIMULATED,
                                     0.0, 0), persons_rate_hz=0.0, wall_time=12.5)
    assert st == {"pad_id": 3, "online": True, "health": "UNHEALTHY", "health_code": 3,
                  "faults": ["CAMERA_STALLED", "SIMULATED"], "detector_rate_hz": 0.0, "latency_ms": 0,
                  "persons_rate_hz": 0.0, "time": 12.5}
    pp = persons_payload(3, (PadPerson(1.0, -2.0, 0.75, 7),), frame_seq=9, latency_ms=40, wall_time=1.0)
    assert pp["persons"] == [{"track_id": 7, "north": 1.0, "east": -2.0, "distance": 2.236, "confidence": 0.75}]
    msg = mavlink.MAVLink_panodock_landing_state_message(5, float("nan"), float("nan"), 1.0, 2.0, -3.0, 0xFFFF, 3,
                                                         mavlink.PANODOCK_MISSION_STATE_LANDING)
    ls = landing_state_payload(3, msg, wall_time=2.0)
    assert ls["state"] == "LANDING" and ls["spot_north"] is None and ls["nearest_person_m"] is None
    assert ls["vehicle_down"] == -3.0 and (ls["cause"], ls["cause_code"]) == ("UNKNOWN", 0)
    msg.cause = mavlink.PANODOCK_LANDING_CAUSE_MOTOR_STOP
    assert (landing_state_payload(3, msg)["cause"], landing_state_payload(3, msg)["cause_code"]) == ("MOTOR_STOP", 18)
    assert topic(3, "status") == "panodock/3/status"
    assert parse_broker_url("mqtt://broker.local:1884") == ("broker.local", 1884)
    assert parse_broker_url("10.0.0.2") == ("10.0.0.2", 1883)
    with pytest.raises(ValueError, match="mqtt://"):
        parse_broker_url("http://x")


def test_topics_retained_status_and_clean_offline(broker: Broker):
    sub = Subscriber(broker.port)
    bridge = MqttBridge(f"mqtt://127.0.0.1:{broker.port}", 4).start()
    try:
        assert _wait_until(lambda: bridge.connected)
        bridge.publish_status(status_payload(4, HEALTHY, persons_rate_hz=30.0))
        bridge.publish_persons(persons_payload(4, (PadPerson(2.0, 0.5, 0.9, 1),), frame_seq=1, latency_ms=30))
        msg = mavlink.MAVLink_panodock_landing_state_message(5, 0.1, 0.2, 1.0, 2.0, -3.0, 25, 4,
                                                             mavlink.PANODOCK_MISSION_STATE_PRELANDING)
        bridge.publish_landing_state(landing_state_payload(4, msg))
        assert _wait_until(lambda: sub.on("panodock/4/persons") and sub.on("panodock/4/landing_state")
                           and sub.on("panodock/4/status"))
        assert sub.on("panodock/4/persons")[0][0]["persons"][0]["track_id"] == 1
        assert sub.on("panodock/4/landing_state")[0][0]["state"] == "PRELANDING"
        assert sub.on("panodock/4/landing_state")[0][0]["nearest_person_m"] == 2.5
        late = Subscriber(broker.port)  # a late subscriber gets the retained status
        assert _wait_until(lambda: late.on("panodock/4/status"))
        payload, retained = late.on("panodock/4/status")[0]
        assert retained and payload["health"] == "HEALTHY" and payload["online"] is True
        assert not late.on("panodock/4/persons")  # persons are not retained
        late.close()
    finally:
        bridge.stop()
    assert _wait_until(lambda: sub.on("panodock/4/status")[-1][0]["online"] is False)
    sub.close()


def test_bridge_keeps_running_without_broker_and_reconnects(broker: Broker):
    bridge = MqttBridge(f"127.0.0.1:{broker.port}", 5, keepalive_s=2).start()
    try:
        assert _wait_until(lambda: bridge.connected)
        bridge.publish_status(status_payload(5, HEALTHY, persons_rate_hz=30.0))
        broker.stop()
        for k in range(20):  # the pipeline goes on publishing: nothing raises, nothing blocks
            bridge.publish_persons(persons_payload(5, (), frame_seq=k, latency_ms=1))
            bridge.publish_status(status_payload(5, HEALTHY, persons_rate_hz=float(k)))
            time.sleep(0.05)
        assert _wait_until(lambda: not bridge.connected)
        assert bridge.stats.failures >= 1
        broker.start()
        sub = Subscriber(broker.port)
        assert _wait_until(lambda: bridge.connected and bridge.stats.connects == 2, timeout=15.0)
        bridge.publish_persons(persons_payload(5, (PadPerson(1.0, 1.0, 0.5, 2),), frame_seq=99, latency_ms=1))
        assert _wait_until(lambda: sub.on("panodock/5/persons"))
        assert sub.on("panodock/5/persons")[-1][0]["frame_seq"] == 99
        assert _wait_until(lambda: sub.on("panodock/5/status"))  # newest status re-sent on reconnect
        assert sub.on("panodock/5/status")[-1][0]["persons_rate_hz"] == 19.0
        sub.close()
    finally:
        bridge.stop()


def test_last_will_marks_a_killed_pad_offline(broker: Broker, tmp_path: Path):
    script = tmp_path / "pad.py"
    script.write_text(textwrap.dedent(f"""
        import time
        from ground.broadcaster import PadHealth
        from ground.mqtt import MqttBridge, status_payload
        b = MqttBridge("127.0.0.1:{broker.port}", 6).start()
        while not b.connected:
            time.sleep(0.02)
        b.publish_status(status_payload(6, PadHealth(1, 0, 30.0, 40), persons_rate_hz=30.0))
        print("up", flush=True)
        time.sleep(60)
    """))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True,
                            cwd=Path(__file__).resolve().parents[1], env={**os.environ, "PYTHONPATH": "."})
    sub = Subscriber(broker.port)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "up"
        assert _wait_until(lambda: any(p["online"] for p, _ in sub.on("panodock/6/status")))
        proc.send_signal(signal.SIGKILL)
        proc.wait(5)
        assert _wait_until(lambda: sub.on("panodock/6/status")[-1][0]["online"] is False)
        late = Subscriber(broker.port)
        assert _wait_until(lambda: late.on("panodock/6/status"))
        assert late.on("panodock/6/status")[-1] == ({"pad_id": 6, "online": False, "health": "UNKNOWN",
                                                     "health_code": 0, "faults": []}, True)
        late.close()
    finally:
        if proc.poll() is None:
            proc.kill()
        sub.close()
