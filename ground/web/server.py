"""The operator page's web server (aiohttp), on its own thread and event loop.

Routes::

    GET  /                         the pad page (one pad) or the fleet page (``fleet=True``)
    GET  /pad/{key}                the page of one pad
    GET  /static/{file}            the page's script and style
    GET  /ws/pad/{key}             websocket: {"type": "state", ...} at the view rate; when the pad has a
                                   camera, {"type": "camera", boxes...} followed by the JPEG (binary)
    GET  /ws/fleet                 websocket: {"type": "fleet", "pads": [card, ...]} twice a second
    GET  /api/pad/{key}/state      the state object once (JSON)
    GET  /api/pad/{key}/params     the parameters, ranges and documentation (JSON)
    POST /api/pad/{key}/params/{N} {"value": NUMBER} with ``Authorization: Bearer TOKEN`` (see
                                   :mod:`ground.web.access`; the rules are :mod:`ground.web.params_api`)

``key`` ``_`` is the only pad of a one-pad server. Frames are encoded only while someone watches,
at most at the view rate, on one worker thread; each viewer gets the newest state and picture when
its socket has taken the last one, so a slow viewer gets fewer frames and never holds up the pad.
Client messages on a websocket: ``{"type": "ping"}`` and ``{"type": "camera", "on": BOOL}``; any
other is answered with ``{"type": "error", "reason": ...}``; one over 4 KiB closes that socket (1009).
"""

from __future__ import annotations

import asyncio
import json
import math
import threading
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from aiohttp import WSMsgType, web

from ground.web import params_api
from ground.web.access import WebAddress, change_refusal, view_refusal
from ground.web.feed import PadFeed
from ground.web.jpeg import DEFAULT_WIDTH, encode

STATIC = Path(__file__).with_name("static")
STATIC_FILES = {"pad.js": "text/javascript", "fleet.js": "text/javascript", "style.css": "text/css"}
MAX_BODY = 16 * 1024
MAX_WS_MESSAGE = 4096
_SECURITY_HEADERS = {
    "Content-Security-Policy": "default-src 'self'; img-src 'self' blob: data:; connect-src 'self'; "
                               "frame-ancestors 'none'",
    "X-Frame-Options": "DENY", "Referrer-Policy": "no-referrer", "Cache-Control": "no-store",
    "X-Content-Type-Options": "nosniff",
}


