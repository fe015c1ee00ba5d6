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
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import replace

from air.mission_types import Setpoint, VehicleSnapshot
from air.pad_fix import PadFixConfig, PadFixFilter, PositionHistory, ReceivedFix


def pad_frame_from_params(values: Mapping[str, float | int],
                          pad_position: tuple[float, float, float]) -> PadFrame | None:
    """The pad frame the air unit's parameters ask for (None with PDA_FIX_EN 0)."""
    if not int(values["PDA_FIX_EN"]):
        return None
    config = PadFixConfig(feed_timeout_s=float(values["PDA_FEED_TMO"]), tau_s=float(values["PDA_FIX_TAU"]),
                          max_sigma_m=float(values["PDA_FIX_SIGMA"]), gate_sigma=float(values["PDA_FIX_GATE"]))
    return PadFrame(pad_position, config=config, default_accuracy=float(values["PDA_ACC_DEF"]))


class PadFrame:
    """Carries snapshots into the pad-anchored frame and setpoints back into PX4's local frame."""

    def __init__(self, pad_position: tuple[float, float, float], *, config: PadFixConfig | None = None,
                 default_accuracy: float = 1.0, history_s: float = 2.0) -> None:
        self.filter = PadFixFilter(config, pad_position=pad_position)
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
        """A mission setpoint as PX4 must fly it (its position shifted back into PX4's frame)."""
        if setpoint is None or setpoint.position is None or self.accuracy is None:
            return setpoint
        dn, de = self.correction
        n, e, d = setpoint.position
        return replace(setpoint, position=(n + dn, e + de, d))

    def state(self) -> dict[str, object]:
        """For the log and the landing-state report."""
        dn, de = self.correction
        return {"correction": [round(dn, 3), round(de, 3)], "valid": self.valid, "reason": self.reason,
                "accuracy_m": None if self.accuracy is None or not math.isfinite(self.accuracy)
                else round(self.accuracy, 3), "counts": dict(self.filter.counts)}
