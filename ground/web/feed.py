"""One pad as the web server serves it: its :class:`~ground.web.view_model.PadView` behind a lock,
the newest camera frame waiting to be encoded, the newest JPEG, and (live only) its parameters.

Producers (the pipeline's threads, an MQTT client, a replay) call the ``on_*`` methods; each only
stores a reference or a small dict under the lock and returns, so a producer never waits for a
viewer. The server encodes the newest frame when a viewer wants one (:mod:`ground.web.jpeg`); a
frame that arrives before the last one was encoded replaces it (counted in ``frames_replaced``).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from ground.web.view_model import DroneFix, PadView, Zones
from panodock.params import ParamStore


@dataclass(frozen=True)
class RawFrame:
    """A frame to show: the image (BGR, not copied), its processed result and camera model."""

    image: Any
    processed: Any
    camera: Any
    t: float


@dataclass(frozen=True)
class Jpeg:
    """One encoded picture and the overlay of its boxes, in the picture's pixels."""

    seq: int
    data: bytes
    overlay: dict[str, Any]
    width: int
    height: int


class PadFeed:
    def __init__(self, key: str, *, title: str, zones: Zones | None = None, params: ParamStore | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.key = key
        self.clock = clock
        self.params = params
        self._lock = threading.Lock()
        self.view = PadView(key=key, title=title, zones=zones, started_at=clock())
        self._raw: RawFrame | None = None
        self._raw_seq = 0
        self.jpeg: Jpeg | None = None
        self.frames_offered = 0
        self.frames_replaced = 0
        self.frames_encoded = 0

    # -- producers -------------------------------------------------------------------------------
    def on_status(self, payload: Mapping[str, Any], *, now: float | None = None) -> None:
        with self._lock:
            self.view.on_status(payload, self.clock() if now is None else now)

    def on_persons(self, payload: Mapping[str, Any], *, now: float | None = None) -> None:
        with self._lock:
            self.view.on_persons(payload, self.clock() if now is None else now)

    def on_landing_state(self, payload: Mapping[str, Any], *, reason: str | None = None,
                         now: float | None = None) -> None:
        with self._lock:
            self.view.on_landing_state(payload, self.clock() if now is None else now, reason=reason)

    def on_drone_fix(self, fix: DroneFix | None) -> None:
        """The slot for the pad-relative drone fix (not yet carried by the dialect)."""
        with self._lock:
            self.view.drone_fix(fix)

    def on_camera(self, image: Any, processed: Any, camera: Any) -> None:
        """Offer the newest frame for the picture (a reference only; encoded later, if watched)."""
        raw = RawFrame(image, processed, camera, self.clock())
        with self._lock:
            if self._raw is not None:
                self.frames_replaced += 1
            self._raw = raw
            self._raw_seq += 1
            self.frames_offered += 1

    def note(self, kind: str, text: str) -> None:
        with self._lock:
            self.view.note(self.clock(), kind, text)

    def set_range(self, range_m: float | None) -> None:
        with self._lock:
            self.view.range_m = range_m

    # -- the server ------------------------------------------------------------------------------
    def take_raw(self) -> RawFrame | None:
        """The newest frame not yet taken (None when there is none)."""
        with self._lock:
            raw, self._raw = self._raw, None
            return raw

    def put_jpeg(self, jpeg: Jpeg) -> None:
        with self._lock:
            self.jpeg = jpeg
            self.frames_encoded += 1

    def snapshot(self) -> dict[str, Any]:
        with self._lock:
            snap = self.view.snapshot(self.clock())
            snap["camera"] = {"available": self.jpeg is not None or self._raw is not None,
                              "encoded": self.frames_encoded, "replaced": self.frames_replaced}
            snap["editable"] = self.params is not None
            return snap

    def summary(self) -> dict[str, Any]:
        with self._lock:
            return self.view.summary(self.clock())
