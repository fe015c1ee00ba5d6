"""The operator page's server against bad input: malformed websocket messages, oversized bodies and
messages, no or a wrong token, foreign origins and hosts, unknown parameters, values out of range.
Each is refused with its reason, the server keeps serving, and the parameter file is never written."""

from __future__ import annotations

import asyncio
import json

import aiohttp
import pytest

from ground.parameters import GROUND_PARAMS
from ground.web.access import WebAddress
from ground.web.feed import PadFeed
from ground.web.server import MAX_BODY, WebServer
from ground.web.view_model import Zones
from panodock.params import ParamStore

TOKEN = "test-token-0123456789"


@pytest.fixture
def served(tmp_path):
    store = ParamStore(GROUND_PARAMS, tmp_path / "ground.json")
    feed = PadFeed("1", title="pad 1", zones=Zones(3.0, 1.0, 0.5), params=store)
    feed.on_persons({"persons": [{"track_id": 4, "north": 1.0, "east": -2.0, "distance": 2.24, "confidence": 0.9}],
                     "frame_seq": 7, "latency_ms": 20})
    server = WebServer({"1": feed}, WebAddress("127.0.0.1", 0), token=TOKEN).start()
    yield server, store, tmp_path / "ground.json"
    server.stop()


def _run(coro):
    return asyncio.run(coro)


def _headers(server, *, token: str | None = TOKEN, origin: str | None = "same", host: str | None = None):
    host = host or f"127.0.0.1:{server.port}"
    h = {"Host": host, "Content-Type": "application/json"}
    if origin == "same":
        h["Origin"] = f"http://{host}"
    elif origin is not None:
        h["Origin"] = origin
    if token is not None:
        h["Authorization"] = f"Bearer {token}"
    return h


async def _post(server, name: str, body: bytes | str, **kw) -> tuple[int, dict]:
    async with aiohttp.ClientSession() as s:
        async with s.post(f"{server.url}api/pad/1/params/{name}", data=body, headers=_headers(server, **kw)) as r:
            return r.status, await r.json(content_type=None)


def test_changes_need_the_token_the_page_origin_and_a_loopback_host(served):
    server, store, path = served
    body = json.dumps({"value": 0.6})
    cases = [({"token": None}, 401, "read-only"), ({"token": "wrong"}, 403, "wrong token"),
             ({"origin": None}, 403, "Origin None"), ({"origin": "http://evil.example"}, 403, "evil.example"),
             ({"host": f"evil.example:{server.port}"}, 403, "Host")]
    for kw, status, reason in cases:
        got, answer = _run(_post(server, "PDG_CONF_THR", body, **kw))
        assert (got, answer["ok"]) == (status, False), (kw, got, answer)
        assert reason in answer["reason"], (kw, answer)
    assert store.get("PDG_CONF_THR") == 0.4 and not path.exists()
    got, answer = _run(_post(server, "PDG_CONF_THR", body))
    assert (got, answer) == (200, {"ok": True, "name": "PDG_CONF_THR", "value": 0.6, "reason": "PDG_CONF_THR = 0.6"})
    assert json.loads(path.read_text())["params"] == {"PDG_CONF_THR": 0.6}


def test_bad_values_and_bodies_are_refused_with_the_reason_and_nothing_is_written(served):
    server, store, path = served
    cases = [
        ("PDG_NOPE", json.dumps({"value": 1}), 404, "PDG_NOPE: unknown parameter of the ground unit"),
        ("PDG_CONF_THR", json.dumps({"value": 1.5}), 400, "PDG_CONF_THR: 1.5 outside the allowed range [0.01, 0.99]"),
        ("PDG_PAD_ID", json.dumps({"value": 2.5}), 400, "PDG_PAD_ID: 2.5 is not an integer"),
        ("PDG_SIGNING", json.dumps({"value": 3}), 400, "PDG_SIGNING: 3 outside the allowed range [0, 1]"),
        ("PDG_CONF_THR", json.dumps({"value": "0.5"}), 400, "is not a number"),
        ("PDG_CONF_THR", json.dumps({"value": True}), 400, "is not a number"),
        ("PDG_CONF_THR", json.dumps({"value": 0.5, "extra": 1}), 400, '{"value": NUMBER}'),
        ("PDG_CONF_THR", json.dumps([0.5]), 400, '{"value": NUMBER}'),
        ("PDG_CONF_THR", "{not json", 400, "not valid JSON"),
        ("PDG_CONF_THR", "1e999", 400, "{\"value\": NUMBER}"),
        ("PDG_CONF_THR", json.dumps({"value": 1e999}), 400, "not a finite number"),
        ("PDG_CONF_THR", json.dumps({"value": 0.5, "pad": "x" * (MAX_BODY + 10)}), 413, f"over {MAX_BODY} bytes"),
    ]
    for name, body, status, reason in cases:
        got, answer = _run(_post(server, name, body))
        assert got == status and answer["ok"] is False, (name, body[:40], got, answer)
        assert reason in answer["reason"], (name, body[:40], answer)
    assert store.get("PDG_CONF_THR") == 0.4 and store.get("PDG_PAD_ID") == 1 and not path.exists()
    snapshot = server.feeds["1"].snapshot()
    assert sum(1 for e in snapshot["timeline"] if e["kind"] == "refused") == len(cases)
    assert _run(_post(server, "PDG_PAD_ID", json.dumps({"value": 3})))[0] == 200  # still serving, and sets


