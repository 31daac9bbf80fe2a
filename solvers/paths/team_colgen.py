"""Column generation with pricing on the dual-adjusted map, and its exact Lagrangian bound.

The LP relaxation of a group's master (:mod:`~saropt.formulations.path_master`, with the
shared cells of :class:`~saropt.solvers.paths.team.Team`) is solved over a growing pool
of columns in HiGHS (simplex, one thread, a fixed seed).  Its row duals are multipliers
``lam`` (log-sum rows), ``sig >= 0`` (union rows), ``pi >= 0`` (victim rows); for each
robot the labelling search of :mod:`~saropt.solvers.paths.pricing` finds, over *all*
its paths, the ones of largest reduced value, and with ``UB_i`` an upper bound on that
largest value (exact when the search completes),

    LR = sum_v pi_v + sum_i UB_i + sum_q h_q(lam_q, sig_q)

bounds the group's optimum (:mod:`~saropt.formulations.path_lagrange`), computed in
numpy: no LP tolerance enters it.  A round adds each robot's priced columns of reduced
value above its assignment dual and tangents where the LP's certainty exceeds
``1 - exp(L_q)``; it stops when nothing is added (the LP bound over every path), the bound
reaches the target, or the budget (LP rounds, labels) is spent.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from saropt.formulations.path_columns import RobotPaths, concat_columns
from saropt.formulations.path_lagrange import cell_terms
from saropt.solvers.base import SolverError
from saropt.solvers.paths.colgen import empty_master_lp
from saropt.solvers.paths.pricing import DualMap, best_paths, dual_map
from saropt.solvers.paths.team import Team, columns_from_cells
from saropt.solvers.paths.work import lp_iterations_within, lp_work

__all__ = ["ColumnPool", "DualBound", "GenerationOutcome", "column_generation", "price_all"]

_PRICE_TOL = 1e-9    # a column enters when its reduced value exceeds its robot's dual by more
_TANGENT_TOL = 1e-7  # a tangent is added where the LP's certainty exceeds the exact one by more
_NO_LIMIT = 2**31 - 1  # HiGHS's default simplex_iteration_limit


class ColumnPool:
    """Every robot's generated columns (no path twice) with their master coefficients."""

    def __init__(self, team: Team) -> None:
        self.team = team
        self.cols: list[RobotPaths | None] = [None] * team.size
        self.keys: list[set[bytes]] = [set() for _ in range(team.size)]

    def add(self, k: int, cols: RobotPaths) -> RobotPaths | None:
        """Add robot k's columns not yet in the pool; returns those added (None: none)."""
        fresh = []
        for c in range(len(cols)):
            key = cols.cells[c].tobytes()
            if key not in self.keys[k]:
                self.keys[k].add(key)
                fresh.append(c)
        if not fresh:
            return None
        new = cols.subset(np.array(fresh))
        self.cols[k] = new if self.cols[k] is None else concat_columns([self.cols[k], new])
        return new

    def __len__(self) -> int:
        return sum(len(c) for c in self.cols if c is not None)


