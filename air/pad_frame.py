"""The mission flown in the pad's frame: PX4's drifting local frame corrected by the pad camera (pure).

The mission plans in one frame: the pad ``pad_position`` where it was at take-off, people placed
from it (:func:`air.pad_feed.judge_feed`), every point and spot around it. PX4's own estimate
drifts, so the pad's true place in PX4's local frame moves away from ``pad_position``; the pad
camera's fixes (:class:`air.pad_fix.PadFixFilter`) say where it is now. :class:`PadFrame` keeps
the mission's frame on the pad: each tick it hands the filter the vehicle's position and the new
fixes, and then

* the vehicle's position goes to the mission shifted by the correction (the camera's estimated
  north/east minus ``pad_position``'s), so the mission sees where the vehicle is relative to the
  pad, and
* each setpoint goes to PX4 shifted back, so PX4 flies to where the mission meant relative to the pad.

The horizontal accuracy the mission keeps margins for becomes the correction's own uncertainty,
never more than what PX4 reports (or the mission's default while PX4 reports none), which also
bounds how far the filter lets PX4's frame wander: a lost fix lets the uncertainty grow back to it,
and fixes that keep disagreeing with the estimate add the
disagreement to it. Before the first accepted fix nothing changes. Height is left to PX4: the
filter estimates the camera's height for the triangulation, but a height step under a descending
vehicle would upset the contact and landing logic.

PX4 holding a corrected setpoint still swings about it: on PX4 SITL (SIH) its loops turn with the
heading estimate's wander and its velocity estimate is off by tens of cm/s, so the vehicle swings
0.5-1 m RMS about the pad in truth over a hover, the correction notwithstanding (0.48 m RMS with a
perfect, instant one). A setpoint to be held relative to the pad (``Setpoint.pad_relative``: the
point above a landing spot, the final descent and its pauses) is therefore flown, within
``XY_LOOP_WITHIN_M`` of it, as a velocity loop closed on the pad-relative position: ``xy_gain``
times the error between the corrected setpoint and PX4's current position (at most
``XY_LOOP_MAX_MPS``); down at the descent's commanded speed, or the setpoint's height held by
``Z_HOLD_P``. Farther away PX4's own position control flies to it. The vehicle's motion comes from
PX4's estimate now; only PX4's error comes from the fixes, and it changes slowly beside their
latency. Measured on PX4 SITL with SIH's truth, 0.1 s old, in place of the fix's: the true position
held to 0.08-0.13 m RMS (p95 0.14-0.24 m) at gain 3, against 0.52-1.03 m under PX4's own hold;
gains 4.5 and 6 held worse (0.17-0.18 m), and neither an integral term nor a velocity-error
feed-forward from the same positions did better.

The loop goes on for ``LOOP_FIX_AGE_S`` after the last accepted fix, whatever the uncertainty the
margins are given: the last decimetres of a descent onto the pad are below the camera's nearest
range, PX4's error changes little in a second or two, and PX4's hold would swing the vehicle off
the spot. In a development trace before that rule and the loop above the spot (dev seed 2, run 18)
the descent onto the pad began 0.3 m off and PX4's hold took over again 0.3 m above the pad when
the fixes stopped: 0.36 m off in truth at touchdown. Without a fix in that time (or with fixes
that disagree), or with ``xy_gain`` 0, the setpoint goes to PX4 as a position.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import replace

from air.mission_types import Setpoint, VehicleSnapshot
from air.pad_fix import PadFixConfig, PadFixFilter, PositionHistory, ReceivedFix

XY_LOOP_MAX_MPS = 0.5  # the pad-relative velocity loop's horizontal speed at most ...
XY_LOOP_WITHIN_M = 0.6  # ... flown within this of the setpoint (farther: PX4's own position control)
LOOP_FIX_AGE_S = 2.0  # the loop goes on this long after the last accepted fix (PX4's error changes slowly)
Z_HOLD_P = 1.0  # a held height under that loop: 1/s, as PX4's MPC_Z_P ...
Z_HOLD_MAX_MPS = 1.0  # ... at most this fast


def pad_frame_from_params(values: Mapping[str, float | int],
                          pad_position: tuple[float, float, float]) -> PadFrame | None:
    """The pad frame the air unit's parameters ask for (None with PDA_FIX_EN 0)."""
    if not int(values["PDA_FIX_EN"]):
        return None
    config = PadFixConfig(feed_timeout_s=float(values["PDA_FEED_TMO"]), tau_s=float(values["PDA_FIX_TAU"]),
                          max_sigma_m=float(values["PDA_FIX_SIGMA"]), gate_sigma=float(values["PDA_FIX_GATE"]))
    return PadFrame(pad_position, config=config, default_accuracy=float(values["PDA_ACC_DEF"]),
                    xy_gain=float(values["PDA_FIX_XY_P"]))


