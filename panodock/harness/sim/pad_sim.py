"""A simulated pad: the ground unit's broadcaster fed by a :class:`PadWorld` instead of a camera.

It sends PANODOCK_PERSONS for every simulated frame (signed) and PANODOCK_PAD_STATUS at 1 Hz over
real UDP, answers TIMESYNC on the time base of its messages, learns the air unit's mission state
from its PANODOCK_LANDING_STATE messages (scenario triggers such as "when the vehicle starts
hovering"), and plays the scenario's pad events: silence, ill health, and a spoofer that sends
unsigned "nobody here" frames.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable

from ground.broadcaster import PadBroadcaster, PadHealth
from panodock.clock import Clock, RealClock
from panodock.dialect import mavlink
from panodock.link import MavLink
from panodock.persons_codec import PadPerson, PersonsFrame, encode_frame
from panodock.harness.sim.drone_fix_model import DroneFixSender
from panodock.harness.sim.pad_world import PadWorld
from panodock.signing import SigningConfig

_STATE_PREFIX = "PANODOCK_MISSION_STATE_"
STATE_NAMES = {value: entry.name[len(_STATE_PREFIX):]
               for value, entry in mavlink.enums["PANODOCK_MISSION_STATE"].items()
               if entry.name.startswith(_STATE_PREFIX) and not entry.name.endswith("ENUM_END")}


class PadSimulator:
    def __init__(self, world: PadWorld, *, url: str, key: bytes | None, pad_id: int = 1,
                 clock: Clock | None = None, system_id: int = 200, t0: float | None = None,
                 perceive: Callable[[float], tuple[PadPerson, ...]] | None = None,
                 drone_fixes: DroneFixSender | None = None) -> None:
        self.world = world
        self.perceive = perceive or world.perceive  # truth + error model, or the camera pipeline
        self.clock = clock or RealClock()
        signing = SigningConfig(key) if key is not None else None
        self.link = MavLink(url, source_system=system_id, source_component=100, signing=signing)
        self.spoofer = MavLink(url, source_system=system_id, source_component=100)  # unsigned
        cfg = world.perception
        self.broadcaster = PadBroadcaster(self.link, pad_id=pad_id, budget_bytes_per_s=2880.0,
                                          max_rate_hz=cfg.rate_hz)
        self.pad_id = pad_id
        self.drone_fixes = drone_fixes
        self.reported_down: float | None = None  # the vehicle's height report (pad frame, down), for the fixes
        self.states_seen: list[tuple[float, str]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="pad-sim", daemon=True)
        self._spoof_seq = 40000
        self._t0 = t0

    def start(self) -> PadSimulator:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.link.close()
        self.spoofer.close()

    def _run(self) -> None:
        clock, world = self.clock, self.world
        clock.register()
        try:
            start = clock.now() if self._t0 is None else self._t0
            period = 1.0 / world.perception.rate_hz
            next_frame, next_status = start, start
            while not self._stop.is_set() and not getattr(clock, "stopped", False):
                now = clock.now()
                t = now - start
                self._read_link(t, start)
                boot_ms = int(t * 1000)
                if now >= next_status:
                    next_status += 1.0
                    if world.pad_sends(t):
                        healthy = world.pad_healthy(t)
                        self.broadcaster.send_status(PadHealth(
                            health=mavlink.PANODOCK_PAD_HEALTH_HEALTHY if healthy else mavlink.PANODOCK_PAD_HEALTH_UNHEALTHY,
                            faults=mavlink.PANODOCK_PAD_FAULT_SIMULATED | (0 if healthy else mavlink.PANODOCK_PAD_FAULT_CAMERA_STALLED),
                            detector_rate_hz=world.perception.rate_hz,
                            latency_ms=int(world.perception.latency_s * 1000)), now=now, time_boot_ms=boot_ms)
                if now >= next_frame:
                    next_frame += period
                    persons = self.perceive(t)
                    if world.pad_sends(t):
                        self.broadcaster.publish(persons, now=now, capture_time=now - world.perception.latency_s,
                                                 time_boot_ms=boot_ms)
                        self._send_fix(t, now, boot_ms)
                    if world.active("spoof_clear", t):
                        self._spoof(boot_ms)
                clock.sleep_until(min(next_frame, next_status))
        finally:
            clock.unregister()

    def _send_fix(self, t: float, now: float, boot_ms: int) -> None:
        """The camera's fix of the vehicle in this frame (from the truth), when it sees it."""
        if self.drone_fixes is None or not self.world.pad_healthy(t):
            return
        fix = self.drone_fixes.frame(boot_ms, self.reported_down)
        if fix is not None:
            self.broadcaster.publish_fix(fix, now=now, capture_time=now)

    def _spoof(self, boot_ms: int) -> None:
        """An attacker's unsigned frame claiming the zone is clear (and a healthy status)."""
        self._spoof_seq = (self._spoof_seq + 1) & 0xFFFF
        for msg in encode_frame(PersonsFrame(self.pad_id, self._spoof_seq, boot_ms, 0, ())):
            self.spoofer.send(msg)
        self.spoofer.send(mavlink.MAVLink_panodock_pad_status_message(
            boot_ms, 0, 2**31 - 1, 2**31 - 1, 0, 3000, 10, 320, 320, 320, 0, 60, self.pad_id,
            mavlink.PANODOCK_PAD_HEALTH_HEALTHY, 30))

    def _read_link(self, t: float, start: float) -> None:
        for msg in self.link.poll():
            if msg.get_type() == "TIMESYNC" and self.world.pad_sends(t):
                self.broadcaster.answer_timesync(msg, pad_time_s=self.clock.now() - start)
            elif msg.get_type() == "PANODOCK_LANDING_STATE":
                if math.isfinite(msg.vehicle_down):
                    self.reported_down = float(msg.vehicle_down)
                name = STATE_NAMES.get(msg.state)
                if name and (not self.states_seen or self.states_seen[-1][1] != name):
                    self.states_seen.append((t, name))
                    self.world.note_state(name, t)
