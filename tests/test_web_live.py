"""The operator page on a running ground unit, in real headless Chromium: ``panodock ground --web``.

The unit runs as a process on the synthetic camera (oracle detector). The page must show live boxes
on the camera picture and people on the top view; a parameter changed on the page with the start-up
token must reach the parameter store (the running unit's value and its file); the same change
without the token is refused on the page with its reason and changes nothing.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

from tests.web_browser import chromium_or_skip, wait_for

ROOT = Path(__file__).resolve().parents[1]


def _start_ground(tmp_path: Path, *extra: str) -> tuple[subprocess.Popen, str, str]:
    """The unit with ``--web 127.0.0.1:0`` (any free port); (process, page URL, token) from its first lines."""
    proc = subprocess.Popen([sys.executable, "-m", "panodock", "ground", "--source", "synthetic:2", "--size", "320x320",
                             "--fps", "10", "--params", str(tmp_path / "ground.json"),
                             "--web", "127.0.0.1:0", "--duration", "120", "--json", *extra],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    end = time.monotonic() + 60
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if not line:
            break
        record = json.loads(line)
        if "web" in record:
            return proc, record["web"], record["token"]
    proc.kill()
    raise AssertionError(f"no web line from the unit: {proc.stderr.read() if proc.stderr else ''}")


def _stop(proc: subprocess.Popen) -> int:
    proc.send_signal(signal.SIGINT)
    try:
        return proc.wait(20)
    except subprocess.TimeoutExpired:
        proc.kill()
        return -1


def _param(url: str, name: str):
    with urllib.request.urlopen(url + "api/pad/_/params", timeout=5) as r:
        return {p["name"]: p["value"] for p in json.load(r)["params"]}[name]


def _set_on_page(driver, name: str, value: str) -> str:
    field = driver.find_element("id", f"param-{name}")
    field.clear()
    field.send_keys(value)
    driver.execute_script(f"delete window.panodock.results[{name!r}]")
    driver.find_element("id", f"set-{name}").click()
    # the unit answers at once; the wait is long because on a loaded 2-core machine the unit's
    # detector and the browser share the CPU (one full-suite run waited past 20 s for a refusal)
    wait_for(driver, f"return window.panodock.results[{name!r}]", timeout=60.0, what=f"the answer to setting {name}")
    return driver.find_element("id", f"result-{name}").text


def test_live_page_shows_boxes_and_people_and_changes_a_parameter_only_with_the_token(tmp_path, key_file):
    driver = chromium_or_skip()
    proc, url, token = _start_ground(tmp_path, "--link", "udpout:127.0.0.1:9", "--key", str(key_file))
    params_file = tmp_path / "ground.json"
    from ground.web.access import token_from_key
    from panodock.signing import load_key

    assert token == token_from_key(load_key(key_file))  # a pad with a key: the same token at every start
    try:
        driver.get(url + "#token=" + token)
        boxes = wait_for(driver, "const c = window.panodock.camera; return c && c.boxes.length", what="live boxes")
        assert boxes >= 1
        people = wait_for(driver, "const s = window.panodock.state; return s && s.persons.length",
                          what="a person on the top view")
        assert people >= 1
        labels = driver.execute_script("return window.panodock.camera.boxes.map(b => b.distance)")
        assert all(d > 0 for d in labels)
        assert "changes allowed" in driver.find_element("id", "access").text
        stats = wait_for(driver, "const t = document.getElementById('stats').textContent; "
                         "return t.includes(' kB/s (') && t", what="the link budget's use")
        assert "of 2.9 kB/s" in stats  # PDG_LINK_BUDGET's default

        answer = _set_on_page(driver, "PDG_CONF_THR", "0.55")
        assert answer == "set: PDG_CONF_THR = 0.55", answer
        assert _param(url, "PDG_CONF_THR") == 0.55  # the running unit's store
        assert json.loads(params_file.read_text())["params"]["PDG_CONF_THR"] == 0.55  # and its file

        refused = _set_on_page(driver, "PDG_CONF_THR", "1.5")  # out of range: the table's reason
        assert refused.startswith("refused: PDG_CONF_THR: 1.5 outside the allowed range [0.01, 0.99]"), refused

        driver.execute_script("sessionStorage.clear()")
        driver.get(url)  # no token: read-only
        wait_for(driver, "return window.panodock.state", what="the page without the token")
        assert driver.find_element("id", "access").text == "read-only"
        wait_for(driver, "return document.getElementById('set-PDG_CONF_THR')", what="the parameter table")
        refused = _set_on_page(driver, "PDG_CONF_THR", "0.7")
        assert refused.startswith("refused: read-only: a change needs the token"), refused
        assert _param(url, "PDG_CONF_THR") == 0.55
        assert json.loads(params_file.read_text())["params"]["PDG_CONF_THR"] == 0.55
        timeline = driver.execute_script("return window.panodock.state.timeline.map(e => e.kind + ': ' + e.text)")
        assert any(t.startswith("param: PDG_CONF_THR = 0.55") for t in timeline)
        assert any(t.startswith("refused: PDG_CONF_THR") for t in timeline)
        assert proc.poll() is None  # the unit kept running through the refusals
    finally:
        driver.quit()
        rc = _stop(proc)
    assert rc == 0
