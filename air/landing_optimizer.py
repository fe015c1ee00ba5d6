"""Adaptive emergency landing: the spot far from the people around the pad (paper section 3.2).

The spot ``Xo`` maximises ``f(Xo) = sum_i w_i * ||Xo - Xi||`` with ``w_i = 1 / ||Xi - Xc||**alpha``
subject to ``||Xo - Xi|| >= r_d`` for every person and ``||Xo - Xc|| <= r_l``.

Decisions
---------
* The objective counts the persons within ``r_scan`` of the centre (the paper's scan zone); the danger
  constraint holds for every person given, inside the scan zone or not.
* A person at (or very near) the centre gets the weight ``1 / max(d, d_floor)**alpha``.
* ``f`` is convex, so over the feasible set (search disc minus the open danger discs) its maximum lies on
  an extreme point of that set's convex hull: a feasible point of the search rim, or a corner where two
  circles (rim and danger circle, or two danger circles) cross. Points inside a danger arc are never
  extreme (a short tangent segment through them stays feasible).
* :func:`choose_landing_spot` therefore evaluates the rim densely (about one sample per centimetre,
  vectorised) and every feasible corner exactly, and polishes the best of those seeds with SLSQP using
  analytic gradients. Along the rim ``f'' >= -sum(w) / r_l``, so no rim point beats the best sample or
  corner next to it by more than ``sum(w) * h**2 / (8 r_l)`` (h: sample spacing). Seeds that cannot beat
  the best polished point by that bound are skipped; at most ``starts`` seeds are polished. Since every
  safe point is at least r_d > 0 from every person, the result is within a relative
  ``h**2 / (8 r_l r_d)`` of the optimum (2.5e-5 for r_l = 1 m, r_d = 0.5 m, h = 1 cm) whatever SLSQP
  does; in practice SLSQP closes that gap to about 1e-10.
* Danger constraints cover only the persons whose danger disc reaches the search disc (the others
  cannot bind); SLSQP sees ``||z - Xi||**2 >= r_d**2`` and ``||z|| <= 1`` in units of r_l.
* No person in the scan zone: the centre itself if it is safe (objective 0); otherwise the safe point
  nearest the centre. No safe point at all: ``feasible=False`` with a reason, never an exception.
* A point is safe when it breaks no constraint by more than ``FEASIBILITY_TOL_M``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from panodock.checks import finite as _as_finite

FloatArray = NDArray[np.float64]

FEASIBILITY_TOL_M = 1e-6
"""Largest constraint violation (metres) still counted as safe."""
DEFAULT_D_FLOOR_M = 0.1
"""Distance floor for the weights of persons at or near the centre (metres)."""
RIM_STEP_M = 0.01
"""Spacing of the dense rim evaluation (metres of arc)."""
_RIM_SAMPLES_MIN = 64
_RIM_SAMPLES_MAX = 4096
_NORM_GUARD = 1e-12
_PAPER_START_OFFSET_M = 0.01
_POLISH_FTOL = 1e-10  # on f / sum(w): relative precision far below any use; tighter costs iterations
_POLISH_MAX_ITER = 100


@dataclass(frozen=True)
class LandingProblem:
    """One emergency landing question: persons around the pad, in the pad's (north, east) frame."""

    persons: tuple[tuple[float, float], ...]
    centre: tuple[float, float]
    r_search: float
    r_danger: float
    r_scan: float
    alpha: float

    def __post_init__(self) -> None:
        try:
            raw = tuple(self.persons)
        except TypeError:
            raise ValueError(f"persons must be a sequence of (north, east) pairs, got {self.persons!r}") from None
        persons = tuple(_as_point(p, f"persons[{i}]") for i, p in enumerate(raw))
        object.__setattr__(self, "persons", persons)
        object.__setattr__(self, "centre", _as_point(self.centre, "centre"))
        for name in ("r_search", "r_danger", "r_scan", "alpha"):
            object.__setattr__(self, name, _as_non_negative(getattr(self, name), name))
        if self.r_search > self.r_scan:
            raise ValueError(
                f"r_search ({self.r_search} m) must not exceed r_scan ({self.r_scan} m): "
                "the camera sees no further than the scan zone"
            )