class _LP:
    """The restricted LP in HiGHS, minimising minus the objective.  Variables: L (m), u (m),
    with ``elastic`` one slack per victim row (cost ``elastic`` per unit over 1), then the
    columns in the order added (from index ``first``); rows: assignment (k), victims (v),
    log-sum (m), union (m), tangents.  ``work`` is the simplex work of its solves so far
    (:func:`~saropt.solvers.paths.work.lp_work`); ``stopped`` whether a work limit stopped
    the last solve."""

    def __init__(self, team: Team, seed: int, threads: int, elastic: float | None = None) -> None:
        import highspy

        self.hs, self.team = highspy, team
        m, k, nv = team.n_cells, team.size, len(team.victims)
        self.k, self.nv, self.m = k, nv, m
        h = empty_master_lp(k, nv, team.l_lower, team.w2 * team.z, seed, threads,
                            presolve=False)
        self.h = h
        self.first = 2 * m
        if elastic is not None and nv:
            h.addCols(nv, np.full(nv, float(elastic)), np.zeros(nv), np.full(nv, highspy.kHighsInf),
                      nv, np.arange(nv, dtype=np.int32), (k + np.arange(nv)).astype(np.int32),
                      np.full(nv, -1.0))
            self.first += nv
        self.owner: list[tuple[int, int]] = []  # (robot, index in the pool) of each LP column
        self.work = 0
        self.stopped = False

    def add_columns(self, k: int, first: int, cols: RobotPaths) -> None:
        n = len(cols)
        cost, log_coef, det_coef, claims = self.team.coefficients(k, cols)
        assign = sp.csc_matrix((np.ones(n), (np.full(n, k), np.arange(n))), shape=(self.k, n))
        block = sp.csc_matrix(sp.vstack([assign, claims, -log_coef, -det_coef], format="csc"))
        block.sort_indices()
        self.h.addCols(n, -cost.astype(float), np.zeros(n), np.ones(n), int(block.nnz),
                       block.indptr[:-1].astype(np.int32), block.indices.astype(np.int32),
                       block.data.astype(float))
        self.owner.extend((k, first + c) for c in range(n))

    def add_tangents(self, cells: np.ndarray, points: np.ndarray) -> None:
        r = len(cells)
        if not r:
            return
        et = np.exp(points)
        idx = np.stack([cells, self.m + cells], axis=1).ravel().astype(np.int32)
        vals = np.stack([et, np.ones(r)], axis=1).ravel()
        self.h.addRows(r, np.full(r, -self.hs.kHighsInf), (1.0 - et * (1.0 - points)).astype(float),
                       int(2 * r), (2 * np.arange(r)).astype(np.int32), idx, vals)

    def solve(self, infeasible_ok: bool = False, max_work: int | None = None
              ) -> tuple[np.ndarray, np.ndarray] | None:
        """(primal values, max-form row duals); None when the LP is infeasible and
        ``infeasible_ok``, or when it used ``max_work`` work units unsolved (``stopped``);
        SolverError unless the LP is optimal otherwise."""
        nnz = self.h.getNumNz()
        limit = _NO_LIMIT if max_work is None else lp_iterations_within(max_work, nnz)
        if limit == 0:  # not one iteration fits in max_work
            self.stopped = True
            return None
        self.h.setOptionValue("simplex_iteration_limit", limit)
        self.h.run()
        self.work += lp_work(self.h.getInfo().simplex_iteration_count, nnz)
        status = self.h.getModelStatus()
        self.stopped = max_work is not None and status == self.hs.HighsModelStatus.kIterationLimit
        if self.stopped or (infeasible_ok and status == self.hs.HighsModelStatus.kInfeasible):
            return None
        if status != self.hs.HighsModelStatus.kOptimal:
            raise SolverError("restricted master LP: HiGHS status "
                              + self.h.modelStatusToString(self.h.getModelStatus()))
        sol = self.h.getSolution()
        return np.asarray(sol.col_value, dtype=float), -np.asarray(sol.row_dual, dtype=float)


@dataclass(frozen=True)
class DualBound:
    """A Lagrangian bound ``bound`` with its multipliers (``pi`` on every relevant victim
    of the rule) and per robot ``ub``, an upper bound on its largest reduced value."""

    bound: float
    lam: np.ndarray
    sig: np.ndarray
    pi: np.ndarray
    ub: np.ndarray


@dataclass
class GenerationOutcome:
    """The smallest bound found (``best``; None if no round ran), the LP weights of the
    pool's columns in the last LP (per robot), ``rounds``, ``labels`` (pricing work),
    ``converged`` (the LP is optimal over every path), the bound per round and the LPs'
    simplex work (``lp_work``)."""

    best: DualBound | None
    weights: list[np.ndarray]
    rounds: int
    labels: int
    converged: bool
    trace: list[float] = field(default_factory=list)
    lp_work: int = 0