class WebServer:
    def __init__(self, feeds: Mapping[str, PadFeed], address: WebAddress, *, token: str, fleet: bool = False,
                 view_hz: float = 10.0, jpeg_width: int = DEFAULT_WIDTH, title: str = "PanoDock") -> None:
        if not 0.5 <= view_hz <= 30.0:
            raise ValueError(f"view rate {view_hz} Hz: use 0.5 to 30")
        self.feeds = feeds
        self.address = address
        self.token = token
        self.fleet = fleet
        self.view_period = 1.0 / view_hz
        self.jpeg_width = jpeg_width
        self.title = title
        self.port = address.port
        self.viewers = 0
        self.refused = 0
        self._watching: dict[str, int] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop_event: asyncio.Event | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="web-encode")
        self._thread = threading.Thread(target=self._thread_main, name="web-server", daemon=True)

    # -- lifecycle -------------------------------------------------------------------------------
    def start(self) -> WebServer:
        """Bind and serve; OSError (one line) when the address cannot be bound."""
        self._thread.start()
        self._ready.wait(10.0)
        if self._error is not None:
            raise OSError(f"web page on {self.address.host}:{self.address.port}: {self._error}")
        return self

    @property
    def url(self) -> str:
        return WebAddress(self.address.host, self.port).url()

    def stop(self) -> None:
        loop, event = self._loop, self._stop_event
        if loop is not None and event is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(event.set)
            except RuntimeError:
                pass
        self._thread.join(5.0)
        self._pool.shutdown(wait=False, cancel_futures=True)

    def _thread_main(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            loop.run_until_complete(self._main())
        except BaseException as exc:  # noqa: BLE001 - reported by start()
            self._error = exc
        finally:
            self._ready.set()
            loop.close()

    async def _main(self) -> None:
        self._stop_event = asyncio.Event()
        app = web.Application(client_max_size=MAX_BODY, middlewares=[self._guard])
        app.add_routes([web.get("/", self._index), web.get("/pad/{key}", self._pad_page),
                        web.get("/static/{name}", self._static), web.get("/ws/pad/{key}", self._pad_ws),
                        web.get("/ws/fleet", self._fleet_ws), web.get("/api/pad/{key}/state", self._state),
                        web.get("/api/pad/{key}/params", self._params),
                        web.post("/api/pad/{key}/params/{name}", self._set_param)])
        runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await runner.setup()
        try:
            site = web.TCPSite(runner, self.address.host, self.address.port)
            await site.start()
            self.port = runner.addresses[0][1]
            self._ready.set()
            encoder = asyncio.create_task(self._encode_loop())
            await self._stop_event.wait()
            encoder.cancel()
        finally:
            await runner.cleanup()

    # -- guards ----------------------------------------------------------------------------------
    def _middleware_response(self, status: int, reason: str):
        self.refused += 1
        return web.json_response({"ok": False, "reason": reason}, status=status, headers=_SECURITY_HEADERS)

    @web.middleware
    async def _guard(self, request, handler):
        refusal = view_refusal(request.headers, self.address)
        if refusal is not None:
            return self._middleware_response(403, refusal)
        response = await handler(request)
        if not isinstance(response, web.WebSocketResponse):
            response.headers.update(_SECURITY_HEADERS)
        return response

    def _feed(self, key: str) -> PadFeed | None:
        if key == "_" and len(self.feeds) == 1:
            return next(iter(self.feeds.values()))
        return self.feeds.get(key)

    # -- pages -----------------------------------------------------------------------------------
    async def _index(self, request):
        return self._html("fleet.html" if self.fleet else "pad.html")

    async def _pad_page(self, request):
        return self._html("pad.html")

    def _html(self, name: str):
        text = (STATIC / name).read_text(encoding="utf-8").replace("{{TITLE}}", self.title)
        return web.Response(text=text, content_type="text/html")

    async def _static(self, request):
        name = request.match_info["name"]
        if name not in STATIC_FILES:
            raise web.HTTPNotFound(text="no such file")
        return web.Response(text=(STATIC / name).read_text(encoding="utf-8"), content_type=STATIC_FILES[name])

    # -- JSON API --------------------------------------------------------------------------------
    async def _state(self, request):
        feed = self._feed(request.match_info["key"])
        if feed is None:
            return web.json_response({"ok": False, "reason": "no such pad"}, status=404)
        return web.json_response(feed.snapshot(), dumps=_dumps)

    async def _params(self, request):
        feed = self._feed(request.match_info["key"])
        if feed is None or feed.params is None:
            return web.json_response({"ok": False, "reason": "this pad's parameters are not served here"},
                                     status=404)
        return web.json_response({"ok": True, "unit": feed.params.table.unit, "params": params_api.listing(feed.params)})

    async def _set_param(self, request):
        feed = self._feed(request.match_info["key"])
        name = request.match_info["name"]
        if feed is None or feed.params is None:
            return self._refuse(None, 404, name, "this pad's parameters are not served here")
        refusal = change_refusal(request.headers, self.token, self.address)
        if refusal is not None:
            return self._refuse(feed, refusal[0], name, refusal[1])
        if request.content_type != "application/json":
            return self._refuse(feed, 415, name, "the body must be JSON (Content-Type: application/json)")
        try:
            body = json.loads(await request.text())
        except web.HTTPRequestEntityTooLarge:
            return self._refuse(feed, 413, name, f"the body is over {MAX_BODY} bytes: nothing changed")
        except (ValueError, UnicodeDecodeError):
            return self._refuse(feed, 400, name, "the body is not valid JSON: nothing changed")
        status, answer = params_api.apply_change(feed.params, name, body)
        if status != 200:
            return self._refuse(feed, status, name, answer["reason"])
        feed.note("param", f"{answer['reason']} (set from the web page)")
        return web.json_response(answer)

    def _refuse(self, feed: PadFeed | None, status: int, name: str, reason: str):
        self.refused += 1
        if feed is not None:
            feed.note("refused", f"{name}: refused: {reason}")
        return web.json_response({"ok": False, "name": name, "reason": reason}, status=status)

    # -- websockets ------------------------------------------------------------------------------
    async def _pad_ws(self, request):
        feed = self._feed(request.match_info["key"])
        if feed is None:
            return web.json_response({"ok": False, "reason": "no such pad"}, status=404)
        ws = web.WebSocketResponse(max_msg_size=MAX_WS_MESSAGE, heartbeat=20.0)
        await ws.prepare(request)
        camera = {"on": True}
        self.viewers += 1
        self._watching[feed.key] = self._watching.get(feed.key, 0) + 1
        pusher = asyncio.create_task(self._push(ws, feed, camera))
        try:
            await _answer_viewer(ws, camera)
        finally:
            pusher.cancel()
            self.viewers -= 1
            self._watching[feed.key] -= 1
        return ws

    async def _push(self, ws, feed: PadFeed, camera: dict[str, bool]) -> None:
        last = -1
        try:
            while not ws.closed:
                await ws.send_str(_dumps({"type": "state", **feed.snapshot()}))
                jpeg = feed.jpeg
                if camera["on"] and jpeg is not None and jpeg.seq != last:
                    await ws.send_str(json.dumps({"type": "camera", "seq": jpeg.seq, "width": jpeg.width,
                                                  "height": jpeg.height, **jpeg.overlay}))
                    await ws.send_bytes(jpeg.data)
                    last = jpeg.seq
                await asyncio.sleep(self.view_period)
        except (ConnectionError, RuntimeError):
            pass  # the viewer went away

    async def _fleet_ws(self, request):
        ws = web.WebSocketResponse(max_msg_size=MAX_WS_MESSAGE, heartbeat=20.0)
        await ws.prepare(request)

        async def push() -> None:
            try:
                while not ws.closed:
                    pads = [feed.summary() for feed in list(self.feeds.values())]
                    await ws.send_str(_dumps({"type": "fleet", "title": self.title, "pads": pads}))
                    await asyncio.sleep(0.5)
            except (ConnectionError, RuntimeError):
                pass

        pusher = asyncio.create_task(push())
        try:
            await _answer_viewer(ws, {"on": False})
        finally:
            pusher.cancel()
        return ws

    async def _encode_loop(self) -> None:
        loop = asyncio.get_running_loop()
        seq = 0
        while True:
            await asyncio.sleep(self.view_period)
            for key, feed in list(self.feeds.items()):
                if not self._watching.get(key):
                    continue
                raw = feed.take_raw()
                if raw is None:
                    continue
                seq += 1
                try:
                    jpeg = await loop.run_in_executor(self._pool, lambda r=raw, s=seq: encode(r, s, width=self.jpeg_width))
                except (ValueError, RuntimeError) as exc:
                    feed.note("camera", f"picture not encoded: {exc}")
                    continue
                feed.put_jpeg(jpeg)


def _dumps(obj: Any) -> str:
    """JSON a browser can parse: a NaN or infinity that came in from a source is sent as null."""
    try:
        return json.dumps(obj, allow_nan=False)
    except ValueError:
        return json.dumps(_finite(obj), allow_nan=False)


def _finite(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


async def _answer_viewer(ws: web.WebSocketResponse, camera: dict[str, bool]) -> None:
    """Answer a viewer's messages until it goes (a send to a closing socket ends it quietly)."""
    try:
        async for msg in ws:
            if msg.type == WSMsgType.TEXT:
                answer = _client_message(msg.data, camera)
                if answer is not None:
                    await ws.send_str(json.dumps(answer))
            elif msg.type == WSMsgType.BINARY:
                await ws.send_str(json.dumps({"type": "error", "reason": "binary messages are not accepted"}))
            else:
                break
    except (ConnectionError, RuntimeError):
        pass


def _client_message(text: str, camera: dict[str, bool]) -> dict[str, Any] | None:
    """The answer to one text message from a viewer (None: nothing to answer)."""
    try:
        msg = json.loads(text)
    except ValueError:
        return {"type": "error", "reason": "not JSON: messages are objects like {\"type\": \"ping\"}"}
    if not isinstance(msg, dict) or not isinstance(msg.get("type"), str):
        return {"type": "error", "reason": "a message is a JSON object with a \"type\""}
    if msg["type"] == "ping":
        return {"type": "pong"}
    if msg["type"] == "camera" and isinstance(msg.get("on"), bool):
        camera["on"] = msg["on"]
        return None
    return {"type": "error", "reason": f"unknown message {str(msg['type'])[:40]!r} (known: ping, camera)"}
