"""The setpoint streamer (air/vehicle.py): a velocity-only setpoint left unrenewed stops the vehicle."""

from __future__ import annotations

from air.mission_types import Setpoint
from air.vehicle import SetpointStreamer


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


class Vehicle:
    def __init__(self) -> None:
        self.clock = Clock()
        self.sent: list[Setpoint] = []

    def send_setpoint(self, sp: Setpoint) -> None:
        self.sent.append(sp)


def test_a_velocity_setpoint_left_unrenewed_is_sent_without_its_horizontal_velocity() -> None:
    vehicle = Vehicle()
    streamer = SetpointStreamer(vehicle, 20.0)
    loop = Setpoint(None, velocity=(0.3, -0.2, 0.5), yaw=1.0)
    streamer.setpoint = loop
    vehicle.clock.t = 0.5
    streamer._tick()  # renewed 0.5 s ago: sent as it is
    vehicle.clock.t = 0.55
    streamer._tick()  # the mission's tick has stalled: stop where it is, the descent's speed kept
    assert vehicle.sent == [loop, Setpoint(None, velocity=(0.0, 0.0, 0.5), yaw=1.0)]
    streamer.setpoint = loop  # renewed: as it is again
    streamer._tick()
    assert vehicle.sent[-1] == loop


def test_a_position_setpoint_is_streamed_however_old() -> None:
    vehicle = Vehicle()
    streamer = SetpointStreamer(vehicle, 20.0)
    hold = Setpoint((1.0, 2.0, -3.0))
    streamer.setpoint = hold
    vehicle.clock.t = 60.0
    streamer._tick()
    assert vehicle.sent == [hold]
