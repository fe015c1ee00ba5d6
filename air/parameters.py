"""The air unit's parameters (prefix ``PDA_``): the one table every other form derives from, and the
rules between them."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace

from panodock.params import ParamSpec as P
from panodock.params import ParamTable

AIR_COMPONENT_ID = 191  # MAV_COMP_ID_ONBOARD_COMPUTER

LIVE_PARAMS: frozenset[str] = frozenset()
"""Parameters a running air unit applies at once. None yet: the companion reads its parameters when it
starts, so every PDA_* is flagged ``reboot_required`` (the CLI and the reference say so). Candidates
to apply in flight once the mission can take a new configuration: PDA_ALPHA, PDA_HOVER_TMO,
PDA_R_MARGIN, PDA_CLEAR_DWELL."""

_AIR_SPECS = [
    P("PDA_R_SCAN", "float", 3.0, 0.5, 12.0, "m",
      "Scan radius r_s around the pad: anyone inside it during pre-landing makes the vehicle retreat and hover."),
    P("PDA_R_SEARCH", "float", 1.0, 0.1, 12.0, "m",
      "Search radius r_l around the pad for an emergency landing spot (must not exceed PDA_R_SCAN)."),
    P("PDA_R_DANGER", "float", 0.5, 0.1, 5.0, "m",
      "Danger radius r_d: the landing spot keeps at least this distance from every person."),
    P("PDA_R_MARGIN", "float", 0.3, 0.0, 2.0, "m",
      "Extra distance kept from perceived people when choosing a landing spot (perception noise); the "
      "descent re-plans when someone comes within PDA_R_DANGER plus half of it."),
    P("PDA_ALPHA", "float", 1.0, 0.0, 4.0, "",
      "Exponent alpha weighting people near the pad in the landing-spot objective (0 = all alike)."),
    P("PDA_HOVER_TMO", "float", 15.0, 1.0, 600.0, "s",
      "Hover timeout: after hovering this long with someone in the scan zone, land at the optimizer's spot."),
    P("PDA_CLEAR_DWELL", "float", 1.0, 0.0, 60.0, "s",
      "The scan zone must be clear this long (fresh feed throughout) before descending or resuming."),
    P("PDA_TKO_ALT", "float", 2.5, 0.5, 100.0, "m", "Take-off height above the pad."),
    P("PDA_PRELAND_ALT", "float", 1.0, 0.3, 20.0, "m",
      "Pre-landing height above the pad: a height safe for the final landing."),
    P("PDA_RETREAT_ALT", "float", 2.5, 0.5, 50.0, "m", "Height above the pad of the retreat hover point."),
    P("PDA_RETREAT_N", "float", 0.0, -50.0, 50.0, "m", "Retreat hover point, north of the pad."),
    P("PDA_RETREAT_E", "float", 0.0, -50.0, 50.0, "m", "Retreat hover point, east of the pad."),
    P("PDA_WP_RADIUS", "float", 0.3, 0.05, 5.0, "m",
      "A point (take-off, waypoint, pre-landing, retreat, spot) counts as reached within this horizontal distance."),
    P("PDA_WP_VRAD", "float", 0.3, 0.05, 5.0, "m",
      "... and within this vertical distance (PX4's height hold wanders more than its position)."),
    P("PDA_DESC_SPEED", "float", 0.5, 0.1, 2.0, "m/s", "Final descent speed (commanded downward velocity; at least 1.2 x PX4's LNDMC_Z_VEL_MAX is used)."),
    P("PDA_DESC_FAST", "float", 1.0, 0.0, 3.0, "m/s",
      "Descent speed down to the pre-landing height (PDA_DESC_SPEED below it; never slower than that; PX4 caps it at "
      "MPC_Z_VEL_MAX_DN)."),
    P("PDA_FEED_TMO", "float", 0.5, 0.1, 5.0, "s",
      "Pad feed timeout: persons data older than this makes the feed unknown (no descent)."),
    P("PDA_SP_RATE", "float", 20.0, 10.0, 50.0, "Hz", "Offboard setpoint rate (PX4 needs at least 2 Hz)."),
    P("PDA_BAT_LOW", "float", 0.20, 0.0, 0.9, "",
      "Battery fraction at or below which hovering is not possible: land now (emergency spot if needed)."),
    P("PDA_UNK_LOWBAT", "int32", 0, 0, 1, "",
      "What to do when the feed is unknown and the battery is low.",
      values=((0, "keep holding; PX4's battery failsafe acts"), (1, "land on the pad anyway"))),
    P("PDA_BAT_TAKEBACK", "int32", 1, 0, 1, "",
      "When PX4's critical-battery failsafe takes the flight (Hold for COM_FAIL_ACT_T, then Land where the vehicle "
      "is, blind to people), take it back once in OFFBOARD and land away from people while the pad's feed is known. "
      "PX4 allows this as a user takeover; its emergency level is never taken back.",
      values=((0, "off: PX4's battery failsafe keeps the flight"), (1, "on"))),
    P("PDA_PAD_SRC", "int32", 0, 0, 1, "", "Where the pad is in the local frame.",
      values=((0, "the take-off point"), (1, "PDA_PAD_N/E/D"))),
    P("PDA_PAD_N", "float", 0.0, -1000.0, 1000.0, "m", "Pad position north in local NED (PDA_PAD_SRC = 1)."),
    P("PDA_PAD_E", "float", 0.0, -1000.0, 1000.0, "m", "Pad position east in local NED (PDA_PAD_SRC = 1)."),
    P("PDA_PAD_D", "float", 0.0, -1000.0, 1000.0, "m", "Pad position down in local NED (PDA_PAD_SRC = 1)."),
    P("PDA_PAD_ID", "int32", 1, 0, 255, "", "Id of the pad whose feed this vehicle uses (0 = any)."),
    P("PDA_PAD_SYSID", "int32", 200, 0, 255, "",
      "MAVLink system id of the pad unit (its PDG_SYSID); messages from other systems are dropped (0 = any)."),
    P("PDA_PAD_SIGNED", "int32", 1, 0, 1, "", "Require MAVLink 2 signing on the pad link.",
      values=((0, "accept unsigned (testing only)"), (1, "signed only"))),
    P("PDA_OFFB_RETRY", "int32", 5, 0, 50, "", "Times to retry a refused OFFBOARD request before aborting."),
    P("PDA_OFFB_BACKOFF", "float", 1.0, 0.1, 30.0, "s", "First wait before retrying OFFBOARD (doubles each time)."),
    P("PDA_CMD_TMO", "float", 1.5, 0.2, 10.0, "s", "Time to wait for a COMMAND_ACK."),
    P("PDA_TKO_CLEAR", "float", 3.0, 0.0, 60.0, "s",
      "Before arming, nobody within PDA_R_SCAN plus twice PDA_R_MARGIN of the pad (nor heading there) for this "
      "long (fresh feed throughout); longer than an occlusion burst."),
    P("PDA_TKO_WAIT", "float", 45.0, 1.0, 3600.0, "s",
      "How long to wait on the ground, disarmed, for the take-off zone to clear before refusing to fly."),
    P("PDA_TKO_HORIZON", "float", 4.0, 0.0, 30.0, "s",
      "Before arming, a tracked person whose straight path comes within the take-off zone this soon "
      "counts as in it (arming to clearing the props' height)."),
    P("PDA_ACC_K", "float", 2.0, 0.0, 5.0, "",
      "Multiple k of the horizontal uncertainty added to every landing margin: the spot keeps PDA_R_DANGER + "
      "PDA_R_MARGIN + hypot(k * hypot(position accuracy, PDA_PERC_ACC), hold swing) from people, the pad descent "
      "as much (position accuracy: PX4's report, or the pad fix's while it is valid; hold swing: how far PX4 strayed "
      "from a setpoint it held, measured in the last 20 s of holding); the safe height is PDA_RETREAT_ALT plus k "
      "times PX4's vertical accuracy."),
    P("PDA_ACC_DEF", "float", 1.0, 0.0, 10.0, "m",
      "Horizontal position accuracy assumed while PX4 reports none (ESTIMATOR_STATUS, GPS_RAW_INT)."),
    P("PDA_PERC_ACC", "float", 0.4, 0.0, 5.0, "m",
      "Horizontal error (1 sigma) of the pad's person positions near the pad: the landing margin's k term covers "
      "it with PX4's (or the pad fix's) position accuracy, as the root sum of squares. The ground unit measures "
      "0.14-0.51 m mean error (docs/localization.md); the paper's own, 0.31-0.37 m."),
    P("PDA_REPLAN_MAX", "int32", 3, 0, 50, "",
      "Emergency-spot re-plans allowed in one approach (someone at the spot or under the vehicle); then the "
      "vehicle holds at the safe height until the zone clears (not with the battery low: it goes on planning)."),
    P("PDA_EMRG_RMAX", "float", 3.0, 0.1, 12.0, "m",
      "When no emergency spot fits within PDA_R_SEARCH of the pad, the search widens in steps of PDA_R_SEARCH up "
      "to this far from it (capped at PDA_R_SCAN, where the camera still vouches for people; at or below "
      "PDA_R_SEARCH: no widening)."),
    P("PDA_FIX_EN", "int32", 1, 0, 1, "",
      "Use the pad camera's fixes of the vehicle (PANODOCK_DRONE_FIX) to fly every point and spot relative to "
      "the pad, correcting PX4's drifting local position.",
      values=((0, "off: PX4's local frame from take-off"), (1, "on"))),
    P("PDA_FIX_TAU", "float", 30.0, 1.0, 3600.0, "s",
      "Correlation time of PX4's position error for the pad fix filter: its frame wanders from the take-off point "
      "this slowly, within PX4's reported accuracy."),
    P("PDA_FIX_SIGMA", "float", 0.15, 0.01, 2.0, "m",
      "The pad fix counts as valid while its horizontal uncertainty is at most this (and a fix came within 1 s)."),
    P("PDA_FIX_GATE", "float", 4.0, 2.0, 20.0, "",
      "A fix whose innovation exceeds this many standard deviations is rejected (a jump beyond the drift); "
      "10 such fixes in a row that agree restart the estimate."),
    P("PDA_FIX_XY_P", "float", 3.0, 0.0, 6.0, "1/s",
      "Gain of the pad-relative velocity loop that flies the point above a landing spot and the final descent "
      "(north/east, within 0.6 m of the point, at most 0.5 m/s) while the pad fix is recent: metres per second per "
      "metre off the point; 0: PX4 holds the corrected position itself (on PX4 SITL it swings 0.5-1 m about it in "
      "truth)."),
    P("PDA_SYSID", "int32", 1, 1, 255, "", "MAVLink system id of the vehicle (same as PX4's MAV_SYS_ID)."),
]

AIR_PARAMS = ParamTable("air", "PDA_", [replace(s, reboot_required=s.name not in LIVE_PARAMS) for s in _AIR_SPECS],
                        rules=lambda values: cross_parameter_problems(values))


# Rules that tie parameters together; a rule whose parameters are not all given is not checked.
def _search_within_scan(v: Mapping[str, float | int]) -> str | None:
    if v["PDA_R_SEARCH"] <= v["PDA_R_SCAN"]:
        return None
    return (f"PDA_R_SEARCH {v['PDA_R_SEARCH']:g} m exceeds PDA_R_SCAN {v['PDA_R_SCAN']:g} m: the landing spot "
            "could lie where the camera cannot vouch for people (r_l <= r_s)")


def _danger_within_scan(v: Mapping[str, float | int]) -> str | None:
    if v["PDA_R_DANGER"] < v["PDA_R_SCAN"]:
        return None
    return f"PDA_R_DANGER {v['PDA_R_DANGER']:g} m must be below PDA_R_SCAN {v['PDA_R_SCAN']:g} m"


def _prelanding_below_retreat(v: Mapping[str, float | int]) -> str | None:
    if v["PDA_PRELAND_ALT"] <= v["PDA_RETREAT_ALT"]:
        return None
    return (f"PDA_PRELAND_ALT {v['PDA_PRELAND_ALT']:g} m is above PDA_RETREAT_ALT {v['PDA_RETREAT_ALT']:g} m: "
            "retreating would descend")


def _feed_timeout_below_hover_timeout(v: Mapping[str, float | int]) -> str | None:
    return None if v["PDA_FEED_TMO"] < v["PDA_HOVER_TMO"] else "PDA_FEED_TMO must be shorter than PDA_HOVER_TMO"


CROSS_PARAMETER_RULES: tuple[tuple[tuple[str, ...], Callable[[Mapping[str, float | int]], str | None]], ...] = (
    (("PDA_R_SEARCH", "PDA_R_SCAN"), _search_within_scan),
    (("PDA_R_DANGER", "PDA_R_SCAN"), _danger_within_scan),
    (("PDA_PRELAND_ALT", "PDA_RETREAT_ALT"), _prelanding_below_retreat),
    (("PDA_FEED_TMO", "PDA_HOVER_TMO"), _feed_timeout_below_hover_timeout),
)
"""(the parameters a rule reads, the rule: its problem in one sentence naming them, or None)."""


def cross_parameter_problems(values: Mapping[str, float | int]) -> list[str]:
    """Every rule between air-unit parameters that ``values`` break, one sentence each (pure).

    Each ranged value can be fine alone and the set still unable to fly (e.g. a search radius beyond
    the scan radius). Rules whose parameters are not all in ``values`` are skipped, so a partial set
    (one parameter being set, a mission configuration) is checked for what it holds.
    """
    problems = []
    for names, rule in CROSS_PARAMETER_RULES:
        if all(name in values for name in names):
            problem = rule(values)
            if problem is not None:
                problems.append(problem)
    return problems
