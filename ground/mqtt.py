"""The pad on an MQTT broker: status, persons and the vehicle's landing state as JSON (aiomqtt).

Topics (``<pad>`` is ``PDG_PAD_ID``)::

    panodock/<pad>/status         retained; last will {"online": false, ...} (also sent on a clean stop)
    panodock/<pad>/persons        every processed frame the bridge gets to send (newest wins)
    panodock/<pad>/landing_state  the air unit's PANODOCK_LANDING_STATE as the pad received it

Payloads are built by the pure ``*_payload`` functions below. :class:`MqttBridge` runs its own
asyncio loop on a thread; ``publish_*`` never block and never raise: each topic keeps only its
newest message until it is sent, so nothing queues without bound. When the broker goes away the
bridge keeps trying to reconnect (backing off up to ``max_backoff_s``) and, once back, sends the
newest status first; the pipeline never waits for it.
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlsplit

from ground.broadcaster import PadHealth
from panodock.dialect import mavlink
from panodock.persons_codec import PadPerson

DEFAULT_PORT = 1883


def topic(pad_id: int, leaf: str) -> str:
    return f"panodock/{int(pad_id)}/{leaf}"


def parse_broker_url(url: str) -> tuple[str, int]:
    """``mqtt://host:port``, ``tcp://host:port``, ``host:port`` or ``host`` -> (host, port)."""
    text = url if "://" in url else f"mqtt://{url}"
    parts = urlsplit(text)
    if parts.scheme not in ("mqtt", "tcp") or not parts.hostname:
        raise ValueError(f"MQTT broker URL must look like mqtt://HOST[:PORT], got {url!r}")
    try:
        port = parts.port or DEFAULT_PORT
    except ValueError:
        raise ValueError(f"bad port in MQTT broker URL {url!r}") from None
    return parts.hostname, port


def _names(enum: str, bits: int | None = None, value: int | None = None) -> list[str]:
    prefix = enum + "_"
    out = []
    for code, entry in mavlink.enums[enum].items():
        if entry.name.endswith("ENUM_END"):
            continue
        if (bits is not None and code and bits & code) or (value is not None and code == value):
            out.append(entry.name[len(prefix):])
    return out


def status_payload(pad_id: int, health: PadHealth, *, persons_rate_hz: float, online: bool = True,
                   wall_time: float | None = None) -> dict[str, Any]:
    names = _names("PANODOCK_PAD_HEALTH", value=health.health)
    return {"pad_id": pad_id, "online": online, "health": names[0] if names else str(health.health),
            "health_code": health.health, "faults": _names("PANODOCK_PAD_FAULT", bits=health.faults),
            "detector_rate_hz": round(health.detector_rate_hz, 2), "latency_ms": health.latency_ms,
            "persons_rate_hz": round(persons_rate_hz, 2), "time": wall_time if wall_time is not None else time.time()}


def offline_payload(pad_id: int) -> dict[str, Any]:
    return {"pad_id": pad_id, "online": False, "health": "UNKNOWN", "health_code": 0, "faults": []}


def persons_payload(pad_id: int, persons: tuple[PadPerson, ...], *, frame_seq: int, latency_ms: int,
                    wall_time: float | None = None) -> dict[str, Any]:
    return {"pad_id": pad_id, "frame_seq": frame_seq, "latency_ms": latency_ms,
            "time": wall_time if wall_time is not None else time.time(),
            "persons": [{"track_id": p.track_id, "north": round(p.north, 3), "east": round(p.east, 3),
                         "distance": round(p.distance, 3), "confidence": round(p.confidence, 3)} for p in persons]}


def landing_state_payload(pad_id: int, msg: Any, *, wall_time: float | None = None) -> dict[str, Any]:
    names = _names("PANODOCK_MISSION_STATE", value=msg.state)
    cause = int(getattr(msg, "cause", 0))  # 0 (UNKNOWN) too from an air unit that predates the field
    causes = _names("PANODOCK_LANDING_CAUSE", value=cause)

    def num(v: float) -> float | None:
        return None if v != v else round(float(v), 3)  # NaN -> null

    return {"pad_id": pad_id, "state": names[0] if names else str(msg.state), "state_code": msg.state,
            "spot_north": num(msg.spot_north), "spot_east": num(msg.spot_east),
            "vehicle_north": num(msg.vehicle_north), "vehicle_east": num(msg.vehicle_east),
            "vehicle_down": num(msg.vehicle_down),
            "nearest_person_m": None if msg.nearest_person_dm == 0xFFFF else msg.nearest_person_dm / 10.0,
            "cause": causes[0] if causes else str(cause), "cause_code": cause,
            "time": wall_time if wall_time is not None else time.time()}


