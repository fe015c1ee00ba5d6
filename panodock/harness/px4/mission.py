"""PX4's stored missions and what AUTO.MISSION flies from them.

:class:`MissionStore` holds the three plans PX4 keeps (mission 0, geofence 1, rally points 2) and the
mission's current item. :class:`MissionRunner` flies the mission from its current item, as PX4's
navigator does for a multicopter: NAV_TAKEOFF climbs where it is to the item's altitude,
NAV_WAYPOINT flies there at the cruise speed (NAV_ACC_RAD / NAV_MC_ALT_RAD acceptance, param1 hold
time), NAV_LAND flies to the item's position and lands, NAV_RETURN_TO_LAUNCH hands over to Return,
DO_CHANGE_SPEED sets the cruise speed; other items are passed over. After the last item it holds
there ("mission finished").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from panodock.harness.px4.dynamics import NAN, MotionSetpoint, Vec3
from panodock.harness.px4.params import Px4ParamSet

MISSION, FENCE, RALLY = 0, 1, 2
MISSION_TYPE_ALL = 255
NAV_WAYPOINT, NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF = 16, 20, 21, 22
DO_CHANGE_SPEED = 178
RELATIVE_ALT_FRAMES = (3, 6, 11)  # GLOBAL_RELATIVE_ALT(_INT), GLOBAL_TERRAIN_ALT
MAX_ITEMS = 2000


@dataclass(frozen=True)
class MissionItem:
    """One MISSION_ITEM_INT (``x``/``y``: degrees e7 in global frames)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = MISSION


class MissionStore:
    """The plans of one vehicle (shared by all its links)."""

    def __init__(self) -> None:
        self._plans: dict[int, list[MissionItem]] = {MISSION: [], FENCE: [], RALLY: []}
        self._ids: dict[int, int] = {MISSION: 0, FENCE: 0, RALLY: 0}
        self.current = 0
        self.version = 0  # bumped on every change of the mission (the runner restarts)

    def items(self, mission_type: int) -> list[MissionItem]:
        return self._plans[mission_type]

    def opaque_id(self, mission_type: int) -> int:
        return self._ids[mission_type]

    def replace(self, mission_type: int, items: list[MissionItem]) -> None:
        self._plans[mission_type] = list(items)
        self._ids[mission_type] = (self._ids[mission_type] + 1) & 0xFFFFFFFF
        if mission_type == MISSION:
            starts = [i.seq for i in items if i.current]
            self.current = starts[0] if starts else 0
            self.version += 1

    def clear(self, mission_type: int) -> None:
        for t in (MISSION, FENCE, RALLY) if mission_type == MISSION_TYPE_ALL else (mission_type,):
            self.replace(t, [])

    def set_current(self, seq: int) -> bool:
        if not 0 <= seq < len(self._plans[MISSION]):
            return False
        self.current = seq
        self.version += 1
        return True

    @property
    def valid(self) -> bool:
        """A mission one can start (PX4: uploaded and feasible; here: not empty)."""
        return bool(self._plans[MISSION])


ToLocal = Callable[[float, float, float], Vec3]  # lat, lon (deg), AMSL alt (m) -> local NED


@dataclass(frozen=True)
class MissionStep:
    setpoint: MotionSetpoint
    xy_speed: float
    taking_off: bool = False
    landing: bool = False
    return_to_launch: bool = False  # a NAV_RETURN_TO_LAUNCH item: the caller switches to Return


class MissionRunner:
    """Flies :class:`MissionStore`'s mission from its current item."""

    def __init__(self, store: MissionStore) -> None:
        self.store = store
        self.reached: list[int] = []  # items reached since the caller last emptied it
        self._version = -1
        self._target: Vec3 | None = None
        self._hold_t = 0.0
        self._last: Vec3 = (0.0, 0.0, 0.0)
        self.speed: float | None = None  # set by a DO_CHANGE_SPEED item

    def start(self, position: Vec3) -> None:
        self._version = -1
        self._last = position

    def _item_target(self, item: MissionItem, position: Vec3, home: Vec3, to_local: ToLocal) -> Vec3:
        if item.x == 0 and item.y == 0:
            x, y = position[0], position[1]
        else:
            x, y, _ = to_local(item.x / 1e7, item.y / 1e7, 0.0)
        if not math.isfinite(item.z):
            z = position[2]
        elif item.frame in RELATIVE_ALT_FRAMES:
            z = home[2] - item.z
        else:
            z = to_local(0.0, 0.0, item.z)[2] if item.frame in (0, 5) else home[2] - item.z
        return (x, y, z)

    def update(self, dt: float, position: Vec3, home: Vec3, p: Px4ParamSet, cruise: float, to_local: ToLocal) -> MissionStep:
        """The setpoint for this step; ``cruise`` is the horizontal speed (m/s)."""
        items = self.store.items(MISSION)
        cruise = self.speed if self.speed is not None else cruise
        if self._version != self.store.version:
            self._version, self._target, self._hold_t = self.store.version, None, 0.0
        while self.store.current < len(items):
            item = items[self.store.current]
            if item.command == DO_CHANGE_SPEED and item.param2 > 0:
                self.speed = item.param2
            if item.command == NAV_RETURN_TO_LAUNCH:
                self._advance(position)
                return MissionStep(MotionSetpoint(position=position), cruise, return_to_launch=True)
            if item.command not in (NAV_WAYPOINT, NAV_TAKEOFF, NAV_LAND):
                self._advance(position)
                continue
            if self._target is None:
                self._target = self._item_target(item, position, home, to_local)
                if item.command == NAV_TAKEOFF:
                    self._target = (position[0], position[1], min(self._target[2], position[2]))
            step = self._fly_item(dt, item, position, p, cruise)
            if step is not None:
                return step
        x, y, z = self._last
        return MissionStep(MotionSetpoint(position=(x, y, z)), cruise)

    def _fly_item(self, dt: float, item: MissionItem, position: Vec3, p: Px4ParamSet, cruise: float) -> MissionStep | None:
        tx, ty, tz = self._target  # type: ignore[misc]
        dxy = math.hypot(tx - position[0], ty - position[1])
        dz = abs(tz - position[2])
        if item.command == NAV_LAND:
            if dxy > p["NAV_ACC_RAD"]:
                return MissionStep(MotionSetpoint(position=(tx, ty, position[2])), cruise)
            return MissionStep(MotionSetpoint(position=(tx, ty, NAN)), cruise, landing=True)
        if dxy <= p["NAV_ACC_RAD"] and dz <= p["NAV_MC_ALT_RAD"]:
            self._hold_t += dt
            hold = item.param1 if item.command == NAV_WAYPOINT and item.param1 > 0 else 0.0
            if self._hold_t >= hold:
                self._advance((tx, ty, tz))
                return None
        return MissionStep(MotionSetpoint(position=(tx, ty, tz)), cruise, taking_off=item.command == NAV_TAKEOFF)

    def _advance(self, position: Vec3) -> None:
        self.reached.append(self.store.current)
        self._last = position
        self.store.current += 1
        self._version = self.store.version
        self._target, self._hold_t = None, 0.0
