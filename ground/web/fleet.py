"""Every pad on an MQTT broker as a feed of the operator page: ``panodock view --mqtt URL``.

Subscribes to the topics the ground unit publishes (:mod:`ground.mqtt`: ``panodock/<pad>/status``,
``.../persons``, ``.../landing_state``) and keeps one :class:`~ground.web.feed.PadFeed` per pad
id, made when the pad is first heard. A message that is not one of these topics, not a pad id of
1..255, over 64 KiB or not a JSON object is dropped and counted (``rejected``); the listener goes on.
Runs its own asyncio loop on a thread, reconnecting with back-off when the broker goes away.
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
import uuid
from collections.abc import Callable, MutableMapping
from typing import Any

from ground.mqtt import parse_broker_url
from ground.web.feed import PadFeed
from ground.web.view_model import Zones

TOPICS = ("panodock/+/status", "panodock/+/persons", "panodock/+/landing_state")
MAX_PAYLOAD = 64 * 1024


class FleetListener:
    def __init__(self, url: str, feeds: MutableMapping[str, PadFeed], *, zones: Zones | None = None,
                 clock: Callable[[], float] = time.monotonic, max_backoff_s: float = 5.0) -> None:
        self.host, self.port = parse_broker_url(url)
        self.feeds = feeds
        self.zones = zones
        self.clock = clock
        self.max_backoff_s = max_backoff_s
        self.received = 0
        self.rejected = 0
        self.last_rejection = ""
        self.connected = False
        self._loop: asyncio.AbstractEventLoop | None = None
        self._task: asyncio.Task | None = None
        self._thread = threading.Thread(target=self._thread_main, name="fleet-mqtt", daemon=True)

    def start(self) -> FleetListener:
        self._thread.start()
        return self

    def stop(self) -> None:
        loop, task = self._loop, self._task
        if loop is not None and task is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(task.cancel)
            except RuntimeError:
                pass
        self._thread.join(5.0)

    # -- one message (no I/O) ----------------------------------------------------------------------
    def handle(self, topic: str, payload: bytes) -> bool:
        """Take one message; False (counted, with the reason) when it is not one a pad publishes."""
        parts = topic.split("/")
        reason = None
        body: Any = None
        if len(parts) != 3 or parts[0] != "panodock" or parts[2] not in ("status", "persons", "landing_state"):
            reason = f"{topic[:60]!r}: not a pad topic"
        elif not parts[1].isdigit() or not 1 <= int(parts[1]) <= 255:
            reason = f"{topic[:60]!r}: pad id must be 1..255"
        elif len(payload) > MAX_PAYLOAD:
            reason = f"{topic}: payload of {len(payload)} bytes is over {MAX_PAYLOAD}"
        else:
            try:
                body = json.loads(payload)
            except (ValueError, UnicodeDecodeError):
                reason = f"{topic}: payload is not JSON"
            if body is not None and not isinstance(body, dict):
                reason = f"{topic}: payload is not a JSON object"
        if reason is not None or body is None:
            self.rejected += 1
            self.last_rejection = reason or f"{topic}: empty payload"
            return False
        key = str(int(parts[1]))
        feed = self.feeds.get(key)
        if feed is None:
            feed = PadFeed(key, title=f"pad {key}", zones=self.zones, clock=self.clock)
            self.feeds[key] = feed
        leaf = parts[2]
        if leaf == "status":
            feed.on_status(body)
        elif leaf == "persons":
            feed.on_persons(body)
        else:
            feed.on_landing_state(body)
        self.received += 1
        return True

    # -- the listener's own thread ---------------------------------------------------------------
    def _thread_main(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            self._task = loop.create_task(self._main())
            loop.run_until_complete(self._task)
        except asyncio.CancelledError:
            pass
        finally:
            loop.close()

    async def _main(self) -> None:
        import aiomqtt

        backoff = 0.2
        identifier = f"panodock-view-{uuid.uuid4().hex[:8]}"
        while True:
            try:
                async with aiomqtt.Client(self.host, port=self.port, identifier=identifier, timeout=2.0) as client:
                    for name in TOPICS:
                        await client.subscribe(name)
                    self.connected = True
                    backoff = 0.2
                    async for message in client.messages:
                        payload = message.payload if isinstance(message.payload, (bytes, bytearray)) else b""
                        self.handle(str(message.topic), bytes(payload))
            except (aiomqtt.MqttError, OSError, asyncio.TimeoutError):
                pass
            finally:
                self.connected = False
            await asyncio.sleep(backoff)
            backoff = min(self.max_backoff_s, backoff * 2)