@dataclass(frozen=True)
class LandingSolution:
    """The chosen spot, or why there is none."""

    feasible: bool
    spot: tuple[float, float] | None
    objective: float | None
    min_person_distance: float | None
    reason: str
    starts: int


@dataclass(frozen=True)
class _Scene:
    """A problem in arrays, every position relative to the centre."""

    centre: FloatArray  # (2,)
    persons: FloatArray  # (N, 2) all persons
    scan: FloatArray  # (k, 2) persons in the scan zone
    weights: FloatArray  # (k,)
    guards: FloatArray  # (m, 2) persons whose danger disc reaches the search disc
    r_search: float
    r_danger: float


def _as_point(value: Any, what: str) -> tuple[float, float]:
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{what} must be a (north, east) pair of numbers, got {value!r}")
    try:
        pair = tuple(value)
    except TypeError:
        raise ValueError(f"{what} must be a (north, east) pair of numbers, got {value!r}") from None
    if len(pair) != 2:
        raise ValueError(f"{what} must have 2 coordinates (north, east), got {len(pair)}")
    north, east = (_as_finite(v, what) for v in pair)
    return (north, east)


def _as_non_negative(value: Any, what: str) -> float:
    number = _as_finite(value, what)
    if number < 0.0:
        raise ValueError(f"{what} must be >= 0, got {number}")
    return number


def _check_d_floor(d_floor: float) -> float:
    number = _as_finite(d_floor, "d_floor")
    if number <= 0.0:
        raise ValueError(f"d_floor must be > 0 (it keeps the weights finite), got {number}")
    return number


def _scene(problem: LandingProblem, d_floor: float) -> _Scene:
    centre = np.asarray(problem.centre, dtype=np.float64)
    persons = np.asarray(problem.persons, dtype=np.float64).reshape(-1, 2) - centre
    dist = np.hypot(persons[:, 0], persons[:, 1])
    in_scan = dist <= problem.r_scan
    weights = 1.0 / np.maximum(dist[in_scan], d_floor) ** problem.alpha
    reaches = dist < problem.r_search + problem.r_danger + FEASIBILITY_TOL_M
    return _Scene(
        centre=centre,
        persons=persons,
        scan=persons[in_scan],
        weights=weights,
        guards=persons[reaches],
        r_search=problem.r_search,
        r_danger=problem.r_danger,
    )


def _objective_at(points: FloatArray, scan: FloatArray, weights: FloatArray) -> FloatArray:
    """``f`` at each of ``points`` (M, 2), all relative to the centre."""
    total = np.zeros(points.shape[0])
    for (north, east), weight in zip(scan, weights):
        total += weight * np.hypot(points[:, 0] - north, points[:, 1] - east)
    return total


def _violation_at(points: FloatArray, scene: _Scene) -> FloatArray:
    """Largest constraint violation (metres, 0 when safe) at each of ``points`` (M, 2)."""
    worst = np.maximum(np.hypot(points[:, 0], points[:, 1]) - scene.r_search, 0.0)
    for north, east in scene.guards:
        gap = scene.r_danger - np.hypot(points[:, 0] - north, points[:, 1] - east)
        np.maximum(worst, gap, out=worst)
    return worst


def _circle_crossings(c1: FloatArray, r1: FloatArray, c2: FloatArray, r2: FloatArray) -> FloatArray:
    """Crossing points (Q, 2) of the circle pairs (c1[j], r1[j]) and (c2[j], r2[j])."""
    delta = c2 - c1
    dist = np.hypot(delta[:, 0], delta[:, 1])
    ok = (dist > _NORM_GUARD) & (dist <= r1 + r2) & (dist >= np.abs(r1 - r2))
    if not np.any(ok):
        return np.empty((0, 2))
    c1, r1, r2, delta, dist = c1[ok], r1[ok], r2[ok], delta[ok], dist[ok]
    along = (r1**2 - r2**2 + dist**2) / (2.0 * dist)
    across = np.sqrt(np.maximum(r1**2 - along**2, 0.0))
    unit = delta / dist[:, None]
    base = c1 + along[:, None] * unit
    normal = np.stack([-unit[:, 1], unit[:, 0]], axis=1)
    return np.concatenate([base + across[:, None] * normal, base - across[:, None] * normal])


