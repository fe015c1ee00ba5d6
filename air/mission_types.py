"""Values that go into and come out of the air unit's mission state machine.

Frames and units
----------------
* Positions and velocities are PX4 local NED (``LOCAL_POSITION_NED``): metres north, east, down
  from PX4's local origin. "Up" is negative D; an altitude ``h`` above a point ``P`` is
  ``P.d - h``.
* Persons arrive already in the vehicle's local NED (north/east metres); the shell adds the pad's
  position to the pad-frame positions the ground unit broadcasts.
* Time ``t`` is seconds on the state machine's clock (the shell's clock; it never reads one itself).
* Distances to persons are horizontal (north/east) distances, as in the paper.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from panodock.checks import finite as _finite

from panodock.px4 import LANDED_STATE_IN_AIR as LANDED_IN_AIR  # noqa: E402,F401
from panodock.px4 import LANDED_STATE_LANDING as LANDED_LANDING  # noqa: E402,F401
from panodock.px4 import LANDED_STATE_ON_GROUND as LANDED_ON_GROUND  # noqa: E402,F401
from panodock.px4 import LANDED_STATE_TAKEOFF as LANDED_TAKEOFF  # noqa: E402,F401
from panodock.px4 import LANDED_STATE_UNDEFINED as LANDED_UNDEFINED  # noqa: E402,F401
from panodock.px4 import MAIN_AUTO as MAIN_MODE_AUTO  # noqa: E402,F401
from panodock.px4 import MAIN_OFFBOARD as MAIN_MODE_OFFBOARD  # noqa: E402,F401
from panodock.px4 import SUB_AUTO_LAND as SUB_MODE_AUTO_LAND  # noqa: E402,F401


def _vector(value: Any, size: int, what: str) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{what} must be {size} numbers, got {value!r}")
    try:
        items = tuple(value)
    except TypeError:
        raise ValueError(f"{what} must be {size} numbers, got {value!r}") from None
    if len(items) != size:
        raise ValueError(f"{what} must have {size} components, got {len(items)}")
    return tuple(_finite(v, f"{what}[{i}]") for i, v in enumerate(items))


def _optional_vector(value: Any, size: int, what: str) -> tuple[float, ...] | None:
    return None if value is None else _vector(value, size, what)


def _integer(value: Any, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{what} must be an integer, got {value!r}")
    return value


def _positive(value: Any, what: str) -> float:
    number = _finite(value, what)
    if number <= 0.0:
        raise ValueError(f"{what} must be > 0, got {number}")
    return number


def _non_negative(value: Any, what: str) -> float:
    number = _finite(value, what)
    if number < 0.0:
        raise ValueError(f"{what} must be >= 0, got {number}")
    return number


def _set(obj: object, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class VehicleSnapshot:
    """What the shell knows of PX4 at time ``t``.

    ``main_mode``/``sub_mode`` are PX4's custom mode bytes (6 = OFFBOARD, 3 = POSCTL, 4 = AUTO;
    AUTO sub 6 = LAND). ``landed_state`` is MAV_LANDED_STATE (0 undefined, 1 on ground, 2 in air,
    3 take-off, 4 landing). ``position``/``velocity`` are local NED metres and metres per second.
    ``battery_remaining`` is a fraction 0..1 (None: unknown); ``battery_low`` is PX4's own verdict
    (charge_state LOW or worse).
    """

    t: float
    connected: bool
    armed: bool
    main_mode: int
    sub_mode: int
    landed_state: int
    position: tuple[float, float, float] | None
    velocity: tuple[float, float, float] | None
    battery_remaining: float | None
    battery_low: bool = False

    def __post_init__(self) -> None:
        _set(self, "t", _finite(self.t, "VehicleSnapshot.t"))
        _integer(self.main_mode, "VehicleSnapshot.main_mode")
        _integer(self.sub_mode, "VehicleSnapshot.sub_mode")
        if _integer(self.landed_state, "VehicleSnapshot.landed_state") not in range(5):
            raise ValueError(f"VehicleSnapshot.landed_state must be 0..4 (MAV_LANDED_STATE), got {self.landed_state}")
        _set(self, "position", _optional_vector(self.position, 3, "VehicleSnapshot.position"))
        _set(self, "velocity", _optional_vector(self.velocity, 3, "VehicleSnapshot.velocity"))
        if self.battery_remaining is not None:
            fraction = _finite(self.battery_remaining, "VehicleSnapshot.battery_remaining")
            if not 0.0 <= fraction <= 1.0:
                raise ValueError(f"VehicleSnapshot.battery_remaining is a fraction 0..1, got {fraction}")
            _set(self, "battery_remaining", fraction)


@dataclass(frozen=True)
class Person:
    """A person the pad sees, in the vehicle's local NED (metres)."""

    north: float
    east: float
    track_id: int = 0
    confidence: float = 1.0

    def __post_init__(self) -> None:
        _set(self, "north", _finite(self.north, "Person.north"))
        _set(self, "east", _finite(self.east, "Person.east"))
        _integer(self.track_id, "Person.track_id")
        confidence = _finite(self.confidence, "Person.confidence")
        if not 0.0 <= confidence <= 1.0:
            raise ValueError(f"Person.confidence must be 0..1, got {confidence}")


