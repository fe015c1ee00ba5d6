"""When the battery is too low to hover (pure): PX4's own verdict, or the remaining fraction at or
below ``battery_low_fraction`` (PDA_BAT_LOW)."""

from __future__ import annotations

from air.mission_config import MissionConfig
from air.mission_types import VehicleSnapshot


def battery_is_low(vehicle: VehicleSnapshot, config: MissionConfig) -> bool:
    """PX4 says LOW or worse, or the remaining fraction is at/below ``battery_low_fraction``."""
    fraction = vehicle.battery_remaining
    return vehicle.battery_low or (fraction is not None and fraction <= config.battery_low_fraction)


def battery_text(vehicle: VehicleSnapshot) -> str:
    """The battery state in words, for event reasons."""
    parts = []
    if vehicle.battery_remaining is not None:
        parts.append(f"{vehicle.battery_remaining * 100:.0f} %")
    if vehicle.battery_low:
        parts.append("PX4 reports LOW")
    return ", ".join(parts) or "unknown level"