def _corners(scene: _Scene) -> FloatArray:
    """Where the search rim meets a danger circle, and where two danger circles meet inside the disc."""
    guards, r_d, r_l = scene.guards, scene.r_danger, scene.r_search
    m = guards.shape[0]
    if m == 0:
        return np.empty((0, 2))
    rim = _circle_crossings(np.zeros((m, 2)), np.full(m, r_l), guards, np.full(m, r_d))
    first, second = np.triu_indices(m, 1)
    pairs = _circle_crossings(guards[first], np.full(first.size, r_d), guards[second], np.full(first.size, r_d))
    pairs = pairs[np.hypot(pairs[:, 0], pairs[:, 1]) <= r_l + FEASIBILITY_TOL_M]
    return np.concatenate([rim, pairs])


def _rim(r_l: float) -> tuple[FloatArray, float]:
    """Evenly spaced rim samples and their arc spacing."""
    count = int(np.clip(math.ceil(2.0 * math.pi * r_l / RIM_STEP_M), _RIM_SAMPLES_MIN, _RIM_SAMPLES_MAX))
    angle = np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
    return r_l * np.stack([np.cos(angle), np.sin(angle)], axis=1), 2.0 * math.pi * r_l / count


def _rim_local_maxima(values: FloatArray) -> NDArray[np.intp]:
    """Indices of (circular) local maxima of ``values``; -inf marks unsafe samples."""
    before, after = np.roll(values, 1), np.roll(values, -1)
    keep = np.isfinite(values) & (values > before) & (values >= after)
    found = np.flatnonzero(keep)
    if found.size == 0 and np.any(np.isfinite(values)):
        found = np.array([int(np.argmax(values))])
    return found


def _polish(scene: _Scene, seed: FloatArray) -> FloatArray | None:
    """SLSQP with analytic gradients from ``seed``, in units of r_search; the end point or None."""
    scale = scene.r_search
    scan, guards = scene.scan / scale, scene.guards / scale
    weights = scene.weights / max(float(scene.weights.sum()), _NORM_GUARD)
    danger_sq = (scene.r_danger / scale) ** 2

    def negative_f(z: FloatArray) -> tuple[float, FloatArray]:
        delta = z - scan
        norm = np.maximum(np.hypot(delta[:, 0], delta[:, 1]), _NORM_GUARD)
        grad = (weights / norm) @ delta
        return -float(weights @ norm), -grad

    def inside_rim(z: FloatArray) -> FloatArray:
        return np.array([1.0 - math.hypot(z[0], z[1])])

    def inside_rim_jac(z: FloatArray) -> FloatArray:
        return -(z / max(math.hypot(z[0], z[1]), _NORM_GUARD))[None, :]

    constraints = [{"type": "ineq", "fun": inside_rim, "jac": inside_rim_jac}]
    if guards.shape[0]:
        constraints.append(
            {
                "type": "ineq",
                "fun": lambda z: np.sum((z - guards) ** 2, axis=1) - danger_sq,
                "jac": lambda z: 2.0 * (z - guards),
            }
        )
    result = minimize(
        negative_f,
        seed / scale,
        jac=True,
        method="SLSQP",
        constraints=constraints,
        options={"ftol": _POLISH_FTOL, "maxiter": _POLISH_MAX_ITER},
    )
    end = np.asarray(result.x, dtype=np.float64) * scale
    if not np.all(np.isfinite(end)):
        return None
    radius = math.hypot(end[0], end[1])
    if radius > scene.r_search:  # a hair outside the rim: back onto it
        end = end * (scene.r_search / radius)
    return end


def _solution(problem: LandingProblem, scene: _Scene, spot: FloatArray, reason: str, starts: int) -> LandingSolution:
    value = float(_objective_at(spot[None, :], scene.scan, scene.weights)[0])
    nearest = None
    if scene.persons.shape[0]:
        nearest = float(np.min(np.hypot(scene.persons[:, 0] - spot[0], scene.persons[:, 1] - spot[1])))
    absolute = spot + scene.centre
    return LandingSolution(True, (float(absolute[0]), float(absolute[1])), value, nearest, reason, starts)


def _infeasible(reason: str, starts: int) -> LandingSolution:
    return LandingSolution(False, None, None, None, f"infeasible: {reason}", starts)


_NO_SAFE_POINT = "every point of the search disc lies within r_danger of a person"


