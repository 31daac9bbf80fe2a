"""Make candidate paths feasible, and score many candidates fast.

Shared by every heuristic and rounding backend.  :func:`repair` turns any
candidate (too long, illegal moves, obstacles, repeated cells, victim conflicts,
wrong start, missing robots) into paths that :func:`~saropt.formulations.evaluator.check_feasible`
accepts, changing as little as it can:

1. :func:`legal_prefix`: prepend the start if the path does not begin there, then
   keep the longest prefix of at most ``horizon`` moves in which every move goes
   to an 8-neighbour inside the grid, off known obstacles, never back on a cell
   already visited;
2. :func:`resolve_exclusivity`: while two or more robots share a known victim
   (hard: its last-seen cell on their paths after ``p_0``; chance: a meeting bound
   ``m_iv > epsilon``), keep one of them and cut the others' paths just before the
   conflicting cell (chance: before the step at which their ``m_iv`` first exceeds
   epsilon); the robot kept is the one whose choice gives the largest J (the
   evaluator by default).  Cutting only lowers every ``m_iv``, so this ends.

The stay paths ``[p_0]`` are always feasible (obstacles and victims count only
after ``p_0``), so a repaired candidate exists for every problem.

:class:`ScanField` keeps the predicted uncertainty of all robots' scans as one
padded flat array, so one scan, un-scan or the certainty gain of a batch of
candidate cells costs O(stencil) numpy work; :class:`FastObjective` uses it to
compute the evaluator's J (same formula, to rounding) some ten times faster.
Solvers may use either for search, but report ``evaluate(problem, paths).objective``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from saropt.formulations.evaluator import grade_scale, objective
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.victim_spread import NEIGHBOURS, position_distributions

from saropt.world.sensor import stencil

__all__ = [
    "STEPS",
    "FastObjective",
    "ScanField",
    "exclusivity_conflicts",
    "legal_prefix",
    "repair",
    "resolve_exclusivity",
    "stay_paths",
    "victim_distributions",
]

STEPS = NEIGHBOURS  # the 8 moves, in the order of the two-step gain columns

Score = Callable[[Sequence[np.ndarray]], float]


def stay_paths(problem: SupervisorProblem) -> list[np.ndarray]:
    """The paths ``[p_0]``: every robot stays (always feasible)."""
    return [np.array(s, dtype=int).reshape(1, 2) for s in problem.starts]


def legal_prefix(problem: SupervisorProblem, robot: int,
                 path: np.ndarray | Sequence | None) -> np.ndarray:
    """The longest legal prefix of ``path`` for ``robot`` (start prepended if missing)."""
    start = np.asarray(problem.starts[robot], dtype=int)
    p = np.asarray(path, dtype=int).reshape(-1, 2) if path is not None else np.zeros((0, 2), int)
    if len(p) == 0 or tuple(p[0]) != tuple(start):
        p = np.vstack([start[None, :], p])
    lx, ly = problem.shape
    seen = {tuple(start)}
    keep = 1
    for k in range(1, min(len(p), problem.horizon + 1)):
        x, y = int(p[k, 0]), int(p[k, 1])
        step = max(abs(x - int(p[k - 1, 0])), abs(y - int(p[k - 1, 1])))
        if step != 1 or not (0 <= x < lx and 0 <= y < ly) or problem.obstacles[x, y] \
                or (x, y) in seen:
            break
        seen.add((x, y))
        keep = k + 1
    return p[:keep].copy()


def victim_distributions(problem: SupervisorProblem) -> np.ndarray | None:
    """pi[v, j, x, y] of the chance version (None for hard exclusivity or no victims)."""
    if problem.chance_epsilon is None or problem.n_victims == 0:
        return None
    return position_distributions(problem.victim_pos, problem.victim_age, problem.obstacles,
                                  problem.stay_probability, problem.horizon)


def _cut_index(problem: SupervisorProblem, path: np.ndarray, victim: int,
               pi: np.ndarray | None) -> int:
    """Length of the prefix of ``path`` that no longer conflicts over ``victim``."""
    if pi is None:
        hit = np.flatnonzero((path[1:] == problem.victim_pos[victim]).all(axis=1))
        return int(hit[0]) + 1 if hit.size else len(path)
    j = np.arange(1, min(len(path), pi.shape[1]))
    cum = np.cumsum(pi[victim, j, path[j, 0], path[j, 1]])
    over = np.flatnonzero(cum > problem.chance_epsilon)
    return int(over[0]) + 1 if over.size else len(path)


def exclusivity_conflicts(problem: SupervisorProblem, paths: Sequence[np.ndarray],
                          pi: np.ndarray | None = None) -> list[tuple[int, list[int]]]:
    """Victims claimed by two or more robots, as ``(victim, robots)`` pairs.

    Hard version: the victim's cell is on the robots' paths after ``p_0``; chance
    version: ``m_iv > epsilon`` (no tolerance, stricter than the evaluator's check
    by 1e-9), with ``pi`` from :func:`victim_distributions` unless given.
    """
    if pi is None:
        pi = victim_distributions(problem)
    out = []
    for v in range(problem.n_victims):
        on = [i for i, p in enumerate(paths) if _cut_index(problem, p, v, pi) < len(p)]
        if len(on) > 1:
            out.append((v, on))
    return out


def resolve_exclusivity(problem: SupervisorProblem, paths: Sequence[np.ndarray],
                        score: Score | None = None,
                        pi: np.ndarray | None = None) -> list[np.ndarray]:
    """Cut paths until no victim is claimed twice; per conflict keep the robot giving the best J.

    ``paths`` must already be legal (see :func:`legal_prefix`); ``score`` defaults
    to the evaluator's J; ``pi`` (chance version) to :func:`victim_distributions`.
    """
    paths = [np.asarray(p, dtype=int).reshape(-1, 2) for p in paths]
    if problem.n_victims == 0:
        return paths
    if score is None:
        score = (lambda ps: objective(problem, ps))
    if pi is None:
        pi = victim_distributions(problem)
    while True:
        conflicts = exclusivity_conflicts(problem, paths, pi)
        if not conflicts:
            return paths
        v, robots = conflicts[0]
        best, best_j = None, -np.inf
        for keep in robots:
            trial = list(paths)
            for r in robots:
                if r != keep:
                    trial[r] = trial[r][: _cut_index(problem, trial[r], v, pi)]
            j = score(trial)
            if j > best_j:
                best, best_j = trial, j
        paths = best  # type: ignore[assignment]


def repair(problem: SupervisorProblem, paths: Sequence[np.ndarray] | None,
           score: Score | None = None, pi: np.ndarray | None = None) -> list[np.ndarray]:
    """Feasible paths close to ``paths`` (None or missing robots: the stay paths)."""
    paths = list(paths) if paths is not None else []
    out = []
    for i in range(problem.n_robots):
        out.append(legal_prefix(problem, i, paths[i] if i < len(paths) else None))
    return resolve_exclusivity(problem, out, score=score, pi=pi)


class ScanField:
    """Predicted uncertainty of all robots' scans, as one padded flat array.

    Cells are flat ids ``x * Ly + y``.  ``zp`` holds z padded by ``pad`` cells of
    zero on every side (the largest stencil half-width plus one, so a stencil one
    move away also fits), so no stencil needs clipping; :meth:`scan` and
    :meth:`unscan` multiply and divide robot i's sigma (eq. 3) in place.
    :meth:`two_step_gains` gives the exact gains of every second move after each
    first move in one matrix product.
    """

    def __init__(self, problem: SupervisorProblem) -> None:
        lx, ly = problem.shape
        self.shape = (lx, ly)
        stencils = [stencil(float(r), float(e)) for r, e in zip(problem.radius, problem.eta)]
        self.pad = max([s.half for s in stencils], default=0) + 1
        pad = self.pad
        self.width = ly + 2 * pad
        self.padded_shape = (lx + 2 * pad, ly + 2 * pad)
        xs, ys = np.divmod(np.arange(lx * ly), ly)
        self.base = ((xs + pad) * self.width + ys + pad).astype(np.int64)
        self.offsets = [(s.dx * self.width + s.dy).astype(np.int64) for s in stencils]
        self.sigma = [np.array(s.sigma) for s in stencils]
        self.gain_weight = [1.0 - s.sigma for s in stencils]
        # extended window (half-width pad) and the kernels of one and two scans
        ax = np.arange(-pad, pad + 1)
        ex, ey = np.meshgrid(ax, ax, indexing="ij")
        self.ext_offsets = (ex * self.width + ey).ravel().astype(np.int64)
        self.ext_gain = []
        self.ext_second = []
        for s in stencils:
            full = np.ones((2 * pad + 1, 2 * pad + 1))
            full[s.dx + pad, s.dy + pad] = s.sigma
            self.ext_gain.append((1.0 - full).ravel())
            second = np.empty(((2 * pad + 1) ** 2, len(STEPS)))
            for k, (dx, dy) in enumerate(STEPS):
                moved = np.ones_like(full)
                moved[s.dx + pad + dx, s.dy + pad + dy] = s.sigma
                second[:, k] = (full * (1.0 - moved)).ravel()
            self.ext_second.append(second)
        z0 = np.zeros(self.padded_shape)
        z0[pad:pad + lx, pad:pad + ly] = problem.z
        self.z0 = z0.ravel()
        self.zp = self.z0.copy()

    def reset(self, paths: Sequence[Sequence[int]] | None = None) -> None:
        """Back to z, then scan from every cell of every path after ``p_0`` (flat ids)."""
        self.zp[:] = self.z0
        for i, cells in enumerate(paths or ()):
            for c in list(cells)[1:]:
                self.scan(i, int(c))

    def scan(self, robot: int, cell: int) -> None:
        """Robot ``robot`` scans from flat cell ``cell``."""
        self.zp[self.base[cell] + self.offsets[robot]] *= self.sigma[robot]

    def unscan(self, robot: int, cell: int) -> None:
        """Undo one :meth:`scan` (exact up to rounding)."""
        self.zp[self.base[cell] + self.offsets[robot]] /= self.sigma[robot]

    def gains(self, robot: int, cells: np.ndarray) -> np.ndarray:
        """Uncertainty one more scan of ``robot`` from each of ``cells`` would remove."""
        idx = self.base[cells][:, None] + self.offsets[robot][None, :]
        return self.zp[idx] @ self.gain_weight[robot]

    def gain(self, robot: int, cell: int) -> float:
        """Uncertainty one more scan from ``cell`` would remove."""
        return float(self.zp[self.base[cell] + self.offsets[robot]] @ self.gain_weight[robot])

    def two_step_gains(self, robot: int, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gains of one scan from each of ``cells`` and, after it, of a scan one step
        further in each direction of :data:`STEPS`: arrays ``(K,)`` and ``(K, 8)``."""
        w = self.zp[self.base[cells][:, None] + self.ext_offsets[None, :]]
        return w @ self.ext_gain[robot], w @ self.ext_second[robot]

    def total(self) -> float:
        """sum of the predicted uncertainty over the grid."""
        return float(self.zp.sum())

    def window(self, cell: int, reach: int) -> tuple[slice, slice]:
        """Slices of the padded 2-D grid that hold every stencil of a robot within
        ``reach`` moves of ``cell``."""
        x, y = divmod(int(cell), self.shape[1])
        r = reach + self.pad
        px, py = x + self.pad, y + self.pad
        return (slice(max(px - r, 0), min(px + r + 1, self.padded_shape[0])),
                slice(max(py - r, 0), min(py + r + 1, self.padded_shape[1])))

    def grid(self) -> np.ndarray:
        """``zp`` as the padded 2-D array (a view)."""
        return self.zp.reshape(self.padded_shape)


