"""The pre-arm people check (pure): nobody near the pad, nor heading there, before the motors spin.

The vehicle arms and takes off from the pad, beside its camera, straight up from where it stands
(:mod:`air.flight`: its drifting estimate does not slide it off the pad), so the take-off zone is
the scan zone and twice the perception margin (a person's distance from the camera is biased by
up to about two margins): within ``r_scan + 2 * danger_margin`` of the pad. Before asking ARM:

* the feed must be known (no data is not "no people");
* a detection counts once its track has been reported for ``PERSIST_S`` without a gap longer
  than ``GAP_S`` (a one-frame false positive, which the ground unit sends about once a second,
  neither breaks the clear dwell nor aborts a take-off; a real person is reported frame after
  frame, the ground tracker holding them through missed frames, and one lost for a moment counts
  again at once when it comes back); :meth:`TakeoffGate.observe` sees every feed
  from the first step on the ground;
* nobody seen within the take-off zone, and no tracked person walking (faster than
  ``MIN_SPEED_MPS``) whose straight path (velocity fitted by :class:`air.approach.MotionEstimator`
  over ``WINDOW_S``, long enough that a standing person's noise does not make a walker) comes
  within it in ``takeoff_horizon_s`` (the time from arming until the props are above people's
  heads);
* before arming, nobody newly seen whose heading is not known yet (tracked for under the
  ``WINDOW_S / 2`` the velocity fit needs) within a runner's reach of the zone
  (``RUNNER_MPS`` over ``takeoff_horizon_s``): someone who has just come into view may be running
  at the pad, and arming is the last decision a disarm can still undo in time;
* nobody hidden: a counted person no longer reported who was last seen within the zone is kept
  where they were for ``hidden_hold_s``, as the landing zone keeps them (:mod:`air.zone_watch`):
  someone standing a metre from the pad has not walked out of the zone unseen, an occlusion burst
  and the misses around it hid them;
* all of that without a break for ``takeoff_clear_s``.

After arming, while the vehicle is still on the ground (PX4's landed state, and below
``ON_GROUND_M`` plus PX4's reported vertical accuracy: a drifting height estimate on the pad must
not hold an abort back; PX4 itself refuses a plain DISARM in the air), someone entering or
heading into the zone aborts the take-off: DISARM (the setpoint stays on the ground), then
ABORTED on the ground; if it lifts off first, it climbs on.

Until then the vehicle waits on the ground, disarmed; a new reason to wait is logged when it
differs from the last one logged (at most every ``LOG_EVERY_S`` while it flips). After
``takeoff_wait_s`` of waiting (from :meth:`TakeoffGate.start`, the first step on the ground) it
refuses to fly.
"""

from __future__ import annotations

import math
from typing import Any

from air.approach import MotionEstimator, closest_approach
from air.dwell import Dwell
from air.hidden_persons import HiddenPersons
from air.mission_config import MissionConfig
from air.mission_log import MissionLog, r3
from air.mission_types import FeedSnapshot, Point3, VehicleSnapshot
from air.pad_geometry import nearest_first

GO, WAIT, REFUSE = "go", "wait", "refuse"
LOG_EVERY_S = 5.0
WINDOW_S = 2.0
ON_GROUND_M = 0.3  # below this height above the pad (plus the estimate's accuracy): not left the ground
PERSIST_S = 0.3  # a track reported this long counts (a one-frame false positive does not)
GAP_S = 1.0  # a track lost for less than this keeps its persistence
MIN_SPEED_MPS = 0.25
RUNNER_MPS = 3.0