@dataclass(frozen=True)
class FeedSnapshot:
    """The pad feed as the shell judges it.

    ``known`` means fresh, signed, complete and the pad healthy; otherwise ``reason`` says why not
    (e.g. "stale (0.8 s old)") and ``persons`` is ignored. A known feed with no persons means the pad
    sees nobody. ``frame_seq`` is the pad's frame sequence number of the newest frame.
    """

    known: bool
    reason: str
    persons: tuple[Person, ...] = ()
    age_s: float | None = None
    frame_seq: int | None = None

    def __post_init__(self) -> None:
        persons = tuple(self.persons)
        for index, person in enumerate(persons):
            if not isinstance(person, Person):
                raise ValueError(f"FeedSnapshot.persons[{index}] must be a Person, got {person!r}")
        _set(self, "persons", persons)
        if self.age_s is not None:
            _set(self, "age_s", _non_negative(self.age_s, "FeedSnapshot.age_s"))
        if self.frame_seq is not None:
            _integer(self.frame_seq, "FeedSnapshot.frame_seq")


@dataclass(frozen=True)
class MissionConfig:
    """Mission parameters (metres, seconds, fractions), from the air unit's parameters.

    Heights (``takeoff_alt``, ``prelanding_alt``, ``retreat_alt``) are metres above the pad.
    ``waypoints`` are N/E/D offsets from the pad (D negative = up). ``pad_position`` is the pad's
    local NED; None means the take-off point (the vehicle takes off from the pad).
    ``below_ground_m``: how far below the ground the final descent setpoint goes, so PX4's land
    detector fires. ``replan_interval_s``: the least time between two landing-spot solves.
    ``danger_threshold``: the paper variant's danger-message count (300 = 15 s at 20 Hz).
    ``danger_margin``: extra metres kept from perceived people when choosing a spot (perception
    noise); the descent re-plans when someone comes within ``r_danger`` + half of it.
    """

    r_scan: float = 3.0
    r_search: float = 1.0
    r_danger: float = 0.5
    alpha: float = 1.0
    hover_timeout_s: float = 15.0
    clear_dwell_s: float = 1.0
    takeoff_alt: float = 2.5
    prelanding_alt: float = 1.0
    retreat_alt: float = 2.5
    retreat_offset: tuple[float, float] = (0.0, 0.0)
    waypoint_radius: float = 0.2
    waypoints: tuple[tuple[float, float, float], ...] = ()
    pad_position: tuple[float, float, float] | None = None
    battery_low_fraction: float = 0.2
    unknown_lowbat_action: int = 0
    descent_speed: float = 0.5
    offboard_retries: int = 5
    offboard_backoff_s: float = 1.0
    stream_warmup_s: float = 1.2
    command_timeout_s: float = 1.5
    below_ground_m: float = 0.5
    replan_interval_s: float = 1.0
    danger_threshold: int = 300
    danger_margin: float = 0.3

    def __post_init__(self) -> None:
        for name in ("r_scan", "r_search", "hover_timeout_s", "takeoff_alt", "prelanding_alt", "retreat_alt",
                     "waypoint_radius", "descent_speed", "offboard_backoff_s", "command_timeout_s",
                     "below_ground_m", "replan_interval_s"):
            _set(self, name, _positive(getattr(self, name), f"MissionConfig.{name}"))
        for name in ("r_danger", "alpha", "clear_dwell_s", "stream_warmup_s"):
            _set(self, name, _non_negative(getattr(self, name), f"MissionConfig.{name}"))
        if self.r_search > self.r_scan:
            raise ValueError(
                f"MissionConfig.r_search ({self.r_search} m) must not exceed r_scan ({self.r_scan} m): "
                "the pad sees no further than the scan zone"
            )
        _set(self, "retreat_offset", _vector(self.retreat_offset, 2, "MissionConfig.retreat_offset"))
        try:
            raw_waypoints = tuple(self.waypoints)
        except TypeError:
            raise ValueError(
                f"MissionConfig.waypoints must be a sequence of N/E/D triples, got {self.waypoints!r}") from None
        waypoints = tuple(_vector(w, 3, f"MissionConfig.waypoints[{i}]") for i, w in enumerate(raw_waypoints))
        _set(self, "waypoints", waypoints)
        _set(self, "pad_position", _optional_vector(self.pad_position, 3, "MissionConfig.pad_position"))
        fraction = _finite(self.battery_low_fraction, "MissionConfig.battery_low_fraction")
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"MissionConfig.battery_low_fraction must be 0..1, got {fraction}")
        _set(self, "battery_low_fraction", fraction)
        if _integer(self.unknown_lowbat_action, "MissionConfig.unknown_lowbat_action") not in (0, 1):
            raise ValueError(
                f"MissionConfig.unknown_lowbat_action must be 0 (keep holding) or 1 (land on the pad), "
                f"got {self.unknown_lowbat_action}"
            )
        if _integer(self.offboard_retries, "MissionConfig.offboard_retries") < 0:
            raise ValueError(f"MissionConfig.offboard_retries must be >= 0, got {self.offboard_retries}")
        if _integer(self.danger_threshold, "MissionConfig.danger_threshold") < 1:
            raise ValueError(f"MissionConfig.danger_threshold must be >= 1, got {self.danger_threshold}")


