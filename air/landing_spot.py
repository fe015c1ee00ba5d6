"""Choosing the emergency landing spot (pure): the solver asked with the persons seen, and the spot.

The solver is any ``LandingProblem -> LandingSolution`` callable: :mod:`air.landing_optimizer`'s
multi-start ``choose_landing_spot`` for the mission, its ``paper_single_start`` for the paper's
algorithm, or a stand-in in tests. The problem is the pad Xc, the persons and the radii and alpha
of the configuration.

:meth:`LandingSpots.plan` is the mission's way of asking:

* Keep ``r_danger`` plus a margin from every person seen: ``danger_margin`` (perception noise)
  unless the caller gives its own (the mission adds k times PX4's reported position accuracy: the
  vehicle lands where it is, not where it believes it is). When there is no room for the margin
  there is no spot: a spot the vehicle cannot be sure to reach outside ``r_danger`` of everyone is
  refused, never taken with a smaller margin.
* The watch radius around a chosen spot (someone inside it makes the mission re-plan) is
  ``r_danger`` plus half the margin used.
* Nothing fits within ``r_search`` and the caller lets it widen (the mission's emergency): the
  search disc grows in steps of ``r_search`` up to ``emergency_search_max`` (at most ``r_scan``,
  where the camera still vouches for people), the first disc with a spot wins. A spot away from
  the pad beats hovering until PX4's battery failsafe lands the vehicle blind.
* With the battery low the caller also gives smaller margins to fall back on (the accuracy term
  halved, then the perception margin alone; never r_danger alone): with nothing planned the
  vehicle hovers until PX4's battery failsafe lands it blind where it waits (Return, PX4's
  default, would fly it to the pad: the preflight sets Land), so the best spot with a smaller
  margin is the lesser risk.
* No feasible spot: no spot; each new reason is logged once (re-solving gives the same answer
  most of the time). Re-solving is rate-limited by the caller with :meth:`LandingSpots.due`
  (``replan_interval_s``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from air.landing_optimizer import LandingProblem, LandingSolution
from air.mission_config import MissionConfig
from air.mission_log import MissionLog, r3p
from air.mission_types import FeedSnapshot, Point2
from air.pad_geometry import PadGeometry

Solver = Callable[[LandingProblem], LandingSolution]


class LandingSpots:
    """The solver, the latest solution and the mission's chosen spot."""

    def __init__(self, config: MissionConfig, log: MissionLog, geometry: PadGeometry, solver: Solver) -> None:
        if not callable(solver):
            raise ValueError(f"solver must be callable (LandingProblem -> LandingSolution), got {solver!r}")
        self._config = config
        self._log = log
        self._geometry = geometry
        self._solver = solver
        self._solution: LandingSolution | None = None
        self._last_solve_t: float | None = None
        self._spot: Point2 | None = None
        self._watch_radius = config.r_danger
        self._infeasible_reason: str | None = None

    @property
    def solution(self) -> LandingSolution | None:
        """The latest solution, or None when none was asked for."""
        return self._solution

    @property
    def spot(self) -> Point2 | None:
        """The spot :meth:`plan` chose (north, east), or None."""
        return self._spot

    @property
    def watch_radius(self) -> float:
        """Someone nearer than this to the spot makes it unsafe (metres)."""
        return self._watch_radius

    def due(self) -> bool:
        """Whether ``replan_interval_s`` has passed since the last solve (or there was none)."""
        return self._last_solve_t is None or self._log.t - self._last_solve_t >= self._config.replan_interval_s

    def solve(self, persons: tuple[Point2, ...], *, r_danger: float | None = None,
              r_search: float | None = None) -> LandingSolution:
        """One solve around Xc with these persons (``r_danger`` and ``r_search`` from the configuration
        unless given)."""
        cfg, centre = self._config, self._geometry.require_centre()
        problem = LandingProblem(persons, (centre[0], centre[1]), cfg.r_search if r_search is None else r_search,
                                 cfg.r_danger if r_danger is None else r_danger, cfg.r_scan, cfg.alpha)
        solution = self._solver(problem)
        self._solution = solution
        self._last_solve_t = self._log.t
        return solution

    def forget(self, *, reason_too: bool = False) -> None:
        """No spot any more (and, with ``reason_too``, the last infeasibility is logged again if it recurs)."""
        self._spot = None
        if reason_too:
            self._infeasible_reason = None

    def plan(self, feed: FeedSnapshot, *, margin: float | None = None, accuracy: float | None = None,
             widen: bool = False, fallback_margins: tuple[float, ...] = ()) -> None:
        """Choose a spot with every person of ``feed`` (see the module docstring); ``margin`` beyond
        r_danger (``danger_margin`` unless given), ``accuracy`` only for the log; ``widen``: when
        nothing fits within ``r_search``, search the wider discs of :func:`search_radii` in turn;
        ``fallback_margins``: smaller margins tried in turn (each with the same discs) when nothing
        fits with ``margin``."""
        cfg = self._config
        persons = tuple((p.north, p.east) for p in feed.persons)
        margin = cfg.danger_margin if margin is None else margin
        radius = cfg.r_search
        for margin in (margin, *fallback_margins):
            solution = self.solve(persons, r_danger=cfg.r_danger + margin)
            radius = cfg.r_search
            for radius in search_radii(cfg) if widen and not solution.feasible else ():
                solution = self.solve(persons, r_danger=cfg.r_danger + margin, r_search=radius)
                if solution.feasible:
                    break
            if solution.feasible:
                break
        self._watch_radius = cfg.r_danger + margin / 2
        data: dict[str, Any] = {"persons": len(persons), "reason": solution.reason, "starts": solution.starts,
                                "margin_m": margin, "search_radius_m": radius}
        if accuracy is not None:
            data["accuracy_m"] = accuracy
        if solution.feasible and solution.spot is not None:
            self._spot = (float(solution.spot[0]), float(solution.spot[1]))
            self._infeasible_reason = None
            data.update(spot=r3p(self._spot), objective=solution.objective,
                        min_person_distance=solution.min_person_distance)
            wider = f" (nothing fitted within {cfg.r_search:g} m of the pad: searched {radius:g} m)" \
                if radius > cfg.r_search else ""
            self._log.note(f"landing spot ({self._spot[0]:.2f}, {self._spot[1]:.2f}) chosen: "
                           f"{solution.reason}{wider}", "spot_chosen", data)
            return
        self._spot = None
        if solution.reason != self._infeasible_reason:
            self._log.note(f"no feasible landing spot {margin + cfg.r_danger:.2f} m from everyone within {radius:g} m "
                           f"of the pad ({solution.reason}): "
                           "hovering at the safe height, re-solving at most every "
                           f"{cfg.replan_interval_s:g} s", "spot_infeasible", data)
        self._infeasible_reason = solution.reason


def search_radii(config: MissionConfig) -> tuple[float, ...]:
    """The wider search discs an emergency tries after ``r_search``: steps of ``r_search`` up to
    ``emergency_search_max`` capped at ``r_scan`` (the last one exactly there); none when that is not wider."""
    top = min(config.emergency_search_max, config.r_scan)
    radii: list[float] = []
    radius = config.r_search
    while radius < top - 1e-9:
        radius = min(radius + config.r_search, top)
        radii.append(round(radius, 6))
    return tuple(radii)
