"""One dwell timer for every "long enough" decision of the mission (pure; the time is passed in).

A :class:`Dwell` measures how long something has lasted since it (re)started, plus any time banked
from earlier spells, and says whether that is enough (``>= need_s``, or ``> need_s`` when strict).
The mission uses three:

* the clear dwell: the scan zone clear (known feed) without a break before landing or resuming
  (``clear_dwell_s``; a step with someone in the zone, or an unknown feed, breaks it);
* the hover timeout: time hovered with someone in the zone, over all retreats of one approach
  (``hover_timeout_s``, strict; each retreat restarts the spell, a resume banks it);
* ground contact: the descent commanded for a while before a low, stopped vehicle counts as on the
  ground (the descent ramp's own clock; restarted when the ramp restarts).
"""

from __future__ import annotations


class Dwell:
    """How long since :meth:`start` (plus banked time), and whether that is enough."""

    def __init__(self, need_s: float, *, strict: bool = False) -> None:
        self.need_s = need_s
        self.strict = strict
        self._since: float | None = None
        self._banked = 0.0

    @property
    def running(self) -> bool:
        """Whether a spell has started (and not been broken)."""
        return self._since is not None

    @property
    def banked(self) -> float:
        """Seconds kept from earlier spells (:meth:`bank`)."""
        return self._banked

    def start(self, t: float) -> None:
        """Start a new spell at ``t`` (banked time is kept)."""
        self._since = t

    def stop(self) -> None:
        """Break the spell."""
        self._since = None

    def elapsed(self, t: float) -> float | None:
        """Seconds banked plus seconds since the spell started; None when none runs."""
        if self._since is None:
            return None
        return self._banked + t - self._since

    def bank(self, t: float) -> None:
        """Keep the time so far for the next spell."""
        elapsed = self.elapsed(t)
        if elapsed is not None:
            self._banked = elapsed

    def hold(self, condition: bool, t: float) -> float | None:
        """Whether the condition holds at ``t``: seconds it has held without a break, or None (a break)."""
        if not condition:
            self._since = None
            return None
        if self._since is None:
            self._since = t
        return self.elapsed(t)

    def enough(self, seconds: float | None) -> bool:
        """Whether ``seconds`` (e.g. :meth:`elapsed`, :attr:`banked`) is long enough."""
        if seconds is None:
            return False
        return seconds > self.need_s if self.strict else seconds >= self.need_s
