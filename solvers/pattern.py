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
point, until ``max_evaluations`` black-box calls (the work budget).
Projected paths are cached, so polls that round to the same paths cost a lookup.

Warm-started by the given paths: their cells are the initial waypoints (the last
cell repeated up to H).  Deterministic given ``seed``.  No bound.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from pydantic import Field
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import FastObjective, resolve_exclusivity, victim_distributions
from saropt.solvers.base import SearchContext, SearchOutcome, Solver, SolverOptions

__all__ = ["PatternOptions", "PatternSearchSolver", "paths_to_waypoints", "waypoints_to_paths"]


class PatternOptions(SolverOptions):
    """Options of the "pattern" backend (the mesh and its restarts: see the module docstring)."""

    max_evaluations: int = Field(15_000, ge=1, le=10**9, description="The work budget, in "
                                 "black-box calls.")
    initial_step: float = Field(2.0, gt=0.0, description="First mesh size, in cells.")
    min_step: float = Field(0.25, gt=0.0, description="Mesh size below which the search "
                            "restarts (or stops without restarts), in cells.")
    max_step: float = Field(8.0, gt=0.0, description="Largest mesh size, in cells.")
    expand: float = Field(2.0, ge=1.0, description="Step factor after a successful poll.")
    contract: float = Field(0.5, gt=0.0, lt=1.0, description="Step factor after a failed poll.")
    restarts: bool = Field(True, description="Restart from the best point with noise when the "
                           "step falls below min_step.")
    restart_noise: float = Field(1.5, ge=0.0, description="Standard deviation of the restart "
                                 "noise, in cells.")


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


class _BlackBox:
    """J of the projected paths of a waypoint vector, cached by the projected paths."""

    def __init__(self, problem: SupervisorProblem) -> None:
        self.problem = problem
        self.fast = FastObjective(problem)
        self.pi = victim_distributions(problem)
        self.cache: dict[bytes, tuple[float, list[np.ndarray]]] = {}
        self.calls = 0

    def __call__(self, x: np.ndarray) -> tuple[float, list[np.ndarray]]:
        p = self.problem
        self.calls += 1
        paths = waypoints_to_paths(p, x.reshape(p.n_robots, p.horizon, 2))
        key = b"|".join(q.tobytes() for q in paths)
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        if p.n_victims:
            paths = resolve_exclusivity(p, paths, score=self.fast, pi=self.pi)
        self.cache[key] = (self.fast(paths), paths)
        return self.cache[key]


def _box(problem: SupervisorProblem) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the waypoint vector: H moves around each start, inside the grid."""
    lx, ly = problem.shape
    h = problem.horizon
    lo = np.empty((problem.n_robots, h, 2))
    hi = np.empty_like(lo)
    for i, s in enumerate(problem.starts):
        lo[i, :, 0], hi[i, :, 0] = max(s[0] - h, 0) - 0.49, min(s[0] + h, lx - 1) + 0.49
        lo[i, :, 1], hi[i, :, 1] = max(s[1] - h, 0) - 0.49, min(s[1] + h, ly - 1) + 0.49
    return lo.ravel(), hi.ravel()


class PatternSearchSolver(Solver):
    """Generalised pattern search on waypoint coordinates (see the module docstring)."""

    name: ClassVar[str] = "pattern"
    description: ClassVar[str] = "pattern search over waypoints rounded to cells (the paper's)"
    anytime: ClassVar[bool] = True
    Options: ClassVar[type[SolverOptions]] = PatternOptions
    budgets: ClassVar[dict] = {"small": {"max_evaluations": 1_500},
                               "default": {"max_evaluations": 15_000},
                               "large": {"max_evaluations": 150_000}}
    work_unit: ClassVar[str] = "evaluations"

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
        return best + rng.normal(0.0, self.options.restart_noise, best.size)

    def _search(self, problem: SupervisorProblem, ctx: SearchContext) -> SearchOutcome:
        opt = ctx.options
        rng = np.random.default_rng(opt.seed)
        f = _BlackBox(problem)
        lo, hi = _box(problem)

        def stop() -> bool:
            return f.calls >= opt.max_evaluations or ctx.out_of_time()

        x = np.clip(paths_to_waypoints(problem, ctx.warm).ravel(), lo, hi)
        fx, px = f(x)
        best_x, best_f, best_p = x.copy(), fx, px
        dirs = [(k, s) for k in range(x.size) for s in (1.0, -1.0)]
        step = opt.initial_step
        restarts = 0
        converged = False
        while not stop():
            x, fx, px, improved = self._poll(f, x, fx, px, dirs, step, lo, hi, stop)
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
                if stop():
                    break
                restarts += 1
                x = np.clip(self._restart_point(problem, best_x, restarts, rng, lo, hi), lo, hi)
                fx, px = f(x)
                step = opt.initial_step
        ctx.note(f"{f.calls} evaluations ({len(f.cache)} distinct path sets), {restarts} restarts")
        exhausted = f.calls >= opt.max_evaluations
        return SearchOutcome(candidates=[best_p], work=f.calls, iterations=restarts,
                             budget_exhausted=exhausted and not converged,
                             timed_out=not exhausted and not converged and ctx.out_of_time(),
                             info={"distinct": len(f.cache), "restarts": restarts})

    @staticmethod
    def _poll(f: _BlackBox, x: np.ndarray, fx: float, px: list[np.ndarray], dirs: list,
              step: float, lo: np.ndarray, hi: np.ndarray, stop):
        """One opportunistic poll of ``x +- step e_k``: the new point and whether it improved.

        The successful direction moves to the front of ``dirs``.
        """
        for idx, (k, s) in enumerate(dirs):
            if stop():
                break
            y = x.copy()
            y[k] = min(max(y[k] + s * step, lo[k]), hi[k])
            if y[k] == x[k]:
                continue
            fy, py = f(y)
            if fy > fx + 1e-12 * (1.0 + abs(fx)):
                dirs.insert(0, dirs.pop(idx))
                return y, fy, py, True
        return x, fx, px, False