def _nearest_safe_point(problem: LandingProblem, scene: _Scene) -> LandingSolution:
    """No person in the scan zone but the centre is unsafe: the safe point nearest the centre."""
    guards = scene.guards
    dist = np.hypot(guards[:, 0], guards[:, 1])
    away = np.where(dist[:, None] > _NORM_GUARD, -guards / np.maximum(dist, _NORM_GUARD)[:, None], [1.0, 0.0])
    pushed = guards + scene.r_danger * away
    rim, _ = _rim(scene.r_search)
    candidates = np.concatenate([pushed, _corners(scene), rim])
    safe = candidates[_violation_at(candidates, scene) <= FEASIBILITY_TOL_M]
    if safe.shape[0] == 0:
        return _infeasible(_NO_SAFE_POINT, 0)
    best = safe[int(np.argmin(np.hypot(safe[:, 0], safe[:, 1])))]
    return _solution(problem, scene, best, "no person in scan zone; centre in a danger zone, nearest safe point", 0)


def _describe(scene: _Scene, spot: FloatArray) -> str:
    on_rim = math.hypot(spot[0], spot[1]) >= scene.r_search - FEASIBILITY_TOL_M
    guards = scene.guards
    at_danger = guards.shape[0] > 0 and bool(
        np.min(np.hypot(guards[:, 0] - spot[0], guards[:, 1] - spot[1])) <= scene.r_danger + FEASIBILITY_TOL_M
    )
    if on_rim and at_danger:
        return "optimum on the search rim at the edge of a danger zone"
    if on_rim:
        return "optimum on the search rim"
    return "optimum inside the search disc where danger zones meet"


def objective(problem: LandingProblem, spot: tuple[float, float], *, d_floor: float = DEFAULT_D_FLOOR_M) -> float:
    """``f(spot) = sum_i w_i ||spot - Xi||`` over the persons in the scan zone."""
    scene = _scene(problem, _check_d_floor(d_floor))
    point = np.asarray(_as_point(spot, "spot")) - scene.centre
    return float(_objective_at(point[None, :], scene.scan, scene.weights)[0])


def constraint_violation(problem: LandingProblem, spot: tuple[float, float]) -> float:
    """Largest constraint violation of ``spot`` in metres (0 when it keeps every constraint)."""
    scene = _scene(problem, DEFAULT_D_FLOOR_M)
    point = np.asarray(_as_point(spot, "spot")) - scene.centre
    return float(_violation_at(point[None, :], scene)[0])


def choose_landing_spot(
    problem: LandingProblem, *, starts: int = 16, d_floor: float = DEFAULT_D_FLOOR_M
) -> LandingSolution:
    """The safe spot in the search disc farthest (weighted) from the people in the scan zone.

    Parameters
    ----------
    problem
        Persons, centre and radii.
    starts
        Most SLSQP runs; the best distinct seeds (rim local maxima and corners) are polished first,
        and seeds that provably cannot win are skipped, so ``LandingSolution.starts`` may be smaller.
    d_floor
        Distance floor (metres) of the weights of persons at or near the centre.
    """
    if isinstance(starts, bool) or not isinstance(starts, (int, np.integer)) or starts < 1:
        raise ValueError(f"starts must be an integer >= 1, got {starts!r}")
    scene = _scene(problem, _check_d_floor(d_floor))
    origin = np.zeros(2)
    if scene.scan.shape[0] == 0:
        if _violation_at(origin[None, :], scene)[0] <= FEASIBILITY_TOL_M:
            return _solution(problem, scene, origin, "no person in scan zone", 0)
        return _nearest_safe_point(problem, scene)
    if scene.r_search == 0.0:
        if _violation_at(origin[None, :], scene)[0] <= FEASIBILITY_TOL_M:
            return _solution(problem, scene, origin, "search radius is zero: the centre is the only spot", 0)
        return _infeasible("search radius is zero and the centre lies within r_danger of a person", 0)

    rim, spacing = _rim(scene.r_search)
    rim_values = _objective_at(rim, scene.scan, scene.weights)
    rim_values[_violation_at(rim, scene) > FEASIBILITY_TOL_M] = -np.inf
    corners = _corners(scene)
    corners = corners[_violation_at(corners, scene) <= FEASIBILITY_TOL_M]
    seeds = np.concatenate([rim[_rim_local_maxima(rim_values)], corners])
    if seeds.shape[0] == 0:
        return _infeasible(_NO_SAFE_POINT, 0)
    seed_values = _objective_at(seeds, scene.scan, scene.weights)
    order = np.argsort(-seed_values, kind="stable")
    slack = float(scene.weights.sum()) * spacing**2 / (8.0 * scene.r_search)

    best, best_value = seeds[order[0]], float(seed_values[order[0]])
    runs = 0
    for index in order:
        if runs >= starts or seed_values[index] + slack <= best_value:
            break
        end = _polish(scene, seeds[index])
        runs += 1
        if end is None or _violation_at(end[None, :], scene)[0] > FEASIBILITY_TOL_M:
            continue
        value = float(_objective_at(end[None, :], scene.scan, scene.weights)[0])
        if value > best_value:
            best, best_value = end, value
    return _solution(problem, scene, best, _describe(scene, best), runs)