@dataclass(frozen=True)
class Setpoint:
    """What the streamer sends (SET_POSITION_TARGET_LOCAL_NED, frame 1): local NED, m and m/s."""

    position: tuple[float, float, float] | None
    velocity: tuple[float, float, float] | None = None
    yaw: float | None = None

    def __post_init__(self) -> None:
        _set(self, "position", _optional_vector(self.position, 3, "Setpoint.position"))
        _set(self, "velocity", _optional_vector(self.velocity, 3, "Setpoint.velocity"))
        if self.position is None and self.velocity is None:
            raise ValueError("Setpoint needs a position, a velocity or both")
        if self.yaw is not None:
            _set(self, "yaw", _finite(self.yaw, "Setpoint.yaw"))


class CommandKind(enum.Enum):
    """Commands the state machine asks the shell to send to PX4."""

    SET_OFFBOARD = "set_offboard"
    ARM = "arm"
    DISARM = "disarm"
    LAND_HERE = "land_here"


@dataclass(frozen=True)
class CommandRequest:
    """One command to send now; the shell reports its COMMAND_ACK with ``command_result``."""

    kind: CommandKind
    reason: str


def _jsonable(value: Any, where: str) -> Any:
    """``value`` as plain JSON data (tuples become lists); ValueError for anything else."""
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"Event data {where} must be finite, got {value}")
        return value
    if isinstance(value, enum.Enum):
        return _jsonable(value.value, where)
    if isinstance(value, Mapping):
        out = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise ValueError(f"Event data keys must be strings, got {key!r} in {where}")
            out[key] = _jsonable(item, f"{where}.{key}")
        return out
    if isinstance(value, (list, tuple)):
        return [_jsonable(item, f"{where}[{i}]") for i, item in enumerate(value)]
    raise ValueError(f"Event data {where} is not JSON data: {value!r}")


@dataclass(frozen=True)
class Event:
    """One state transition (or, with ``state_from == state_to``, a logged decision inside a state).

    ``cause`` is a short stable slug (e.g. ``"person_in_scan_zone"``) for machines; ``reason`` is the
    sentence for people; ``data`` holds the numbers behind it (JSON data only).
    """

    t: float
    state_from: str
    state_to: str
    reason: str
    data: Mapping[str, Any] = field(default_factory=dict, hash=False)
    cause: str = ""

    def __post_init__(self) -> None:
        _set(self, "t", _finite(self.t, "Event.t"))
        _set(self, "data", MappingProxyType(_jsonable(dict(self.data), "data")))

    def to_json_dict(self) -> dict[str, Any]:
        """A dict that ``json.dumps`` writes as one log line."""
        return {
            "t": self.t,
            "from": self.state_from,
            "to": self.state_to,
            "cause": self.cause,
            "reason": self.reason,
            "data": _jsonable(self.data, "data"),
        }


@dataclass(frozen=True)
class Decision:
    """What the shell does after one step.

    ``setpoint`` None means stream nothing; in PILOT, ABORTED and LANDED it is always None and no
    command is ever asked again.
    """

    setpoint: Setpoint | None
    commands: tuple[CommandRequest, ...] = ()
    events: tuple[Event, ...] = ()


class State(str, enum.Enum):
    """Mission states."""

    INIT = "INIT"
    TAKEOFF = "TAKEOFF"
    MISSION = "MISSION"
    PRELANDING = "PRELANDING"
    RETREAT = "RETREAT"
    HOVER = "HOVER"
    EMERGENCY_LANDING = "EMERGENCY_LANDING"
    LANDING = "LANDING"
    LANDED = "LANDED"
    HOLD = "HOLD"
    PILOT = "PILOT"
    ABORTED = "ABORTED"


TERMINAL_STATES = frozenset({State.LANDED, State.PILOT, State.ABORTED})
"""States the mission never leaves; no setpoint and no command is ever sent in them."""
