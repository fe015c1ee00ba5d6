"""The navigation commands PX4 answers besides arming and mode changes, as measured on PX4 SITL.

DO_CHANGE_SPEED (178) and DO_SET_HOME (179) are accepted; MISSION_START (300) is denied without a
valid mission ("Mission start denied! No valid mission"), else switches to AUTO.MISSION from item
param1 and arms; DO_REPOSITION (192) switches to Hold (with MAV_DO_REPOSITION_FLAGS_CHANGE_MODE)
and loiters at the given position; DO_ORBIT (34) switches to Orbit (POSCTL sub mode 1), disarmed
too. Positions come as latitude/longitude (deg, NaN: here) and AMSL altitude (m, NaN: current).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from panodock.harness.px4 import modes as m
from panodock.harness.px4.dynamics import Vec3
from panodock.harness.px4.modes import StatusText
from panodock.harness.px4.navigator import Orbit

if TYPE_CHECKING:
    from panodock.harness.px4.model import Px4Model

REPOSITION_CHANGE_MODE = 1  # MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
DEFAULT_ORBIT_RADIUS = 10.0  # m, when param1 is not given
DEFAULT_ORBIT_SPEED = 1.0  # m/s


def target_point(model: Px4Model, lat: float, lon: float, alt: float) -> Vec3:
    """The local point of a command's position; NaN parts keep the current estimate's."""
    here = model.position_ned
    if math.isfinite(lat) and math.isfinite(lon):
        x, y, _ = model.global_to_local(lat, lon, 0.0)
    else:
        x, y = here[0], here[1]
    z = model.global_to_local(0.0, 0.0, alt)[2] if math.isfinite(alt) else here[2]
    return (x, y, z)


def handle(model: Px4Model, now: float, command: int, p: Sequence[float], source: int
           ) -> tuple[int, list[StatusText]] | None:
    """(MAV_RESULT, STATUSTEXTs) for the commands of this module; None for any other."""
    texts: list[StatusText] = []
    if command == m.CMD_DO_CHANGE_SPEED:
        if math.isfinite(p[1]) and p[1] > 0:
            model._nav.cruise_speed = p[1]
        elif math.isfinite(p[1]) and p[1] == -1:
            model._nav.cruise_speed = None
        return m.MAV_RESULT_ACCEPTED, texts
    if command == m.CMD_DO_SET_HOME:
        use_current = math.isfinite(p[0]) and p[0] > 0.5
        model._commander.home = model.position_ned if use_current else target_point(model, p[4], p[5], p[6])
        return m.MAV_RESULT_ACCEPTED, texts
    if command == m.CMD_MISSION_START:
        return _mission_start(model, now, p, source, texts), texts
    if command == m.CMD_DO_REPOSITION:
        return _reposition(model, now, p, source, texts), texts
    if command == m.CMD_DO_ORBIT:
        return _orbit(model, now, p, source, texts), texts
    return None


def _mission_start(model: Px4Model, now: float, p: Sequence[float], source: int, texts: list[StatusText]) -> int:
    count = len(model.mission.items(0))
    if not model.mission.valid:
        texts.append(StatusText(m.SEVERITY_CRITICAL, "Mission start denied! No valid mission"))
        return m.MAV_RESULT_DENIED
    first = p[0]
    if not (math.isfinite(first) and -1 <= first < count):
        return m.MAV_RESULT_DENIED
    if first >= 0:
        model.mission.set_current(int(first))
    cmdr = model._commander
    if (cmdr.request_mode(now, m.AUTO_MISSION, texts, source) != m.MAV_RESULT_ACCEPTED
            or not cmdr.arm_for_mission(now, model._snapshot(), texts)):
        texts.append(StatusText(m.SEVERITY_CRITICAL, "Mission start denied"))
        return m.MAV_RESULT_TEMPORARILY_REJECTED
    return m.MAV_RESULT_ACCEPTED


def _reposition(model: Px4Model, now: float, p: Sequence[float], source: int, texts: list[StatusText]) -> int:
    flags = int(p[1]) if math.isfinite(p[1]) else 0
    cmdr = model._commander
    if flags & REPOSITION_CHANGE_MODE and cmdr.request_mode(now, m.AUTO_LOITER, [], source) != m.MAV_RESULT_ACCEPTED:
        texts.append(StatusText(m.SEVERITY_CRITICAL, "Reposition command rejected"))
        return m.MAV_RESULT_TEMPORARILY_REJECTED
    if cmdr.armed and cmdr.mode == m.AUTO_LOITER and not model.landed:
        if math.isfinite(p[0]) and p[0] > 0:
            model._nav.cruise_speed = p[0]
        model._nav.reposition(target_point(model, p[4], p[5], p[6]))
    return m.MAV_RESULT_ACCEPTED


def _orbit(model: Px4Model, now: float, p: Sequence[float], source: int, texts: list[StatusText]) -> int:
    radius = abs(p[0]) if math.isfinite(p[0]) and p[0] != 0 else DEFAULT_ORBIT_RADIUS
    speed = p[1] if math.isfinite(p[1]) and p[1] != 0 else DEFAULT_ORBIT_SPEED
    if math.isfinite(p[0]) and p[0] < 0:
        speed = -speed  # a negative radius circles counter-clockwise
    model._nav.orbit = Orbit(target_point(model, p[4], p[5], p[6]), radius, speed)
    cmdr = model._commander
    if cmdr.mode == m.ORBIT:
        model._enter_mode(m.ORBIT, None, None)
        return m.MAV_RESULT_ACCEPTED
    return cmdr.request_mode(now, m.ORBIT, texts, source)