def paper_single_start(problem: LandingProblem, *, d_floor: float = DEFAULT_D_FLOOR_M) -> LandingSolution:
    """The paper's own approach: one SLSQP start at ``Xc + (0.01, 0.01)``, numeric gradients.

    One norm constraint per person (all persons given) plus the search disc, the box bounds
    ``Xc +- r_search`` of the paper's argmax, ``tol=1e-10``. Whatever it ends at is reported; a point
    that breaks a constraint is reported as infeasible.
    """
    scene = _scene(problem, _check_d_floor(d_floor))
    scan, weights, r_l, r_d = scene.scan, scene.weights, scene.r_search, scene.r_danger

    def negative_f(x: FloatArray) -> float:
        return -float(np.sum(weights * np.hypot(x[0] - scan[:, 0], x[1] - scan[:, 1])))

    constraints: list[dict[str, Any]] = [{"type": "ineq", "fun": lambda x: r_l - math.hypot(x[0], x[1])}]
    for north, east in scene.persons:
        constraints.append(
            {"type": "ineq", "fun": lambda x, n=north, e=east: math.hypot(x[0] - n, x[1] - e) - r_d}
        )
    result = minimize(
        negative_f,
        np.array([_PAPER_START_OFFSET_M, _PAPER_START_OFFSET_M]),
        method="SLSQP",
        bounds=[(-r_l, r_l), (-r_l, r_l)],
        constraints=constraints,
        tol=1e-10,
    )
    end = np.asarray(result.x, dtype=np.float64)
    if not np.all(np.isfinite(end)):
        return _infeasible(f"paper single start ended at a non-finite point ({result.message})", 1)
    broken = float(_violation_at(end[None, :], scene)[0])
    if broken > FEASIBILITY_TOL_M:
        return _infeasible(f"paper single start ends {broken:.3g} m outside a constraint ({result.message})", 1)
    return _solution(problem, scene, end, f"paper single start: {result.message}", 1)


def dense_grid_optimum(
    problem: LandingProblem, *, step: float = 0.01, d_floor: float = DEFAULT_D_FLOOR_M
) -> tuple[float, tuple[float, float]] | None:
    """Brute force: the best safe point of a ``step``-metre grid over the search disc, or None.

    The grid is centred on the pad; a point is kept when it lies in the disc and at least r_danger
    from every person (no tolerance). With no person in the scan zone every point scores 0 and the
    first safe one is returned.
    """
    step = _as_finite(step, "step")
    if step <= 0.0:
        raise ValueError(f"step must be > 0, got {step}")
    scene = _scene(problem, _check_d_floor(d_floor))
    half = int(math.floor(scene.r_search / step))
    ticks = np.arange(-half, half + 1) * step
    north, east = np.meshgrid(ticks, ticks, indexing="ij")
    inside = north**2 + east**2 <= scene.r_search**2
    points = np.stack([north[inside], east[inside]], axis=1)
    danger_sq = scene.r_danger**2
    for gn, ge in scene.guards:
        points = points[(points[:, 0] - gn) ** 2 + (points[:, 1] - ge) ** 2 >= danger_sq]
    if points.shape[0] == 0:
        return None
    values = _objective_at(points, scene.scan, scene.weights)
    best = int(np.argmax(values))
    spot = points[best] + scene.centre
    return float(values[best]), (float(spot[0]), float(spot[1]))