class PadFrame:
    """Carries snapshots into the pad-anchored frame and setpoints back into PX4's local frame."""

    def __init__(self, pad_position: tuple[float, float, float], *, config: PadFixConfig | None = None,
                 default_accuracy: float = 1.0, history_s: float = 2.0, xy_gain: float = 0.0) -> None:
        self.filter = PadFixFilter(config, pad_position=pad_position)
        self.xy_gain = xy_gain
        self.loop_ok = False  # whether the pad-relative velocity loop may fly (see the module)
        self._local: tuple[float, float, float] | None = None  # the vehicle's position now (PX4's frame)
        self.history = PositionHistory(span_s=history_s)
        self.default_accuracy = default_accuracy
        self.correction: tuple[float, float] = (0.0, 0.0)
        self.accuracy: float | None = None  # the correction's horizontal uncertainty (None: no fix yet)
        self.valid = False
        self.reason = "no fix yet"

    def observe(self, now: float, vehicle: VehicleSnapshot, fixes: Iterable[ReceivedFix]) -> None:
        """The tick's vehicle position (PX4's frame) and the fixes received since the last tick."""
        if vehicle.position is not None:  # stamped when it came: a fix is matched with the position of its frame
            self.history.add(now if vehicle.position_t is None else vehicle.position_t, vehicle.position)
        self._local = vehicle.position
        h, v = vehicle.horizontal_accuracy, vehicle.vertical_accuracy
        self.filter.set_stationary(self.default_accuracy if h is None else max(h, 0.05),
                                   self.default_accuracy if v is None else max(v, 0.05))
        for rf in fixes:
            self.filter.update(rf, self.history, now)
        if not self.filter.has_fix:
            return
        off = self.filter.offset(now)
        pad = self.filter.pad_position
        self.correction = (off.north - pad[0], off.east - pad[1])
        self.valid, self.reason = off.valid, off.reason
        self.loop_ok = off.age_s <= LOOP_FIX_AGE_S and off.disagreement_m == 0.0
        reported = self.default_accuracy if vehicle.horizontal_accuracy is None else vehicle.horizontal_accuracy
        self.accuracy = min(off.sigma_m, reported) + off.disagreement_m

    def to_pad(self, vehicle: VehicleSnapshot) -> VehicleSnapshot:
        """``vehicle`` as the mission sees it: its position relative to the corrected pad."""
        if self.accuracy is None:
            return vehicle
        position = vehicle.position
        if position is not None:
            dn, de = self.correction
            position = (position[0] - dn, position[1] - de, position[2])
        return replace(vehicle, position=position, horizontal_accuracy=self.accuracy)

    def to_local(self, setpoint: Setpoint | None) -> Setpoint | None:
        """A mission setpoint as PX4 must fly it: its position shifted back into PX4's frame, and one
        to be held relative to the pad flown by the pad-relative velocity loop where it can be (see
        the module)."""
        if setpoint is None or setpoint.position is None or self.accuracy is None:
            return setpoint
        dn, de = self.correction
        n, e, d = setpoint.position
        shifted = replace(setpoint, position=(n + dn, e + de, d))
        local = self._local
        if not (setpoint.pad_relative and self.loop_ok and self.xy_gain > 0.0 and local is not None):
            return shifted
        en, ee = n + dn - local[0], e + de - local[1]
        if math.hypot(en, ee) > XY_LOOP_WITHIN_M:
            return shifted
        vn, ve = self.xy_gain * en, self.xy_gain * ee
        speed = math.hypot(vn, ve)
        if speed > XY_LOOP_MAX_MPS:
            vn, ve = vn * XY_LOOP_MAX_MPS / speed, ve * XY_LOOP_MAX_MPS / speed
        if setpoint.down_by_velocity and setpoint.velocity is not None:
            vd = setpoint.velocity[2]
        else:
            vd = max(-Z_HOLD_MAX_MPS, min(Z_HOLD_MAX_MPS, Z_HOLD_P * (d - local[2])))
        return Setpoint(None, velocity=(vn, ve, vd), yaw=setpoint.yaw)

    def state(self) -> dict[str, object]:
        """For the log and the landing-state report."""
        dn, de = self.correction
        return {"correction": [round(dn, 3), round(de, 3)], "valid": self.valid, "reason": self.reason,
                "accuracy_m": None if self.accuracy is None or not math.isfinite(self.accuracy)
                else round(self.accuracy, 3), "counts": dict(self.filter.counts)}
