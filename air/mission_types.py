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

from air.value_checks import integer as _integer
from air.value_checks import non_negative as _non_negative
from air.value_checks import optional_vector as _optional_vector
from air.value_checks import set_field as _set
from panodock.checks import finite as _finite

Point3 = tuple[float, float, float]
"""A local NED point (metres)."""
Point2 = tuple[float, float]
"""A north/east point (metres)."""


@dataclass(frozen=True)
class VehicleSnapshot:
    """What the shell knows of PX4 at time ``t``.

    ``main_mode``/``sub_mode`` are PX4's custom mode bytes (6 = OFFBOARD, 3 = POSCTL, 4 = AUTO;
    AUTO sub 6 = LAND). ``landed_state`` is MAV_LANDED_STATE (0 undefined, 1 on ground, 2 in air,
    3 take-off, 4 landing). ``position``/``velocity`` are local NED metres and metres per second.
    ``battery_remaining`` is a fraction 0..1 (None: unknown); ``battery_low`` is PX4's own verdict
    (charge_state LOW or worse); ``battery_charge_state`` is PX4's MAV_BATTERY_CHARGE_STATE (0: not
    reported; 3 critical, 4 emergency). ``horizontal_accuracy`` / ``vertical_accuracy`` are PX4's reported
    position accuracy (metres, ESTIMATOR_STATUS pos_horiz/vert_accuracy, else GPS_RAW_INT h_acc/v_acc
    or eph/epv); None: not reported. ``position_t``: when the position was received (the shell's
    clock; None: taken at ``t``), for matching it with timestamped observations such as the pad's
    fixes.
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
    horizontal_accuracy: float | None = None
    vertical_accuracy: float | None = None
    position_t: float | None = None
    battery_charge_state: int = 0

    def __post_init__(self) -> None:
        _set(self, "t", _finite(self.t, "VehicleSnapshot.t"))
        if self.position_t is not None:
            _set(self, "position_t", _finite(self.position_t, "VehicleSnapshot.position_t"))
        for name in ("horizontal_accuracy", "vertical_accuracy"):
            if getattr(self, name) is not None:
                _set(self, name, _non_negative(getattr(self, name), f"VehicleSnapshot.{name}"))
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
class Setpoint:
    """What the streamer sends (SET_POSITION_TARGET_LOCAL_NED, frame 1): local NED, m and m/s.

    ``down_by_velocity``: north and east are held by position, D by ``velocity[2]`` alone (the
    position's D and the N/E velocity are not sent): PX4's land detector recognises a landing only
    under a commanded descent. The position's D is where a held setpoint (PX4 link loss) stops.
    ``pad_relative``: the position is to be held relative to the pad as closely as the pad fix allows
    (the point above a landing spot, the final descent and its pauses): :class:`air.pad_frame.PadFrame`
    flies it by a velocity loop closed on the pad-relative position; without a recent fix it goes
    to PX4 as a position.
    """

    position: tuple[float, float, float] | None
    velocity: tuple[float, float, float] | None = None
    yaw: float | None = None
    down_by_velocity: bool = False
    pad_relative: bool = False

    def __post_init__(self) -> None:
        _set(self, "position", _optional_vector(self.position, 3, "Setpoint.position"))
        _set(self, "velocity", _optional_vector(self.velocity, 3, "Setpoint.velocity"))
        if self.position is None and self.velocity is None:
            raise ValueError("Setpoint needs a position, a velocity or both")
        if self.down_by_velocity and (self.position is None or self.velocity is None):
            raise ValueError("Setpoint.down_by_velocity needs a position (north, east) and a velocity (down)")
        if self.pad_relative and self.position is None:
            raise ValueError("Setpoint.pad_relative needs a position to hold")
        if self.yaw is not None:
            _set(self, "yaw", _finite(self.yaw, "Setpoint.yaw"))


class CommandKind(enum.Enum):
    """Commands the state machine asks the shell to send to PX4."""

    SET_OFFBOARD = "set_offboard"
    ARM = "arm"
    DISARM = "disarm"
    MOTOR_STOP = "motor_stop"  # a forced disarm: only in ground contact with someone near the props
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
