"""A battery that drains with time and more with thrust, and PX4's warning levels for it."""

from __future__ import annotations

from panodock.harness.px4 import modes as m

IDLE_LOAD = 0.02  # fraction of hover power drawn while disarmed (avionics)


def charge_state(remaining: float, low: float, critical: float, emergency: float) -> int:
    """MAV_BATTERY_CHARGE_STATE for ``remaining`` (fraction) with PX4's thresholds."""
    if remaining < emergency:
        return m.CHARGE_STATE_EMERGENCY
    if remaining < critical:
        return m.CHARGE_STATE_CRITICAL
    if remaining < low:
        return m.CHARGE_STATE_LOW
    return m.CHARGE_STATE_OK


class BatteryModel:
    """Remaining charge (fraction) of a ``cells``-S LiPo that lasts ``flight_time_s`` at hover."""

    def __init__(
        self,
        *,
        flight_time_s: float = 1200.0,
        capacity_mah: float = 5000.0,
        cells: int = 4,
        hover_current_a: float = 15.0,
    ) -> None:
        if flight_time_s <= 0 or capacity_mah <= 0 or cells <= 0 or hover_current_a <= 0:
            raise ValueError("battery flight time, capacity, cells and hover current must be > 0")
        self.flight_time_s = float(flight_time_s)
        self.capacity_mah = float(capacity_mah)
        self.cells = int(cells)
        self.hover_current_a = float(hover_current_a)
        self.remaining = 1.0
        self.load = IDLE_LOAD

    def set_remaining(self, fraction: float) -> None:
        fraction = float(fraction)
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"battery fraction must be within [0, 1], got {fraction}")
        self.remaining = fraction

    def drain(self, dt: float, load: float) -> None:
        """Use ``dt`` seconds of charge at ``load`` (1 = hover thrust)."""
        self.load = max(load, IDLE_LOAD)
        self.remaining = max(0.0, self.remaining - dt * self.load / self.flight_time_s)

    @property
    def cell_voltage(self) -> float:
        return 3.5 + 0.7 * self.remaining - 0.1 * (self.load - IDLE_LOAD)

    @property
    def voltage(self) -> float:
        return self.cells * self.cell_voltage

    @property
    def current_a(self) -> float:
        return self.hover_current_a * self.load

    @property
    def consumed_mah(self) -> float:
        return (1.0 - self.remaining) * self.capacity_mah

    @property
    def time_remaining_s(self) -> float:
        return self.remaining * self.flight_time_s / max(self.load, 1.0)
