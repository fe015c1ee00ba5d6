"""Screenshots of the operator page for the README: docs/web_live.png and docs/web_fleet.png.

    .venv/bin/python scripts/web_screenshots.py [--out docs]

Live: ``panodock ground`` on the synthetic camera with ``--web`` and ``--mqtt``; this script plays
the air unit's side of the pad link (signed PANODOCK_LANDING_STATE: a vehicle hovering at the
retreat point, then flying to an emergency spot), so the page shows the drone, the spot and the
mission state. Fleet: ``panodock view --mqtt`` with that pad and two more published through the
ground unit's own MQTT bridge. Everything runs on loopback with a Mosquitto on a free port, and
the pictures come from Debian's headless Chromium through Selenium.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _free_port(kind: int = socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _driver(width: int, height: int):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                f"--window-size={width},{height}", "--hide-scrollbars", "--force-device-scale-factor=1"):
        options.add_argument(arg)
    return webdriver.Chrome(service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"), options=options)


def _landing_states(link, t: float) -> None:
    """The air unit's side: hover at the retreat point, then the flight to an emergency spot."""
    from panodock.dialect import mavlink

    if t < 6.0:
        state, spot, pos = mavlink.PANODOCK_MISSION_STATE_HOVER, (math.nan, math.nan), (0.1, -0.05, -2.5)
    else:
        w = min(1.0, (t - 6.0) / 4.0)
        state, spot = mavlink.PANODOCK_MISSION_STATE_EMERGENCY_LANDING, (0.8, -0.6)
        pos = (0.1 + w * 0.55, -0.05 - w * 0.4, -2.5 + w * 0.4)
    link.send(mavlink.MAVLink_panodock_landing_state_message(
        time_boot_ms=int(t * 1000), spot_north=spot[0], spot_east=spot[1], vehicle_north=pos[0],
        vehicle_east=pos[1], vehicle_down=pos[2], nearest_person_dm=25, pad_id=1, state=state))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=ROOT / "docs")
    parser.add_argument("--seconds", type=float, default=12.0, help="how long the live pad runs before the picture")
    args = parser.parse_args()
    from ground.broadcaster import PadHealth
    from ground.mqtt import MqttBridge, landing_state_payload, persons_payload, status_payload  # noqa: F401
    from panodock.dialect import mavlink
    from panodock.link import MavLink
    from panodock.persons_codec import PadPerson
    from panodock.signing import SigningConfig

    tmp = Path(tempfile.mkdtemp(prefix="panodock-shots-"))
    key = bytes(range(32))
    (tmp / "pad.key").write_text(key.hex() + "\n")
    os.chmod(tmp / "pad.key", 0o600)
    mqtt_port, air_port = _free_port(), _free_port(socket.SOCK_DGRAM)
    (tmp / "mosquitto.conf").write_text(f"listener {mqtt_port} 127.0.0.1\nallow_anonymous true\npersistence false\n")
    procs = [subprocess.Popen([shutil.which("mosquitto") or "/usr/sbin/mosquitto", "-c", str(tmp / "mosquitto.conf")],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    time.sleep(0.5)
    broker = f"mqtt://127.0.0.1:{mqtt_port}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    ground = subprocess.Popen([sys.executable, "-m", "panodock", "ground", "--source", "synthetic:5", "--size", "480x480",
                               "--fps", "15", "--link", f"udpout:127.0.0.1:{air_port}", "--key", str(tmp / "pad.key"),
                               "--params", str(tmp / "ground.json"), "--mqtt", broker, "--web", "127.0.0.1:0",
                               "--json"], cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
    procs.append(ground)
    air = MavLink(f"udpin:127.0.0.1:{air_port}", source_system=1, source_component=191, signing=SigningConfig(key))
    bridges = []
    try:
        url = token = None
        while url is None:
            record = json.loads(ground.stdout.readline())
            url, token = record.get("web"), record.get("token")
        others = {2: ("HEALTHY", (PadPerson(3.9, -1.2, 0.8, 3),), "LANDING"),
                  3: ("UNHEALTHY", (), None)}
        bridges = [MqttBridge(broker, pad).start() for pad in others]
        start = time.monotonic()
        while time.monotonic() - start < args.seconds:
            air.poll()
            _landing_states(air, time.monotonic() - start)
            for bridge, (pad, (health, persons, state)) in zip(bridges, others.items()):
                code = getattr(mavlink, f"PANODOCK_PAD_HEALTH_{health}")
                faults = mavlink.PANODOCK_PAD_FAULT_CAMERA_STALLED if health == "UNHEALTHY" else 0
                bridge.publish_status(status_payload(pad, PadHealth(code, faults, 14.8, 48), persons_rate_hz=14.8))
                bridge.publish_persons(persons_payload(pad, persons, frame_seq=1, latency_ms=48))
                if state:
                    bridge.publish_landing_state({"pad_id": pad, "state": state, "vehicle_north": 0.0,
                                                  "vehicle_east": 0.0, "vehicle_down": -0.6})
            time.sleep(0.2)
        driver = _driver(1280, 1300)
        try:
            driver.get(url + "#token=" + token)
            time.sleep(4.0)
            driver.find_element("id", "param-PDG_CONF_THR").clear()
            driver.find_element("id", "param-PDG_CONF_THR").send_keys("1.2")
            driver.find_element("id", "set-PDG_CONF_THR").click()  # a refusal, shown with its reason
            for _ in range(10):
                air.poll()
                _landing_states(air, args.seconds + 4.0)
                time.sleep(0.2)
            args.out.mkdir(parents=True, exist_ok=True)
            driver.execute_script("window.scrollTo(0, 0)")
            time.sleep(0.3)
            driver.save_screenshot(str(args.out / "web_live.png"))
        finally:
            driver.quit()
        view = subprocess.Popen([sys.executable, "-m", "panodock", "view", "--mqtt", broker, "--web", "127.0.0.1:0"],
                                cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
        procs.append(view)
        line = view.stdout.readline()
        fleet_url = line.rsplit(" on ", 1)[1].strip()
        driver = _driver(1100, 420)
        try:
            driver.get(fleet_url)
            for _ in range(20):
                air.poll()
                _landing_states(air, args.seconds + 6.0)
                for bridge, (pad, (health, persons, state)) in zip(bridges, others.items()):
                    bridge.publish_persons(persons_payload(pad, persons, frame_seq=2, latency_ms=48))
                    if state:
                        bridge.publish_landing_state({"pad_id": pad, "state": state, "vehicle_north": 0.0,
                                                      "vehicle_east": 0.0, "vehicle_down": -0.6})
                time.sleep(0.2)
            driver.save_screenshot(str(args.out / "web_fleet.png"))
        finally:
            driver.quit()
    finally:
        for bridge in bridges:
            bridge.stop()
        air.close()
        for proc in reversed(procs):
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
    print(f"wrote {args.out / 'web_live.png'} and {args.out / 'web_fleet.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
