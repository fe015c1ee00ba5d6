"""The running ground pipeline on the operator page: ``panodock ground ... --web HOST:PORT``.

:func:`attach` hooks a :class:`~ground.web.feed.PadFeed` to a
:class:`~ground.pipeline.runner.GroundPipeline`: every processed frame is offered as a reference
(the picture is encoded on the web server's thread, only while watched), the status and the
landing state go in as the same payloads MQTT carries, and the parameters are the pipeline's own
store, so a change made on the page is applied by the pipeline exactly as a MAVLink PARAM_SET is.
"""

from __future__ import annotations

from typing import Any

from ground.mqtt import landing_state_payload, persons_payload, status_payload
from ground.web.access import WebAddress, new_token
from ground.web.feed import PadFeed
from ground.web.server import WebServer
from ground.web.view_model import Zones


def attach(pipeline: Any, *, zones: Zones | None = None, title: str | None = None) -> PadFeed:
    """A feed of ``pipeline`` (its frames, status, landing state and parameter store)."""
    store = pipeline.parts.store
    pad_id = int(store.get("PDG_PAD_ID"))
    feed = PadFeed(str(pad_id), title=title or f"pad {pad_id}", zones=zones, params=store)
    feed.set_range(float(store.get("PDG_RANGE")))
    camera_of = lambda: pipeline.parts.processor.camera  # noqa: E731 - the calibration in use now

    def on_camera(frame: Any, processed: Any) -> None:
        feed.on_persons(persons_payload(pipeline.settings.pad_id, processed.persons, frame_seq=processed.seq,
                                        latency_ms=int(processed.latency_s * 1000)))
        feed.on_camera(frame.image, processed, camera_of())

    last = {"t": None, "bytes": 0}

    def on_status(health: Any) -> None:
        b = pipeline.parts.broadcaster
        now = pipeline.clock.now()
        rate = b.sent_rate_hz(now) if b is not None else pipeline._rate.rate(now)
        payload = status_payload(pipeline.settings.pad_id, health, persons_rate_hz=rate)
        if b is not None:  # the link budget's use since the last status (the pad's own view only)
            if last["t"] is not None and now > last["t"]:
                payload["link_bytes_per_s"] = round((b.bytes_sent - last["bytes"]) / (now - last["t"]), 1)
            payload["link_budget_bytes_per_s"] = b.budget
            last.update(t=now, bytes=b.bytes_sent)
        feed.on_status(payload)
        feed.set_range(pipeline.settings.range_m)

    def on_landing_state(msg: Any) -> None:
        feed.on_landing_state(landing_state_payload(pipeline.settings.pad_id, msg))

    pipeline.on_camera.append(on_camera)
    pipeline.on_status.append(on_status)
    pipeline.on_landing_state.append(on_landing_state)
    return feed


def serve(pipeline: Any, address: WebAddress, *, zones: Zones | None = None, token: str | None = None,
          view_hz: float = 10.0) -> WebServer:
    """Attach a feed to ``pipeline`` and start the page on ``address`` (OSError when it cannot bind);
    ``token`` None: a new random one."""
    feed = attach(pipeline, zones=zones)
    return WebServer({feed.key: feed}, address, token=token or new_token(), view_hz=view_hz,
                     title=f"PanoDock pad {feed.key}").start()
