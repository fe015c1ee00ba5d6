"""The MAVLink mission protocol of one link, as PX4's MavlinkMissionManager answers it.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT per item (re-sent when the item does not come) ->
MISSION_ITEM_INT -> MISSION_ACK. Download: MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT
(or the float MISSION_REQUEST) -> MISSION_ITEM_INT (MISSION_ITEM) -> the client's MISSION_ACK.
MISSION_CLEAR_ALL and an upload of 0 items clear a plan; MISSION_SET_CURRENT picks the item AUTO.MISSION
flies next (answered by MISSION_CURRENT). Plans 0 (mission), 1 (fence) and 2 (rally) are all kept.
"""

from __future__ import annotations

from typing import Any

from panodock.harness.px4.mission import MAX_ITEMS, MISSION, MISSION_TYPE_ALL, MissionItem, MissionStore

MAV_MISSION_ACCEPTED = 0
MAV_MISSION_ERROR = 1
MAV_MISSION_NO_SPACE = 4
MAV_MISSION_INVALID_SEQUENCE = 13
RETRY_S = 0.25  # PX4 re-requests a missing item after its action timeout
MAX_RETRIES = 10
_PLANS = (0, 1, 2)
_COMPONENTS = (0, 1, 190)  # MAV_COMP_ID_ALL, autopilot, MAV_COMP_ID_MISSIONPLANNER (as PX4 checks)


def _for_me(msg: Any) -> bool:
    return msg.target_system == 1 and msg.target_component in _COMPONENTS


def _float_to_int_item(msg: Any) -> MissionItem:
    global_frame = msg.frame in (0, 3, 5, 6, 10, 11)
    x = int(round(msg.x * 1e7)) if global_frame else int(msg.x)
    y = int(round(msg.y * 1e7)) if global_frame else int(msg.y)
    return _item(msg, x, y)


def _item(msg: Any, x: int, y: int) -> MissionItem:
    return MissionItem(msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue, msg.param1, msg.param2,
                       msg.param3, msg.param4, x, y, msg.z, getattr(msg, "mission_type", MISSION))