class TakeoffGate:
    """Whether arming may be asked now (see the module docstring)."""

    def __init__(self, config: MissionConfig, log: MissionLog) -> None:
        self._config = config
        self._log = log
        self._motion = MotionEstimator(window_s=WINDOW_S, min_span_s=WINDOW_S / 2)
        self._first: dict[int, float] = {}  # track id -> first reported without a gap (over GAP_S) since
        self._last: dict[int, float] = {}  # track id -> last reported
        self._hidden = HiddenPersons(config.hidden_hold_s)  # counted persons, where last reported
        self._observed_at: float | None = None
        self._clear = Dwell(config.takeoff_clear_s)
        self._since: float | None = None
        self._last_cause: str | None = None
        self._logged_at: float | None = None
        self.reason = ""
        self.last_radius = config.r_scan

    def observe(self, feed: FeedSnapshot) -> None:
        """The feed at the log's time (once per step; a second call in the same step changes nothing)."""
        t = self._log.t
        if not feed.known or t == self._observed_at:
            return
        self._observed_at = t
        self._motion.update(t, feed.persons)
        for p in feed.persons:
            self._first.setdefault(p.track_id, t)
            self._last[p.track_id] = t
        self._hidden.see(t, (p for p in feed.persons if t - self._first[p.track_id] >= PERSIST_S))
        for track_id in [k for k, seen in self._last.items() if t - seen > GAP_S]:
            del self._first[track_id], self._last[track_id]

    def start(self, t: float) -> None:
        """The wait starts at ``t`` (the first step on the ground)."""
        if self._since is None:
            self._since = t

    def radius(self, vehicle: VehicleSnapshot) -> float:
        """The take-off zone around the pad (metres)."""
        return self._config.r_scan + 2.0 * self._config.danger_margin

    def check(self, vehicle: VehicleSnapshot, feed: FeedSnapshot, centre: Point3) -> str:
        """GO, WAIT or REFUSE at the log's time."""
        t, cfg = self._log.t, self._config
        if self._since is None:
            self._since = t
        self.last_radius = radius = self.radius(vehicle)
        cause, text, data = self._blocker(feed, centre, radius, pre_arm=True)
        if cause is None:
            clear_for = self._clear.hold(True, t)
            if self._clear.enough(clear_for):
                return GO
            if self._may_log("settling"):
                self._log.note(f"take-off zone clear: waiting {cfg.takeoff_clear_s:g} s clear before arming",
                               "takeoff_zone_settling", {"radius_m": r3(radius)})
            return WAIT
        self._clear.stop()
        waited = t - self._since
        self.reason = text
        if waited >= cfg.takeoff_wait_s:
            return REFUSE
        if self._may_log(cause):
            self._log.note(f"not arming: {text}; waiting on the ground, disarmed (refusing after "
                           f"{cfg.takeoff_wait_s:g} s)", "takeoff_wait", {**data, "waited_s": r3(waited)})
        return WAIT

    def blocked(self, vehicle: VehicleSnapshot, feed: FeedSnapshot, centre: Point3) -> str | None:
        """Why the take-off zone is not clear now (someone in it or heading in; None: clear, or the
        feed unknown, which after arming changes nothing)."""
        if not feed.known:
            return None
        cause, text, _ = self._blocker(feed, centre, self.radius(vehicle))
        return None if cause is None else text

    def _may_log(self, cause: str) -> bool:
        t = self._log.t
        if cause == self._last_cause or (self._logged_at is not None and t - self._logged_at < LOG_EVERY_S):
            return False
        self._last_cause, self._logged_at = cause, t
        return True

    def _blocker(self, feed: FeedSnapshot, centre: Point3, radius: float, *,
                 pre_arm: bool = False) -> tuple[str | None, str, dict[str, Any]]:
        if not feed.known:
            return "feed_unknown", f"pad feed unknown ({feed.reason})", {"feed_reason": feed.reason}
        t = self._log.t
        self.observe(feed)
        persons = tuple(p for p in feed.persons if t - self._first.get(p.track_id, t) >= PERSIST_S)
        pad = (centre[0], centre[1])
        near = [(d, p) for d, p in nearest_first(persons, pad) if d <= radius]
        if near:
            d, p = near[0]
            return ("person_in_zone", f"person at {d:.2f} m from the pad, within {radius:g} m",
                    {"nearest_m": r3(d), "track": p.track_id, "in_zone": len(near)})
        hidden = nearest_first(self._hidden.hidden(t, feed.persons, pad, radius), pad)
        if hidden:
            d, p = hidden[0]
            return ("person_hidden", f"person last seen at {d:.2f} m from the pad, within {radius:g} m, not reported "
                    f"now (kept {self._config.hidden_hold_s:g} s)", {"nearest_m": r3(d), "track": p.track_id})
        for p in persons:
            velocity = self._motion.velocity(p.track_id)
            if velocity is None or math.hypot(*velocity) < MIN_SPEED_MPS:
                continue
            nearest = closest_approach((p.north, p.east), velocity, pad, self._config.takeoff_horizon_s)
            if nearest <= radius:
                return ("person_heading_in", f"person heading for the pad: within {nearest:.2f} m of it in "
                        f"{self._config.takeoff_horizon_s:g} s", {"predicted_m": r3(nearest), "track": p.track_id})
        reach = radius + RUNNER_MPS * self._config.takeoff_horizon_s
        for d, p in nearest_first(persons, pad) if pre_arm else ():
            if d <= reach and self._motion.velocity(p.track_id) is None:
                return ("person_new", f"person just seen at {d:.2f} m, heading not known yet",
                        {"nearest_m": r3(d), "track": p.track_id})
        return None, "", {}