@dataclass
class BridgeStats:
    published: int = 0
    replaced: int = 0  # messages superseded by a newer one of their topic before they were sent
    connects: int = 0
    failures: int = 0


class MqttBridge:
    """Publishes to one broker from its own thread, reconnecting by itself (see module doc)."""

    def __init__(self, url: str, pad_id: int, *, identifier: str | None = None, keepalive_s: int = 5,
                 max_backoff_s: float = 5.0) -> None:
        self.host, self.port = parse_broker_url(url)
        self.pad_id = int(pad_id)
        self.identifier = identifier or f"panodock-pad{self.pad_id}-{uuid.uuid4().hex[:8]}"
        self.keepalive_s = keepalive_s
        self.max_backoff_s = max_backoff_s
        self.stats = BridgeStats()
        self.connected = False
        self._lock = threading.Lock()
        self._pending: dict[str, tuple[bytes, bool]] = {}
        self._last_status: bytes | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._wake: asyncio.Event | None = None
        self._stopping = False
        self._thread = threading.Thread(target=self._thread_main, name="mqtt-bridge", daemon=True)
        self._ready = threading.Event()

    # -- the pipeline's side ------------------------------------------------------------------
    def start(self) -> MqttBridge:
        self._thread.start()
        self._ready.wait(2.0)
        return self

    def publish_status(self, payload: Mapping[str, Any]) -> None:
        data = json.dumps(dict(payload)).encode()
        self._last_status = data
        self._put(topic(self.pad_id, "status"), data, True)

    def publish_persons(self, payload: Mapping[str, Any]) -> None:
        self._put(topic(self.pad_id, "persons"), json.dumps(dict(payload)).encode(), False)

    def publish_landing_state(self, payload: Mapping[str, Any]) -> None:
        self._put(topic(self.pad_id, "landing_state"), json.dumps(dict(payload)).encode(), False)

    def _put(self, name: str, data: bytes, retain: bool) -> None:
        with self._lock:
            if name in self._pending:
                self.stats.replaced += 1
            self._pending[name] = (data, retain)
        self._poke()

    def _poke(self) -> None:
        loop, wake = self._loop, self._wake
        if loop is not None and wake is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(wake.set)
            except RuntimeError:  # loop closing
                pass

    def stop(self, timeout: float = 3.0) -> None:
        """Send the offline status (retained), disconnect and end the thread."""
        self._stopping = True
        self._poke()
        self._thread.join(timeout)

    # -- the bridge's own thread ----------------------------------------------------------------
    def _thread_main(self) -> None:
        loop = asyncio.new_event_loop()
        self._loop = loop
        try:
            loop.run_until_complete(self._main())
        finally:
            loop.close()

    async def _main(self) -> None:
        import aiomqtt

        self._wake = asyncio.Event()
        self._ready.set()
        backoff = 0.2
        status_topic = topic(self.pad_id, "status")
        offline = json.dumps(offline_payload(self.pad_id)).encode()
        while not self._stopping:
            try:
                will = aiomqtt.Will(status_topic, offline, qos=1, retain=True)
                async with aiomqtt.Client(self.host, port=self.port, identifier=self.identifier, will=will,
                                          keepalive=self.keepalive_s, timeout=2.0) as client:
                    self.connected = True
                    self.stats.connects += 1
                    backoff = 0.2
                    if self._last_status is not None:
                        with self._lock:
                            self._pending.setdefault(status_topic, (self._last_status, True))
                    await self._send_loop(client)
                    await client.publish(status_topic, offline, qos=1, retain=True)
            except (aiomqtt.MqttError, OSError, asyncio.TimeoutError):
                self.stats.failures += 1
            finally:
                self.connected = False
            if not self._stopping:
                try:
                    await asyncio.wait_for(self._stopped_event(), timeout=backoff)
                except asyncio.TimeoutError:
                    pass
                backoff = min(self.max_backoff_s, backoff * 2)

    async def _stopped_event(self) -> None:
        while not self._stopping:
            assert self._wake is not None
            self._wake.clear()
            await self._wake.wait()

    async def _send_loop(self, client: Any) -> None:
        assert self._wake is not None
        while not self._stopping:
            try:
                await asyncio.wait_for(self._wake.wait(), timeout=1.0)
            except asyncio.TimeoutError:
                pass
            self._wake.clear()
            with self._lock:
                batch, self._pending = self._pending, {}
            for name, (data, retain) in batch.items():
                try:
                    await client.publish(name, data, qos=1 if retain else 0, retain=retain, timeout=2.0)
                except Exception:
                    if retain:  # keep the status for the next connection unless a newer one came
                        with self._lock:
                            self._pending.setdefault(name, (data, retain))
                    raise
                self.stats.published += 1
