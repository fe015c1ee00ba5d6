"""The operator page on a benchmarked pipeline, with one viewer on its websocket, switched on and off.

``panodock bench pipeline --web`` measures the pipeline in windows without the page (its hooks
taken off the pipeline, no viewer) and windows with it (hooks on, the page served, one viewer
taking every state and picture the server sends), so that both rates come from the same run.
"""

from __future__ import annotations

import asyncio
import threading
from typing import Any

from ground.web.access import WebAddress
from ground.web.live import serve
from ground.web.view_model import Zones


class BenchViewer:
    def __init__(self, pipeline: Any, *, view_hz: float = 10.0) -> None:
        self.pipeline = pipeline
        names = ("on_camera", "on_status", "on_landing_state")
        before = {name: list(getattr(pipeline, name)) for name in names}
        self.server = serve(pipeline, WebAddress("127.0.0.1", 0), zones=Zones(3.0, 1.0, 0.5), view_hz=view_hz)
        self._hooks = {name: [h for h in getattr(pipeline, name) if h not in before[name]] for name in names}
        self.pictures = 0
        self.states = 0
        self.picture_bytes = 0
        self.lingered = 0  # viewers still running 5 s after off()
        self._stop: threading.Event | None = None
        self._thread: threading.Thread | None = None
        self._connected = threading.Event()
        self.off()

    def on(self) -> None:
        """Hooks on and one viewer connected (returns once it is)."""
        self.off()
        for name, hooks in self._hooks.items():
            getattr(self.pipeline, name).extend(hooks)
        self._stop = threading.Event()
        self._connected.clear()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._view(self._stop)), name="bench-viewer",
                                        daemon=True)
        self._thread.start()
        self._connected.wait(5.0)

    def off(self) -> None:
        """The viewer gone and the page's hooks off the pipeline."""
        if self._stop is not None:
            self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
            self.lingered += self._thread.is_alive()
        self._thread = None
        for name, hooks in self._hooks.items():
            attached = getattr(self.pipeline, name)
            attached[:] = [h for h in attached if h not in hooks]

    def close(self) -> None:
        self.off()
        self.server.stop()

    async def _view(self, stop: threading.Event) -> None:
        import aiohttp

        url = self.server.url.replace("http://", "ws://", 1) + "ws/pad/_"
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(url) as ws:
                self._connected.set()
                while not stop.is_set():
                    try:
                        msg = await ws.receive(timeout=0.2)
                    except asyncio.TimeoutError:
                        continue
                    if stop.is_set():  # what came after off() is not counted
                        break
                    if msg.type == aiohttp.WSMsgType.BINARY:
                        self.pictures += 1
                        self.picture_bytes += len(msg.data)
                    elif msg.type == aiohttp.WSMsgType.TEXT:
                        self.states += msg.data.startswith('{"type": "state"')
                    else:
                        break