class MissionTransfer:
    """Mission transfers on one link (``send`` sends a message on that link)."""

    def __init__(self, store: MissionStore, mav: Any, send: Any) -> None:
        self.store, self._mav, self._send = store, mav, send
        self._type = MISSION
        self._count = 0
        self._items: list[MissionItem] = []
        self._peer = (0, 0)
        self._asked_at = 0.0
        self._retries = 0
        self.uploading = False

    def handle(self, msg: Any, now: float) -> bool:
        """Handle a mission message; False when it is not one (or not for this vehicle)."""
        handler = getattr(self, "_on_" + msg.get_type().lower(), None)
        if handler is None or not _for_me(msg):
            return False
        handler(msg, now)
        return True

    def update(self, now: float) -> None:
        """Re-request the missing item of an upload; give up after MAX_RETRIES."""
        if self.uploading and now - self._asked_at >= RETRY_S:
            if self._retries >= MAX_RETRIES:
                self.uploading = False
                return
            self._retries += 1
            self._request(now)

    # ------------------------------------------------------------------ upload
    def _on_mission_count(self, msg: Any, now: float) -> None:
        mission_type = getattr(msg, "mission_type", MISSION)
        self._peer = (msg.get_srcSystem(), msg.get_srcComponent())
        if mission_type not in _PLANS:
            self._ack(MAV_MISSION_ERROR, mission_type)
            return
        if msg.count > MAX_ITEMS:
            self._ack(MAV_MISSION_NO_SPACE, mission_type)
            return
        if msg.count == 0:
            self.store.clear(mission_type)
            self.uploading = False
            self._ack(MAV_MISSION_ACCEPTED, mission_type)
            return
        self._type, self._count, self._items, self._retries = mission_type, msg.count, [], 0
        self.uploading = True
        self._request(now)

    def _request(self, now: float) -> None:
        self._asked_at = now
        self._send(self._mav.mission_request_int_encode(*self._peer, len(self._items), self._type))

    def _on_mission_item_int(self, msg: Any, now: float) -> None:
        self._take(_item(msg, msg.x, msg.y), now)

    def _on_mission_item(self, msg: Any, now: float) -> None:
        self._take(_float_to_int_item(msg), now)

    def _take(self, item: MissionItem, now: float) -> None:
        if not self.uploading or item.mission_type != self._type:
            return
        expected = len(self._items)
        if item.seq != expected:
            if item.seq > expected:
                self._ack(MAV_MISSION_INVALID_SEQUENCE, self._type)
                self.uploading = False
            else:  # a repeated item: ask again for the one we need
                self._request(now)
            return
        self._items.append(item)
        self._retries = 0
        if len(self._items) < self._count:
            self._request(now)
            return
        self.uploading = False
        self.store.replace(self._type, self._items)
        self._ack(MAV_MISSION_ACCEPTED, self._type)
        if self._type == MISSION:
            self.send_current()

    def _ack(self, result: int, mission_type: int) -> None:
        self._send(self._mav.mission_ack_encode(*self._peer, result, mission_type))

    def store_id(self, mission_type: int) -> int:
        return self.store.opaque_id(mission_type) if mission_type in _PLANS else 0

    # ------------------------------------------------------------------ download
    def _on_mission_request_list(self, msg: Any, now: float) -> None:
        mission_type = getattr(msg, "mission_type", MISSION)
        self._peer = (msg.get_srcSystem(), msg.get_srcComponent())
        if mission_type not in _PLANS:
            self._ack(MAV_MISSION_ERROR, mission_type)
            return
        count = len(self.store.items(mission_type))
        self._send(self._mav.mission_count_encode(*self._peer, count, mission_type))

    def _on_mission_request_int(self, msg: Any, now: float) -> None:
        item = self._requested(msg)
        if item is not None:
            self._send(self._mav.mission_item_int_encode(
                *self._peer, item.seq, item.frame, item.command, int(item.seq == self.store.current
                                                                     and item.mission_type == MISSION),
                item.autocontinue, item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z,
                item.mission_type))

    def _on_mission_request(self, msg: Any, now: float) -> None:
        item = self._requested(msg)
        if item is not None:
            scale = 1e-7 if item.frame in (0, 3, 5, 6, 10, 11) else 1.0
            self._send(self._mav.mission_item_encode(
                *self._peer, item.seq, item.frame, item.command, int(item.seq == self.store.current),
                item.autocontinue, item.param1, item.param2, item.param3, item.param4, item.x * scale,
                item.y * scale, item.z, item.mission_type))

    def _requested(self, msg: Any) -> MissionItem | None:
        self._peer = (msg.get_srcSystem(), msg.get_srcComponent())
        mission_type = getattr(msg, "mission_type", MISSION)
        items = self.store.items(mission_type) if mission_type in _PLANS else []
        if not 0 <= msg.seq < len(items):
            self._ack(MAV_MISSION_INVALID_SEQUENCE if items else MAV_MISSION_ERROR, mission_type)
            return None
        return items[msg.seq]

    def _on_mission_ack(self, msg: Any, now: float) -> None:
        return None  # the end of a download: nothing to clean up

    # ------------------------------------------------------------------ other
    def _on_mission_clear_all(self, msg: Any, now: float) -> None:
        mission_type = getattr(msg, "mission_type", MISSION)
        self._peer = (msg.get_srcSystem(), msg.get_srcComponent())
        if mission_type not in _PLANS + (MISSION_TYPE_ALL,):
            self._ack(MAV_MISSION_ERROR, mission_type)
            return
        self.store.clear(mission_type)
        self._ack(MAV_MISSION_ACCEPTED, mission_type)

    def _on_mission_set_current(self, msg: Any, now: float) -> None:
        self._peer = (msg.get_srcSystem(), msg.get_srcComponent())
        if self.store.set_current(msg.seq):
            self.send_current()
        else:
            self._ack(MAV_MISSION_ERROR, MISSION)

    def send_current(self) -> None:
        self._send(mission_current(self._mav, self.store))


def mission_current(mav: Any, store: MissionStore, in_mission: bool = False) -> Any:
    """MISSION_CURRENT as PX4 sends it: total 65535 without a mission; mission_state 1 none,
    2 not started, 3 active, 5 complete; mission_mode 1 in AUTO.MISSION, else 2."""
    total = len(store.items(MISSION))
    state = 1 if total == 0 else (5 if store.current >= total else (3 if in_mission else 2))
    seq = min(store.current, max(total - 1, 0))
    return mav.mission_current_encode(seq, total if total else 0xFFFF, state, 1 if in_mission else 2)