def price_all(team: Team, lam: np.ndarray, sig: np.ndarray, pi_full: np.ndarray,
              thresholds: np.ndarray, keep_top: int | None, max_labels: int | None
              ) -> tuple[list[DualMap], list, int]:
    """Each robot's dual map and its priced paths at or above its threshold."""
    maps, priced, labels = [], [], 0
    for k, fr in enumerate(team.frames):
        dm = dual_map(fr, team.cells, lam, sig, pi_full)
        pr = best_paths(dm, threshold=float(thresholds[k]), keep_top=keep_top,
                        max_nodes=max_labels)
        maps.append(dm)
        priced.append(pr)
        labels += pr.nodes
    return maps, priced, labels


def _stalled(trace: list[float], stall: float) -> bool:
    """Whether the last two rounds lowered the best bound by at most ``stall`` (relative)."""
    if len(trace) < 3 or stall <= 0:
        return False
    return min(trace[:-2]) - min(trace) <= stall * max(abs(trace[-1]), 1e-9)


def _duals(team: Team, y: np.ndarray):
    k, nv, m = team.size, len(team.victims), team.n_cells
    mu = y[:k]
    pi_rows = np.maximum(y[k:k + nv], 0.0)
    lam = y[k + nv:k + nv + m]
    sig = np.maximum(y[k + nv + m:k + nv + 2 * m], 0.0)
    pi_full = np.zeros(team.rule.n)
    pi_full[team.victims] = pi_rows
    return mu, pi_rows, lam, sig, pi_full


def column_generation(team: Team, pool: ColumnPool, incumbent_l: np.ndarray, target: float,
                      max_rounds: int, per_round: int, max_labels: int | None,
                      seed: int = 0, threads: int = 1, on_round=None,
                      stall: float = 0.0) -> GenerationOutcome:
    """Column generation from the pool's columns (which must hold a feasible choice, whose
    log-sums ``incumbent_l`` give the first tangents); see the module docstring.  It also
    stops when two rounds in a row lowered the bound by less than ``stall`` (relative)."""
    lp = _LP(team, seed, threads)
    m = team.n_cells
    cells = np.concatenate([np.arange(m)] * 4)
    lp.add_tangents(cells, np.concatenate([np.zeros(m), team.l_lower, 0.5 * team.l_lower,
                                           incumbent_l]))
    for k, c in enumerate(pool.cols):
        lp.add_columns(k, 0, c)
    best: DualBound | None = None
    trace: list[float] = []
    labels, rounds, converged = 0, 0, False
    x = np.zeros(0)
    while rounds < max_rounds:
        x, y = lp.solve()
        rounds += 1
        mu, pi_rows, lam, sig, pi_full = _duals(team, y)
        maps, priced, used = price_all(team, lam, sig, pi_full, mu + _PRICE_TOL, per_round,
                                       max_labels)
        labels += used
        ub = np.array([p.upper_bound for p in priced])
        lr = float(pi_rows.sum() + ub.sum() + cell_terms(team, lam, sig).sum())
        trace.append(lr)
        if best is None or lr < best.bound:
            best = DualBound(lr, lam.copy(), sig.copy(), pi_full, ub)
        if on_round is not None:
            on_round(rounds, best.bound)
        if best.bound <= target or _stalled(trace, stall):
            break
        added = 0
        for k, pr in enumerate(priced):
            if not len(pr):
                continue
            first = len(pool.cols[k])
            new = pool.add(k, columns_from_cells(team.frames[k], pr.cells, pr.length))
            if new is not None:
                lp.add_columns(k, first, new)
                added += len(new)
        ell, u = x[:m], x[m:2 * m]
        over = np.flatnonzero(u + np.expm1(ell) > _TANGENT_TOL)
        lp.add_tangents(over, ell[over])
        if not added and not over.size:
            converged = all(p.complete for p in priced)
            break
    weights = [np.zeros(len(c)) for c in pool.cols]
    for (k, c), w in zip(lp.owner, x[lp.first:]):
        weights[k][c] = w
    return GenerationOutcome(best, weights, rounds, labels, converged, trace, lp.work)