class FastObjective:
    """The evaluator's J for paths of flat cells, via :class:`ScanField` (no feasibility check).

    ``J = grade_weight * sum_i g(P_i) + w2 * (certainty_const - sum z_pred)``, which
    is the evaluator's formula in both the normalised and the verbatim form.
    """

    def __init__(self, problem: SupervisorProblem) -> None:
        self.problem = problem
        lx, ly = problem.shape
        self.field = ScanField(problem)
        self.rho = problem.priority.reshape(problem.n_robots, lx * ly)
        self.lam_pow = problem.lam ** np.arange(problem.horizon + 2)
        self.grade_weight = problem.w1 / grade_scale(problem)
        self.w2 = float(problem.w2)
        self.certainty_const = float(problem.z.sum()) if problem.normalise else float(lx * ly)

    def flat(self, paths: Sequence[np.ndarray]) -> list[np.ndarray]:
        """Paths of ``(l, 2)`` cells as arrays of flat ids."""
        ly = self.problem.shape[1]
        return [np.asarray(p, dtype=int).reshape(-1, 2) @ np.array([ly, 1]) for p in paths]

    def grade(self, robot: int, cells: np.ndarray) -> float:
        """g(P) of eq. 10 for flat cells ``cells`` (``p_0`` first)."""
        n = len(cells)
        return float(-self.problem.c1 * n
                     + self.problem.c2 * (self.lam_pow[:n] @ self.rho[robot][cells]))

    def value_flat(self, paths: Sequence[np.ndarray]) -> float:
        """J of paths given as flat-id arrays."""
        self.field.reset(paths)
        g = sum(self.grade(i, np.asarray(c, dtype=int)) for i, c in enumerate(paths))
        return self.grade_weight * g + self.w2 * (self.certainty_const - self.field.total())

    def __call__(self, paths: Sequence[np.ndarray]) -> float:
        """J of paths given as ``(l, 2)`` arrays."""
        return self.value_flat(self.flat(paths))
