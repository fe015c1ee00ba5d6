"""The mission's configuration, made from the air unit's parameter values (pure).

:meth:`MissionConfig.from_params` is the one way from a parameter to the state machine: each
field that a parameter sets has no default of its own (the parameter table in
:mod:`air.parameters` holds the defaults), and :data:`PARAM_FIELDS` says which parameter sets it.
The few fields no parameter sets (internal timings, the paper variant's message count) keep
their defaults here. The rules between parameters (:func:`air.parameters.cross_parameter_problems`)
are checked on the fields too.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from air.parameters import cross_parameter_problems
from air.mission_types import Point3
from air.value_checks import integer, non_negative, optional_vector, positive, set_field, vector
from panodock.checks import finite

PARAM_FIELDS: Mapping[str, str] = {
    "PDA_R_SCAN": "r_scan",
    "PDA_R_SEARCH": "r_search",
    "PDA_R_DANGER": "r_danger",
    "PDA_R_MARGIN": "danger_margin",
    "PDA_ALPHA": "alpha",
    "PDA_HOVER_TMO": "hover_timeout_s",
    "PDA_CLEAR_DWELL": "clear_dwell_s",
    "PDA_TKO_ALT": "takeoff_alt",
    "PDA_PRELAND_ALT": "prelanding_alt",
    "PDA_RETREAT_ALT": "retreat_alt",
    "PDA_WP_RADIUS": "waypoint_radius",
    "PDA_WP_VRAD": "waypoint_vradius",
    "PDA_BAT_LOW": "battery_low_fraction",
    "PDA_UNK_LOWBAT": "unknown_lowbat_action",
    "PDA_DESC_SPEED": "descent_speed",
    "PDA_DESC_FAST": "fast_descent",
    "PDA_OFFB_RETRY": "offboard_retries",
    "PDA_OFFB_BACKOFF": "offboard_backoff_s",
    "PDA_CMD_TMO": "command_timeout_s",
    "PDA_TKO_CLEAR": "takeoff_clear_s",
    "PDA_TKO_WAIT": "takeoff_wait_s",
    "PDA_TKO_HORIZON": "takeoff_horizon_s",
    "PDA_ACC_K": "accuracy_k",
    "PDA_ACC_DEF": "default_accuracy",
    "PDA_PERC_ACC": "perception_accuracy",
    "PDA_REPLAN_MAX": "replan_max",
    "PDA_EMRG_RMAX": "emergency_search_max",
    "PDA_BAT_TAKEBACK": "battery_takeback",
}
"""Parameter name -> the field it sets one to one (``retreat_offset`` is PDA_RETREAT_N, PDA_RETREAT_E)."""

RETREAT_OFFSET_PARAMS = ("PDA_RETREAT_N", "PDA_RETREAT_E")
LAND_DETECTOR_FACTOR = 1.2  # PX4 detects a landing under a commanded descent of >= ~1.1 x LNDMC_Z_VEL_MAX
_INTEGER_PARAMS = frozenset({"PDA_UNK_LOWBAT", "PDA_OFFB_RETRY", "PDA_REPLAN_MAX", "PDA_BAT_TAKEBACK"})
_PARAM_NAME = re.compile(r"PDA_[A-Z0-9_]+")


@dataclass(frozen=True, kw_only=True)
class MissionConfig:
    """Mission parameters (metres, seconds, fractions); see :meth:`from_params`.

    Heights (``takeoff_alt``, ``prelanding_alt``, ``retreat_alt``) are metres above the pad.
    ``waypoints`` are N/E/D offsets from the pad (D negative = up). ``pad_position`` is the pad's
    local NED; None means the take-off point (the vehicle takes off from the pad).
    ``danger_margin``: extra metres kept from perceived people when choosing a spot (perception
    noise); the descent re-plans when someone comes within ``r_danger`` + half of it.
    Set by no parameter: ``stream_warmup_s``, how long setpoints stream before OFFBOARD is asked;
    ``land_detector_vz_max``, PX4's LNDMC_Z_VEL_MAX (read at preflight; PX4's default otherwise):
    the final descent is commanded at least 1.2 times as fast (:attr:`landing_speed`), or PX4's
    land detector never recognises the landing; ``replan_interval_s``, the least time between two landing-spot solves;
    ``danger_threshold``, the paper variant's danger-message count (300 = 15 s at 20 Hz);
    ``hidden_hold_s``, how long a person who stopped being reported while in the landing or take-off zone is
    still taken to be where last seen (hidden, not gone: occlusion bursts outlast the tracker's hold).
    ``takeoff_*``: the pre-arm people check (clear dwell, bounded wait, prediction horizon).
    ``accuracy_k`` times the root sum of squares of the vehicle's horizontal accuracy (PX4's or the
    pad fix's; ``default_accuracy`` while none is reported) and ``perception_accuracy`` (the pad's
    person positions) is added to every landing margin; ``replan_max`` caps the emergency re-plans (not with
    the battery low: then a landing is needed). ``emergency_search_max``: how far from the pad the
    emergency spot search widens when no spot fits within ``r_search`` (capped at ``r_scan``).
    """

    r_scan: float
    r_search: float
    r_danger: float
    danger_margin: float
    alpha: float
    hover_timeout_s: float
    clear_dwell_s: float
    takeoff_alt: float
    prelanding_alt: float
    retreat_alt: float
    retreat_offset: tuple[float, float]
    waypoint_radius: float
    waypoint_vradius: float
    battery_low_fraction: float
    unknown_lowbat_action: int
    descent_speed: float
    fast_descent: float
    offboard_retries: int
    offboard_backoff_s: float
    command_timeout_s: float
    takeoff_clear_s: float
    takeoff_wait_s: float
    takeoff_horizon_s: float
    accuracy_k: float
    default_accuracy: float
    perception_accuracy: float
    replan_max: int
    emergency_search_max: float
    battery_takeback: int
    pad_position: Point3 | None
    waypoints: tuple[Point3, ...] = ()
    stream_warmup_s: float = 1.2
    land_detector_vz_max: float = 0.25
    replan_interval_s: float = 1.0
    hidden_hold_s: float = 5.0
    danger_threshold: int = 300

    @classmethod
    def from_params(cls, values: Mapping[str, float | int], *, pad_position: Point3 | None,
                    waypoints: tuple[Point3, ...] = ()) -> MissionConfig:
        """The configuration from the air unit's parameter values (every ``PDA_`` parameter it uses)."""
        kwargs: dict[str, Any] = {
            field: int(values[name]) if name in _INTEGER_PARAMS else values[name]
            for name, field in PARAM_FIELDS.items()
        }
        kwargs["retreat_offset"] = tuple(values[name] for name in RETREAT_OFFSET_PARAMS)
        return cls(**kwargs, pad_position=pad_position, waypoints=waypoints)

    @property
    def landing_speed(self) -> float:
        """The final descent's downward speed: PDA_DESC_SPEED, but at least 1.2 x LNDMC_Z_VEL_MAX."""
        return max(self.descent_speed, LAND_DETECTOR_FACTOR * self.land_detector_vz_max)

    @property
    def fast_descent_speed(self) -> float:
        """The descent's downward speed above the pre-landing height: PDA_DESC_FAST, never below
        :attr:`landing_speed` (0 descends at that speed all the way)."""
        return max(self.fast_descent, self.landing_speed)

    def parameter_values(self) -> dict[str, float | int]:
        """The parameter values this configuration holds (the inverse of :meth:`from_params`)."""
        values = {name: getattr(self, field) for name, field in PARAM_FIELDS.items()}
        values.update(zip(RETREAT_OFFSET_PARAMS, self.retreat_offset))
        return values

    def __post_init__(self) -> None:
        for name in ("r_scan", "r_search", "emergency_search_max", "hover_timeout_s", "takeoff_alt", "prelanding_alt", "retreat_alt",
                     "waypoint_radius", "waypoint_vradius", "descent_speed", "offboard_backoff_s", "command_timeout_s",
                     "land_detector_vz_max", "replan_interval_s", "takeoff_wait_s"):
            set_field(self, name, positive(getattr(self, name), f"MissionConfig.{name}"))
        for name in ("r_danger", "danger_margin", "alpha", "clear_dwell_s", "stream_warmup_s", "takeoff_clear_s",
                     "hidden_hold_s", "fast_descent",
                     "takeoff_horizon_s", "accuracy_k", "default_accuracy", "perception_accuracy"):
            set_field(self, name, non_negative(getattr(self, name), f"MissionConfig.{name}"))
        set_field(self, "retreat_offset", vector(self.retreat_offset, 2, "MissionConfig.retreat_offset"))
        try:
            raw_waypoints = tuple(self.waypoints)
        except TypeError:
            raise ValueError(
                f"MissionConfig.waypoints must be a sequence of N/E/D triples, got {self.waypoints!r}") from None
        waypoints = tuple(vector(w, 3, f"MissionConfig.waypoints[{i}]") for i, w in enumerate(raw_waypoints))
        set_field(self, "waypoints", waypoints)
        set_field(self, "pad_position", optional_vector(self.pad_position, 3, "MissionConfig.pad_position"))
        fraction = finite(self.battery_low_fraction, "MissionConfig.battery_low_fraction")
        if not 0.0 <= fraction <= 1.0:
            raise ValueError(f"MissionConfig.battery_low_fraction must be 0..1, got {fraction}")
        set_field(self, "battery_low_fraction", fraction)
        if integer(self.unknown_lowbat_action, "MissionConfig.unknown_lowbat_action") not in (0, 1):
            raise ValueError(
                f"MissionConfig.unknown_lowbat_action must be 0 (keep holding) or 1 (land on the pad), "
                f"got {self.unknown_lowbat_action}"
            )
        if integer(self.battery_takeback, "MissionConfig.battery_takeback") not in (0, 1):
            raise ValueError(f"MissionConfig.battery_takeback must be 0 (off) or 1 (on), got {self.battery_takeback}")
        if integer(self.offboard_retries, "MissionConfig.offboard_retries") < 0:
            raise ValueError(f"MissionConfig.offboard_retries must be >= 0, got {self.offboard_retries}")
        if integer(self.replan_max, "MissionConfig.replan_max") < 0:
            raise ValueError(f"MissionConfig.replan_max must be >= 0, got {self.replan_max}")
        if integer(self.danger_threshold, "MissionConfig.danger_threshold") < 1:
            raise ValueError(f"MissionConfig.danger_threshold must be >= 1, got {self.danger_threshold}")
        problems = cross_parameter_problems(self.parameter_values())
        if problems:
            raise ValueError("; ".join(f"MissionConfig {_fields_named(p)}: {p}" for p in problems))


def _fields_named(problem: str) -> str:
    """The fields behind the parameters a problem names, e.g. ``r_search/r_scan``."""
    names = dict.fromkeys(_PARAM_NAME.findall(problem))
    return "/".join(PARAM_FIELDS.get(name, name) for name in names)

