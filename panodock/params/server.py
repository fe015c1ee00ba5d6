"""A MAVLink component that serves one unit's parameters on a link (its own thread).

Units with their own receive loop call :meth:`ParamProtocol.handle` from there instead; this
server is for a link that carries nothing else (for example a GCS link of the ground unit).
"""

from __future__ import annotations

from panodock.clock import Clock, PeriodicTask, RealClock
from panodock.dialect import mavlink
from panodock.link import MavLink, heartbeat_sender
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
        self._poller = PeriodicTask(self._serve_once, poll_period_s, clock=self._clock, name="param-server")
        self._heartbeat: PeriodicTask | None = None

    def start(self) -> ParamServer:
        self._heartbeat = heartbeat_sender(self.link, mav_type=self._mav_type, clock=self._clock)
        self._poller.start()
        return self

    def _serve_once(self) -> None:
        for msg in self.link.poll():
            for reply in self.protocol.handle(msg):
                self.link.send(reply)

    def stop(self) -> None:
        self._poller.stop()
        if self._heartbeat is not None:
            self._heartbeat.stop()
