"""A MAVLink component that serves one unit's parameters on a link (its own thread).

Units with their own receive loop call :meth:`ParamProtocol.handle` from there instead; this
server is for a link that carries nothing else (for example a GCS link of the ground unit).
"""

from __future__ import annotations

import threading

from panodock.clock import Clock, RealClock
from panodock.dialect import mavlink
from panodock.link import MavLink, PeriodicSender, heartbeat_sender
from panodock.params.protocol import ParamProtocol
from panodock.params.store import ParamStore


class ParamServer:
    def __init__(self, link: MavLink, store: ParamStore, *, mav_type: int = mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                 clock: Clock | None = None, poll_period_s: float = 0.01) -> None:
        self.link = link
        self.protocol = ParamProtocol(store, system_id=link.source_system,
                                      component_id=link.source_component)
        self._clock = clock or RealClock()
        self._mav_type = mav_type
        self._period = poll_period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="param-server", daemon=True)
        self._heartbeat: PeriodicSender | None = None

    def start(self) -> ParamServer:
        self._heartbeat = heartbeat_sender(self.link, mav_type=self._mav_type, clock=self._clock)
        self._thread.start()
        return self

    def _run(self) -> None:
        self._clock.register()
        try:
            while not self._stop.is_set():
                for msg in self.link.poll():
                    for reply in self.protocol.handle(msg):
                        self.link.send(reply)
                self._clock.sleep(self._period)
        finally:
            self._clock.unregister()

    def stop(self) -> None:
        self._stop.set()
        if self._heartbeat is not None:
            self._heartbeat.stop()
        self._thread.join(timeout=2.0)
