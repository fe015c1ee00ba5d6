"""Flat-earth conversion between the simulated PX4's local NED frame and latitude/longitude/AMSL."""

from __future__ import annotations

import math

from panodock.harness.px4.dynamics import Vec3

EARTH_RADIUS_M = 6378137.0


def local_to_global(origin: tuple[float, float, float], ned: Vec3) -> tuple[float, float, float]:
    """Latitude, longitude (deg) and AMSL altitude (m) of a local NED point."""
    lat0, lon0, alt0 = origin
    lat = lat0 + math.degrees(ned[0] / EARTH_RADIUS_M)
    lon = lon0 + math.degrees(ned[1] / (EARTH_RADIUS_M * math.cos(math.radians(lat0))))
    return (lat, lon, alt0 - ned[2])


def global_to_local(origin: tuple[float, float, float], lat: float, lon: float, alt: float) -> Vec3:
    """The local NED point of a latitude, longitude (deg) and AMSL altitude (m)."""
    lat0, lon0, alt0 = origin
    north = math.radians(lat - lat0) * EARTH_RADIUS_M
    east = math.radians(lon - lon0) * EARTH_RADIUS_M * math.cos(math.radians(lat0))
    return (north, east, alt0 - alt)
