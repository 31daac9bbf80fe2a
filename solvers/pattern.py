"""The "pattern" backend: pattern search over continuous waypoints, as in the paper.

Decision variables (section 4 of the paper): for each robot ``H`` waypoints
``(x, y)`` in R^2, a vector of ``2 N H`` reals.  The paper rounds the continuous
waypoints to cell centres; saropt defines the projection to a feasible path as:

1. round every waypoint to a cell (half away from zero, MATLAB's ``round``);
2. walk from ``p_0``: each waypoint moves the robot one 8-neighbour step towards
   it (the step ``clip(w_j - p, -1, 1)``); a waypoint on the current cell adds no
   move; if the step would enter an obstacle, leave the grid or revisit a cell,
   the axis-aligned parts of the step are tried (larger part first), and if they
   fail too the path ends there;
3. victim conflicts are cut by :func:`~saropt.formulations.repair.resolve_exclusivity`.

The black box is J of the projected paths (computed with
:class:`~saropt.formulations.repair.FastObjective`, the evaluator's formula; the
reported value is the evaluator's).  The optimiser is a generalised pattern search
(GPS): poll ``x +- step * e_k`` for every coordinate, opportunistically (the last
successful direction first), expand the step on success, contract it on failure;
when the step falls below ``min_step``, restart (if ``restarts``) in turn from the
best point with seeded Gaussian noise, from the best point with two robots'
waypoints traded (translated to each other's start: robots in conflict are close,
and coordinate polls cannot move two robots at once), and from a uniform random
point, until the time limit or ``max_evaluations``.
Projected paths are cached, so polls that round to the same paths cost a lookup.

Why not NOMAD: PyNomadBBO 4.6 (NOMAD's Python interface) installs here from a
wheel and works, but its per-evaluation overhead dominates: on a trivial
32-variable black box it managed about 50-70 evaluations per second (96 in 2 s
with its quadratic-model and Nelder-Mead searches off; 2066 in 600 s with its
defaults), where this GPS does 20-40 thousand per second on the real J.  With a
~1 s budget that rules it out.

Warm-started by the given paths: their cells are the initial waypoints (the last
cell repeated up to H).  Deterministic given ``seed`` when ``max_evaluations``
stops it before the time limit.  No bound.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np
from saropt.formulations.evaluator import evaluate
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import (
    FastObjective,
    repair,
    resolve_exclusivity,
    victim_distributions,
)
from saropt.solvers.base import Solver, SolveResult, SolveStatus

__all__ = ["PatternOptions", "PatternSearchSolver", "paths_to_waypoints", "waypoints_to_paths"]


@dataclass(frozen=True)
class PatternOptions:
    """Options of the "pattern" backend (unknown names are an error).

    - ``seed``: seeds the restart noise;
    - ``initial_step``, ``min_step``, ``max_step``: mesh sizes, in cells;
    - ``expand``, ``contract``: step factors on success and failure;
    - ``restarts``: restart (see the module docstring) when the step is below ``min_step``;
    - ``restart_noise``: standard deviation of the restart noise, in cells;
    - ``max_evaluations``: stop after this many black-box calls (None: time limit only).
    """

    seed: int = 0
    initial_step: float = 2.0
    min_step: float = 0.25
    max_step: float = 8.0
    expand: float = 2.0
    contract: float = 0.5
    restarts: bool = True
    restart_noise: float = 1.5
    max_evaluations: int | None = None

    @classmethod
    def from_dict(cls, options: dict[str, Any]) -> PatternOptions:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise ValueError(f"unknown pattern option(s) {', '.join(unknown)}; "
                             f"known: {', '.join(sorted(known))}")
        return cls(**options)


def _round(v: np.ndarray) -> np.ndarray:
    """Round half away from zero (MATLAB's ``round``)."""
    return (np.sign(v) * np.floor(np.abs(v) + 0.5)).astype(int)


def waypoints_to_paths(problem: SupervisorProblem, w: np.ndarray) -> list[np.ndarray]:
    """Legal paths (before victim repair) of waypoints ``w`` of shape ``(N, H, 2)``."""
    lx, ly = problem.shape
    obst = problem.obstacles
    cells = _round(np.asarray(w, dtype=float)).tolist()
    out = []
    for i in range(problem.n_robots):
        cx, cy = int(problem.starts[i, 0]), int(problem.starts[i, 1])
        path = [(cx, cy)]
        seen = {(cx, cy)}
        for tx, ty in cells[i]:
            sx = (tx > cx) - (tx < cx)
            sy = (ty > cy) - (ty < cy)
            if sx == 0 and sy == 0:
                continue
            tries = [(sx, sy)]
            if sx and sy:
                tries += [(sx, 0), (0, sy)] if abs(tx - cx) >= abs(ty - cy) else [(0, sy), (sx, 0)]
            moved = False
            for dx, dy in tries:
                nx, ny = cx + dx, cy + dy
                if 0 <= nx < lx and 0 <= ny < ly and not obst[nx, ny] and (nx, ny) not in seen:
                    cx, cy = nx, ny
                    path.append((cx, cy))
                    seen.add((cx, cy))
                    moved = True
                    break
            if not moved:
                break
        out.append(np.array(path, dtype=int).reshape(-1, 2))
    return out


def paths_to_waypoints(problem: SupervisorProblem, paths: Sequence[np.ndarray]) -> np.ndarray:
    """Waypoints ``(N, H, 2)`` whose projection is ``paths`` (their cells, the last repeated)."""
    h = problem.horizon
    w = np.zeros((problem.n_robots, h, 2))
    for i, p in enumerate(paths):
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        moves = p[1:h + 1]
        if len(moves) == 0:
            moves = p[:1]
        w[i, :len(moves)] = moves
        w[i, len(moves):] = moves[-1]
    return w


class PatternSearchSolver(Solver):
    """Generalised pattern search on waypoint coordinates (see the module docstring)."""

    name: ClassVar[str] = "pattern"
    description: ClassVar[str] = "pattern search over waypoints rounded to cells (the paper's)"
    requires: ClassVar[tuple[str, ...]] = ()
    gives_bound: ClassVar[bool] = False
    exact: ClassVar[bool] = False
    supports_chance: ClassVar[bool] = True
    anytime: ClassVar[bool] = True

    def __init__(self, **options) -> None:
        super().__init__(**options)
        self.settings = PatternOptions.from_dict(self.options)

    def _restart_point(self, problem: SupervisorProblem, best: np.ndarray, k: int,
                       rng: np.random.Generator, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Restart k: the best point with noise; every third, two robots' waypoints traded
        (translated to each other's start); every third, a uniform point of the box."""
        n_rob = problem.n_robots
        if k % 3 == 1 and n_rob > 1:
            pairs = [(i, j) for i in range(n_rob) for j in range(i + 1, n_rob)]
            i, j = pairs[(k // 3) % len(pairs)]
            w = best.reshape(n_rob, -1, 2).copy()
            si, sj = problem.starts[i], problem.starts[j]
            w[i], w[j] = w[j] - sj + si, w[i] - si + sj
            return w.ravel()
        if k % 3 == 2:
            return rng.uniform(lo, hi)
        return best + rng.normal(0.0, self.settings.restart_noise, best.size)

    def _solve(self, problem: SupervisorProblem, warm_start: Sequence[np.ndarray] | None,
               time_limit_s: float, t0: float) -> SolveResult:
        opt = self.settings
        deadline = t0 + max(float(time_limit_s), 0.0) * 0.97 - 0.002
        rng = np.random.default_rng(opt.seed)
        fast = FastObjective(problem)
        pi = victim_distributions(problem)
        warm = repair(problem, warm_start, score=fast, pi=pi)
        ev_warm = evaluate(problem, warm)
        lx, ly = problem.shape
        h = problem.horizon
        lo = np.empty((problem.n_robots, h, 2))
        hi = np.empty_like(lo)
        for i, s in enumerate(problem.starts):
            lo[i, :, 0], hi[i, :, 0] = max(s[0] - h, 0) - 0.49, min(s[0] + h, lx - 1) + 0.49
            lo[i, :, 1], hi[i, :, 1] = max(s[1] - h, 0) - 0.49, min(s[1] + h, ly - 1) + 0.49
        lo, hi = lo.ravel(), hi.ravel()
        cache: dict[bytes, tuple[float, list[np.ndarray]]] = {}
        calls = 0

        def f(x: np.ndarray) -> tuple[float, list[np.ndarray]]:
            nonlocal calls
            calls += 1
            paths = waypoints_to_paths(problem, x.reshape(problem.n_robots, h, 2))
            key = b"|".join(p.tobytes() for p in paths)
            hit = cache.get(key)
            if hit is not None:
                return hit
            if problem.n_victims:
                paths = resolve_exclusivity(problem, paths, score=fast, pi=pi)
            cache[key] = (fast(paths), paths)
            return cache[key]

        def stop() -> bool:
            return time.perf_counter() >= deadline or (
                opt.max_evaluations is not None and calls >= opt.max_evaluations)

        x = np.clip(paths_to_waypoints(problem, warm).ravel(), lo, hi)
        fx, px = f(x)
        best_x, best_f, best_p = x.copy(), fx, px
        n = x.size
        dirs = [(k, s) for k in range(n) for s in (1.0, -1.0)]
        step = opt.initial_step
        polls = restarts = 0
        converged = False
        while not stop():
            improved = False
            for idx, (k, s) in enumerate(dirs):
                if stop():
                    break
                y = x.copy()
                y[k] = min(max(y[k] + s * step, lo[k]), hi[k])
                if y[k] == x[k]:
                    continue
                fy, py = f(y)
                polls += 1
                if fy > fx + 1e-12 * (1.0 + abs(fx)):
                    x, fx, px = y, fy, py
                    dirs.insert(0, dirs.pop(idx))
                    improved = True
                    break
            if fx > best_f:
                best_x, best_f, best_p = x.copy(), fx, px
            if improved:
                step = min(step * opt.expand, opt.max_step)
                continue
            step *= opt.contract
            if step < opt.min_step:
                if not opt.restarts:
                    converged = True
                    break
                restarts += 1
                x = np.clip(self._restart_point(problem, best_x, restarts, rng, lo, hi), lo, hi)
                fx, px = f(x)
                step = opt.initial_step
        ev = evaluate(problem, best_p)
        paths = best_p
        msg = f"{calls} evaluations ({len(cache)} distinct path sets), {restarts} restarts"
        if ev.violations or ev.objective < ev_warm.objective:
            if ev.violations:
                msg += f"; result infeasible ({'; '.join(ev.violations)}), warm start kept"
            paths, ev = warm, ev_warm
        limited = opt.max_evaluations is not None and calls >= opt.max_evaluations
        status = SolveStatus.FEASIBLE if limited or converged else SolveStatus.TIME_LIMIT
        return SolveResult(status, tuple(paths), ev.objective, None, time.perf_counter() - t0,
                           calls, self.name, msg, {"distinct": len(cache), "restarts": restarts})
