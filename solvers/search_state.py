"""The incremental state of a path search on the exact objective J.

One path per robot as flat cell ids (``x * Ly + y``, ``p_0`` first), the padded
field of all robots' predicted uncertainty
(:class:`~saropt.formulations.repair.ScanField`) and J of the current paths,
kept exact by every change: appending or dropping a cell updates the field and J
in O(stencil) numpy work.  Every change keeps the paths feasible: 8-neighbour
moves off obstacles, simple, at most H moves, victim exclusivity (hard: a cell
"blocked" for the robot being changed; chance: the meeting bounds ``m`` of the
other robots that already exceed epsilon "own" their victims).

:class:`SearchState` is shared by :mod:`saropt.solvers.growth` (how a path is
extended), :mod:`saropt.solvers.neighbourhoods` (the descent's moves) and
:mod:`saropt.solvers.ils` (starts, kicks and the iteration).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from saropt.formulations.evaluator import grade_scale
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import STEPS, ScanField, victim_distributions

__all__ = ["MoveGrid", "RobotSnapshot", "SearchState"]

RobotSnapshot = tuple[list[int], np.ndarray, np.ndarray | None]


class MoveGrid:
    """The grid a path search moves on: flat cell ids ``x * Ly + y`` and the moves between them.

    ``X``, ``Y``: coordinates of every flat id; ``nbr8[c, k]``: the free cell one
    move ``STEPS[k]`` from ``c``, or -1; ``nbr[c]``: the free neighbours of ``c``;
    ``starts``: the robots' start cells.
    """

    def __init__(self, problem: SupervisorProblem) -> None:
        lx, ly = problem.shape
        self.ly = ly
        ncell = lx * ly
        self.X, self.Y = np.divmod(np.arange(ncell), ly)
        free = ~problem.obstacles.ravel()
        self.nbr8 = np.full((ncell, len(STEPS)), -1, dtype=np.int64)
        for k, (dx, dy) in enumerate(STEPS):
            x, y = self.X + dx, self.Y + dy
            ok = (x >= 0) & (x < lx) & (y >= 0) & (y < ly)
            q = np.where(ok, x * ly + y, 0)
            self.nbr8[:, k] = np.where(ok & free[q], q, -1)
        self.nbr: list[np.ndarray] = [row[row >= 0] for row in self.nbr8]
        self.starts = [int(s[0]) * ly + int(s[1]) for s in problem.starts]

    def flat(self, paths: Sequence[np.ndarray]) -> list[list[int]]:
        """``(l, 2)`` arrays as lists of flat cell ids."""
        return [[int(c[0]) * self.ly + int(c[1]) for c in np.asarray(p).reshape(-1, 2)]
                for p in paths]

    def arrays(self, paths: Sequence[Sequence[int]]) -> list[np.ndarray]:
        """Paths of flat ids as ``(l, 2)`` arrays."""
        return [np.stack(np.divmod(np.asarray(c, dtype=int), self.ly), axis=1) for c in paths]

    def stay(self) -> list[list[int]]:
        """The stay paths ``[p_0]``."""
        return [[s] for s in self.starts]

    def adjacent(self, a: int, b: int) -> bool:
        """Whether flat cells ``a`` and ``b`` are 8-neighbours."""
        return max(abs(self.X[a] - self.X[b]), abs(self.Y[a] - self.Y[b])) == 1


class SearchState:
    """Paths, scan field and exact J of one problem, with the primitive changes.

    ``grid`` is the :class:`MoveGrid`; ``windows`` the slices of the padded field a
    robot's scans can touch.  Objective terms: ``gw`` (grade weight ``w1 / G``),
    ``w2``, ``lamp`` (powers of lambda), ``rho`` (priority per robot),
    ``step_gain[i][t, c]`` (the grade a cell adds at step t, before ``gw``).
    ``value`` is J of ``paths``; ``evaluations`` counts candidate cells scored.
    ``stop`` is the wall-clock predicate (never true without a time limit).
    """

    def __init__(self, problem: SupervisorProblem, rng: np.random.Generator,
                 stop: Callable[[], bool] | None = None) -> None:
        p = problem
        self.problem = p
        self.rng = rng
        self.stop: Callable[[], bool] = stop if stop is not None else (lambda: False)
        self.n = p.n_robots
        self.h = int(p.horizon)
        self.grid = MoveGrid(p)
        self.field = ScanField(p)
        self.windows = [self.field.window(c, self.h) for c in self.grid.starts]
        self._init_objective()
        self._init_victims()
        ncell = p.shape[0] * p.shape[1]
        self.paths: list[list[int]] = self.grid.stay()
        self.onpath = np.zeros((self.n, ncell), dtype=bool)
        self.m = np.zeros((self.n, p.n_victims))
        self.block = np.zeros(ncell, dtype=bool)
        self.vblock = np.zeros(ncell, dtype=bool)
        self.owned: np.ndarray | None = None
        self.value = 0.0
        self.evaluations = 0
        self.load(self.grid.stay())

    def _init_objective(self) -> None:
        p = self.problem
        ncell = p.shape[0] * p.shape[1]
        self.gw = p.w1 / grade_scale(p)
        self.w2 = float(p.w2)
        self.c1, self.c2 = float(p.c1), float(p.c2)
        self.const = float(p.z.sum()) if p.normalise else float(ncell)
        self.lamp = p.lam ** np.arange(self.h + 2)
        self.rho = np.array(p.priority.reshape(self.n, ncell))
        self.step_gain = [self.c2 * self.lamp[:, None] * self.rho[i][None, :] - self.c1
                          for i in range(self.n)]

    def _init_victims(self) -> None:
        p = self.problem
        ncell = p.shape[0] * p.shape[1]
        self.is_victim = np.zeros(ncell, dtype=bool)
        pi = victim_distributions(p)
        if pi is None:
            self.pi = None
            if p.n_victims:
                self.is_victim[p.victim_pos[:, 0] * self.grid.ly + p.victim_pos[:, 1]] = True
        else:
            self.pi = pi.reshape(p.n_victims, self.h + 1, ncell)
            self.pi_t = np.ascontiguousarray(self.pi.transpose(1, 2, 0))  # (t, cell, v)
        self.eps = float(p.chance_epsilon) if p.chance_epsilon is not None else 0.0
        self.hard = p.n_victims > 0 and self.pi is None

    # ------------------------------------------------------------------ whole state
    def snapshot(self) -> list[list[int]]:
        """A copy of the current paths."""
        return [list(c) for c in self.paths]

    def load(self, paths: Sequence[Sequence[int]]) -> None:
        """Set the state to ``paths`` (flat ids, assumed feasible) and recompute J exactly."""
        self.paths = [list(c) for c in paths]
        self.onpath[:] = False
        for i, c in enumerate(self.paths):
            self.onpath[i, c] = True
            if self.pi is not None:
                self.m[i] = self.meeting(c)
        self.recompute()

    def recompute(self) -> float:
        """Rebuild the field from the paths and J from scratch (drops rounding drift)."""
        self.field.reset(self.paths)
        g = sum(self.grade(i, c) for i, c in enumerate(self.paths))
        self.value = self.gw * g + self.w2 * (self.const - self.field.total())
        return self.value

    def grade(self, i: int, cells: Sequence[int]) -> float:
        """g(P) of eq. 10 for flat cells (``p_0`` first)."""
        return -self.c1 * len(cells) + self.c2 * float(self.lamp[:len(cells)] @ self.rho[i][cells])

    def tol(self) -> float:
        """The smallest change of J that counts as an improvement."""
        return 1e-10 * (1.0 + abs(self.value))

    # ------------------------------------------------------------------ victims
    def meeting(self, cells: Sequence[int]) -> np.ndarray:
        """The meeting bounds ``m_v`` of a path (chance version)."""
        if len(cells) < 2:
            return np.zeros(self.problem.n_victims)
        j = np.arange(1, len(cells))
        return self.pi[:, j, np.asarray(cells[1:])].sum(axis=1)

    def focus(self, i: int) -> None:
        """Prepare moves of robot i: block its own cells and the victims other robots hold."""
        self.vblock[:] = False
        if self.hard:
            others = np.zeros_like(self.vblock)
            for k, c in enumerate(self.paths):
                if k != i:
                    others[c[1:]] = True
            self.vblock[:] = others & self.is_victim
        np.logical_or(self.onpath[i], self.vblock, out=self.block)
        self.owned = None
        if self.pi is not None and self.n > 1:
            over = self.m > self.eps
            over[i] = False
            owned = np.flatnonzero(over.any(axis=0))
            self.owned = owned if owned.size else None

    def chance_ok(self, i: int, t: int, cand: np.ndarray) -> np.ndarray:
        """Which cells of ``cand`` robot i may take at step t (chance version)."""
        add = self.pi_t[t][np.ix_(cand, self.owned)]
        return (self.m[i, self.owned][None, :] + add <= self.eps).all(axis=1)

    def path_chance_ok(self, i: int, cells: Sequence[int]) -> bool:
        """Whether robot i may take the whole path ``cells`` (chance version)."""
        if self.owned is None:
            return True
        return bool((self.meeting(cells)[self.owned] <= self.eps).all())

    def set_meeting(self, i: int) -> None:
        """Recompute robot i's meeting bounds from its path (chance version only)."""
        if self.pi is not None:
            self.m[i] = self.meeting(self.paths[i])

    # ------------------------------------------------------------------ cells
    def set_cell(self, i: int, c: int, on: bool) -> None:
        """Mark cell c as on (or off) robot i's path."""
        self.onpath[i, c] = on
        self.block[c] = on or self.vblock[c]

    def append(self, i: int, c: int) -> None:
        """Robot i moves on to cell c (J is not updated: the caller adds the gain)."""
        t = len(self.paths[i])
        self.field.scan(i, c)
        self.paths[i].append(c)
        self.set_cell(i, c, True)
        if self.pi is not None:
            self.m[i] += self.pi[:, t, c]

    def pop(self, i: int) -> float:
        """Drop the last cell of robot i; the change of J."""
        c = self.paths[i].pop()
        t = len(self.paths[i])
        self.field.unscan(i, c)
        self.set_cell(i, c, False)
        if self.pi is not None:
            self.m[i] -= self.pi[:, t, c]
        return -(self.w2 * self.field.gain(i, c) + self.gw * self.step_gain[i][t, c])

    def candidates(self, i: int, last: int, t: int) -> np.ndarray:
        """The cells robot i may move to from ``last`` as its step t."""
        cand = self.grid.nbr[last]
        cand = cand[~self.block[cand]]
        if self.owned is not None and cand.size:
            cand = cand[self.chance_ok(i, t, cand)]
        return cand

    def marginal(self, i: int, cand: np.ndarray, t: int) -> np.ndarray:
        """The change of J if robot i appended each cell of ``cand`` as its step t."""
        self.evaluations += cand.size
        return self.w2 * self.field.gains(i, cand) + self.gw * self.step_gain[i][t, cand]

    def shift_grade(self, i: int, cells: Sequence[int], t0: int, shift: int) -> float:
        """Grade change (times the weight) when ``cells``, now at steps t0.., move by ``shift``."""
        if not cells:
            return 0.0
        r = self.rho[i][np.asarray(cells)]
        t = np.arange(t0, t0 + len(cells))
        return self.gw * self.c2 * float(r @ (self.lamp[t + shift] - self.lamp[t]))

    # ------------------------------------------------------------------ undo
    def save_robot(self, i: int) -> RobotSnapshot:
        """What :meth:`restore_robot` needs to undo any change of robot i's path."""
        saved = self.field.grid()[self.windows[i]].copy()
        return list(self.paths[i]), saved, (self.m[i].copy() if self.pi is not None else None)

    def restore_robot(self, i: int, snap: RobotSnapshot) -> None:
        """Put robot i's path, its scans and its meeting bounds back as saved."""
        old, saved, m_old = snap
        for c in self.paths[i]:
            self.set_cell(i, c, False)
        for c in old:
            self.set_cell(i, c, True)
        self.paths[i] = list(old)
        self.field.grid()[self.windows[i]] = saved
        if m_old is not None:
            self.m[i] = m_old
