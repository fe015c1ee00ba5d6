"""How well PX4 holds a point (pure): the vehicle's horizontal distance from the position setpoint
it was asked to hold, measured in the mission's frame while that setpoint stays put.

PX4's position hold does not sit on its setpoint. On PX4 SITL (SIH) it swings about it with a
period of about 8 s (its heading estimate drifting, up to 35 deg): 0.37-0.73 m at most in a 12 s
hover over 4 flights, up to 1.3 m from the spot at touchdown in 7 of 17 flights of one scenario.
Outdoors, gusts do the same. PX4's reported position accuracy says how far the *estimate* is from
the truth; this says how far the vehicle is from where it was sent, in that estimate. A landing
margin needs both.

A sample counts once the setpoint has stayed within ``STEADY_M`` of where it was for ``SETTLE_S``
(an arrival's transient is not the hold), with the vehicle in the air. :meth:`HoldWatch.swing` is
the largest distance over the last ``WINDOW_S`` of such samples (two swing periods and more).
Measurements older than ``MEMORY_S`` are forgotten (the estimate's heading error and the wind
change).
"""

from __future__ import annotations

import math
from collections import deque

from air.mission_types import Point3, Setpoint

STEADY_M = 0.05
SETTLE_S = 3.0
WINDOW_S = 20.0
MEMORY_S = 60.0


class HoldWatch:
    """The hold's swing (see the module docstring)."""

    def __init__(self) -> None:
        self._anchor: Point3 | None = None  # the setpoint being held, where it was when first held
        self._since = 0.0
        self._latest: float | None = None  # the latest sample's time
        self._peaks: deque[tuple[float, float]] = deque()  # t, distance: decreasing (the window's max first)

    def observe(self, t: float, position: Point3 | None, given: Setpoint | None, *, in_air: bool) -> None:
        """The vehicle at ``t`` and the setpoint it was given (a descent by velocity holds no point)."""
        setpoint = None if given is None or given.down_by_velocity else given.position
        if setpoint is None or position is None or not in_air:
            self._anchor = None
            return
        anchor = self._anchor
        if anchor is None or math.hypot(setpoint[0] - anchor[0], setpoint[1] - anchor[1]) > STEADY_M \
                or abs(setpoint[2] - anchor[2]) > 2 * STEADY_M:
            self._anchor, self._since = setpoint, t
            return
        if t - self._since < SETTLE_S:
            return
        distance = math.hypot(position[0] - setpoint[0], position[1] - setpoint[1])
        self._latest = t
        while self._peaks and self._peaks[-1][1] <= distance:
            self._peaks.pop()
        self._peaks.append((t, distance))
        while self._peaks[0][0] < t - WINDOW_S:
            self._peaks.popleft()

    def swing(self, t: float) -> float:
        """The largest distance from the held setpoint in the window (m); 0 before any hold, or
        after ``MEMORY_S`` without one."""
        return self._peaks[0][1] if self._latest is not None and t - self._latest <= MEMORY_S else 0.0