def test_malformed_and_oversized_websocket_messages_are_answered_and_the_server_keeps_serving(served):
    server, _store, _path = served

    async def session() -> tuple[list, int | None, dict]:
        answers = []
        async with aiohttp.ClientSession() as s:
            async with s.ws_connect(f"{server.url}ws/pad/_".replace("http", "ws", 1)) as ws:
                first = await ws.receive_json(timeout=5)
                assert first["type"] == "state" and first["persons"][0]["track_id"] == 4
                for text in ("not json", "[1, 2]", '{"type": 5}', '{"type": "launch"}', '{"type": "ping"}'):
                    await ws.send_str(text)
                await ws.send_bytes(b"\x00\x01")
                while len(answers) < 6:
                    msg = await ws.receive_json(timeout=5)
                    if msg["type"] != "state":
                        answers.append(msg)
                await ws.send_str("x" * 5000)  # over the 4 KiB limit
                while not ws.closed:
                    msg = await ws.receive(timeout=5)
                    if msg.type in (aiohttp.WSMsgType.CLOSE, aiohttp.WSMsgType.CLOSED, aiohttp.WSMsgType.CLOSING):
                        break
                code = ws.close_code
            async with s.get(f"{server.url}api/pad/_/state") as r:
                state = await r.json()
        return answers, code, state

    answers, code, state = _run(session())
    kinds = [(a["type"], a.get("reason", "")[:20]) for a in answers]
    assert kinds == [("error", "not JSON: messages a"), ("error", "a message is a JSON "),
                     ("error", "a message is a JSON "), ("error", "unknown message 'lau"), ("pong", ""),
                     ("error", "binary messages are ")]
    assert code == 1009  # message too big
    assert state["persons"][0]["track_id"] == 4


def test_a_websocket_from_another_origin_is_refused(served):
    server, _store, _path = served

    async def connect() -> int:
        async with aiohttp.ClientSession() as s:
            try:
                async with s.ws_connect(f"{server.url}ws/pad/_".replace("http", "ws", 1),
                                        headers={"Origin": "http://evil.example"}):
                    return 101
            except aiohttp.WSServerHandshakeError as exc:
                return exc.status

    assert _run(connect()) == 403


def test_the_bench_viewer_puts_the_page_on_and_takes_it_off_the_pipeline():
    import time
    from types import SimpleNamespace as NS

    import numpy as np

    from panodock.harness.bench.web_viewer import BenchViewer

    camera = NS(cx=80.0, cy=80.0, radius=70.0)
    pipeline = NS(parts=NS(store=ParamStore(GROUND_PARAMS), processor=NS(camera=camera), broadcaster=None),
                  settings=NS(pad_id=1, range_m=6.0), on_camera=[], on_status=[print], on_landing_state=[])
    viewer = BenchViewer(pipeline)
    try:
        assert pipeline.on_camera == [] and pipeline.on_status == [print]  # off: only what was there
        viewer.on()
        assert len(pipeline.on_camera) == 1 and len(pipeline.on_status) == 2
        processed = NS(seq=1, boxes=(), distances=(), tracks=(), persons=(), latency_s=0.01)
        image = np.zeros((160, 160, 3), np.uint8)
        end = time.monotonic() + 10
        while viewer.pictures == 0 and time.monotonic() < end:
            pipeline.on_camera[0](NS(image=image), processed)
            time.sleep(0.05)
        assert viewer.pictures >= 1 and viewer.states >= 1
        viewer.off()
        assert pipeline.on_camera == [] and pipeline.on_status == [print]
    finally:
        viewer.close()


def _no_constant(name: str):
    raise ValueError(f"{name} is not JSON")


def test_a_nan_from_a_source_reaches_the_page_as_null(served):
    server, _store, _path = served
    server.feeds["1"].on_status({"health": "HEALTHY", "online": True, "faults": [], "latency_ms": float("nan")})

    async def state() -> dict:
        async with aiohttp.ClientSession() as s:
            async with s.get(f"{server.url}api/pad/_/state") as r:
                return json.loads(await r.text(), parse_constant=_no_constant)  # strict JSON, as a browser's

    assert _run(state())["status"]["latency_ms"] is None
