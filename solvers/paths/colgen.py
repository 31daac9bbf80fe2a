"""Column generation on the master program's LP relaxation: Lagrangian bounds for large groups.

The LP relaxation of the master program (:mod:`~saropt.formulations.path_master`)
over a few columns per robot is solved in HiGHS (simplex, one thread, a fixed
seed); its row duals are multipliers for the Lagrangian bound over *all* the
columns (:func:`~saropt.formulations.path_lagrange.lagrangian_bound`), which is
computed exactly in numpy, so no LP tolerance enters the bound.  Each round
adds, per robot, the ``per_round`` columns of largest positive reduced value
(pricing over every column) and a tangent at the LP's ``L_q`` on every shared
cell where its certainty exceeds ``1 - exp(L_q)``, and solves again, until
nothing is added (the LP is optimal over every column: the bound is the LP
relaxation's), the bound reaches ``target``, or ``max_rounds`` LPs are solved.

The smallest bound of all rounds is returned with its reduced values (for
reduced-cost fixing) and the columns generated (a restricted master for the
incumbent).  Budgets are counted (rounds); the opt-in wall clock (``clock``) is
checked before each LP.  A HiGHS rejection or failure is a
:class:`~saropt.solvers.paths.failures.HighsFailure`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from saropt.formulations.path_lagrange import LagrangianBound, lagrangian_bound
from saropt.formulations.path_master import MasterModel
from saropt.solvers.highs_engine import new_highs
from saropt.solvers.interrupt import run_highs
from saropt.solvers.paths.failures import HighsFailure
from saropt.solvers.paths.work import Clock

__all__ = ["ColgenOutcome", "column_generation"]

_PRICE_TOL = 1e-9    # a column enters when its reduced value exceeds its robot's dual by more
_TANGENT_TOL = 1e-7  # a tangent is added where the LP's certainty exceeds the exact one by more


@dataclass
class ColgenOutcome:
    """The smallest Lagrangian bound found (``best``, with its reduced values), the
    flat ids of the columns generated (sorted) with their ``weights`` in the last LP,
    the ``rounds`` (LPs solved), whether the LP was optimal over every column
    (``converged``), and per round the bound (``trace``)."""

    best: LagrangianBound
    columns: np.ndarray
    weights: np.ndarray
    rounds: int
    converged: bool
    trace: list[float] = field(default_factory=list)


def empty_master_lp(k: int, nv: int, l_lower: np.ndarray, w2z: np.ndarray, seed: int,
                    threads: int, presolve: bool = True):
    """A HiGHS simplex instance holding the restricted master LP without path columns: one
    convexity row per robot (``k``), one claim row per victim (``nv``), and per cell ``q`` the
    union variable ``u_q`` (cost ``-w2 z_q``) and ``L_q`` (bounded below by ``l_lower``) with
    the rows that tie them to the columns (``L_q - sum log F x = 0``, ``u_q - union = 0``).
    A rejection is :class:`HighsFailure`."""
    import highspy

    h = new_highs(verbose=False)
    h.setOptionValue("threads", int(threads))
    h.setOptionValue("random_seed", int(seed))
    h.setOptionValue("solver", "simplex")
    if not presolve:
        h.setOptionValue("presolve", "off")  # keeps the basis between solves
    m = len(w2z)
    inf = highspy.kHighsInf
    eye = sp.identity(m, format="csr")
    zero = sp.csr_matrix((m, m))
    a = sp.csc_matrix(sp.vstack([sp.csr_matrix((k + nv, 2 * m)), sp.hstack([eye, zero]),
                                 sp.hstack([zero, eye])], format="csr"))
    lo = np.concatenate([np.ones(k), np.full(nv, -inf), np.zeros(m), np.full(m, -inf)])
    up = np.concatenate([np.ones(k), np.ones(nv), np.zeros(m), np.zeros(m)])
    cl = np.concatenate([l_lower, np.zeros(m)])
    cu = np.concatenate([np.zeros(m), np.ones(m)])
    cost = np.concatenate([np.zeros(m), -w2z])
    status = h.passModel(2 * m, len(lo), int(a.nnz), 1, 1, 0.0, cost, cl, cu,
                         lo, up, a.indptr.astype(np.int32), a.indices.astype(np.int32),
                         a.data.astype(float), np.zeros(2 * m, dtype=np.int32))
    if status == highspy.HighsStatus.kError:
        raise HighsFailure("HiGHS rejected the restricted master LP")
    return h


class _RestrictedLP:
    """The LP relaxation over a growing set of columns, in HiGHS (minimising minus
    the objective).  Variables: L (m), u (m), then the columns in the order added;
    rows: assignment (k), victims (v), log-sum (m), union (m), tangents."""

    def __init__(self, model: MasterModel, seed: int, threads: int) -> None:
        import highspy

        self.hs, self.model = highspy, model
        m, k, nv = model.n_cells, len(model.robots), model.claim_rows.shape[0]
        self.k, self.nv, self.m = k, nv, m
        h = empty_master_lp(k, nv, model.l_lower, model.w2 * model.z, seed, threads)
        self.h = h
        self.cols = np.zeros(0, dtype=int)
        self._log = model.log_coef.tocsc()
        self._det = model.det_coef.tocsc()
        self._claims = model.claim_rows.tocsc()

    def add_columns(self, flat: np.ndarray) -> None:
        flat = np.asarray(flat, dtype=int)
        if not flat.size:
            return
        md, k = self.model, self.k
        n = len(flat)
        assign = sp.csc_matrix((np.ones(n), (md.col_robot[flat], np.arange(n))), shape=(k, n))
        block = sp.csc_matrix(sp.vstack([assign, self._claims[:, flat], -self._log[:, flat],
                                         -self._det[:, flat]], format="csc"))
        block.sort_indices()
        self.h.addCols(n, -md.cost[flat].astype(float), np.zeros(n), np.ones(n), int(block.nnz),
                       block.indptr[:-1].astype(np.int32), block.indices.astype(np.int32),
                       block.data.astype(float))
        self.cols = np.concatenate([self.cols, flat])

    def add_tangents(self, cells: np.ndarray, points: np.ndarray) -> None:
        r = len(cells)
        if not r:
            return
        et = np.exp(points)
        idx = np.stack([cells, self.m + cells], axis=1).ravel().astype(np.int32)
        vals = np.stack([et, np.ones(r)], axis=1).ravel()
        self.h.addRows(r, np.full(r, -self.hs.kHighsInf), (1.0 - et * (1.0 - points)).astype(float),
                       int(2 * r), (2 * np.arange(r)).astype(np.int32), idx, vals)

    def solve(self) -> tuple[np.ndarray, np.ndarray]:
        """(primal values, max-form row duals); HighsFailure unless the LP is optimal."""
        run_highs(self.h)
        if self.h.getModelStatus() != self.hs.HighsModelStatus.kOptimal:
            raise HighsFailure("restricted master LP: HiGHS status "
                              + self.h.modelStatusToString(self.h.getModelStatus()))
        sol = self.h.getSolution()
        return np.asarray(sol.col_value, dtype=float), -np.asarray(sol.row_dual, dtype=float)


def _initial_columns(model: MasterModel, start: np.ndarray, per_robot: int) -> np.ndarray:
    """The start choice and each robot's ``per_robot`` columns of largest cost."""
    picks = [np.asarray(start, dtype=int)]
    for k in range(len(model.robots)):
        own = np.flatnonzero(model.col_robot == k)
        picks.append(own[np.argsort(-model.cost[own], kind="stable")[:per_robot]])
    return np.unique(np.concatenate(picks))


def _priced(model: MasterModel, lb: LagrangianBound, mu: np.ndarray, have: np.ndarray,
            per_round: int) -> np.ndarray:
    """Per robot the ``per_round`` columns not yet in the LP of largest positive reduced value."""
    gain = lb.reduced - mu[model.col_robot]
    gain[have] = -np.inf
    out = []
    for k in range(len(model.robots)):
        own = np.flatnonzero((model.col_robot == k) & (gain > _PRICE_TOL))
        if own.size:
            out.append(own[np.argsort(-gain[own], kind="stable")[:per_round]])
    return np.concatenate(out) if out else np.zeros(0, dtype=int)


def column_generation(model: MasterModel, start: np.ndarray, target: float,
                      max_rounds: int = 30, per_round: int = 50, initial: int = 50,
                      seed: int = 0, threads: int = 1, clock: Clock | None = None,
                      on_round=None) -> ColgenOutcome:
    """Lagrangian bounds of ``model`` by column generation (see the module docstring).

    ``start``: flat column ids of a feasible choice (in the first LP, and the first
    tangents at its ``L_q``); ``target``: stop once the bound is at most this.
    """
    lp = _RestrictedLP(model, seed, threads)
    m, k, nv = model.n_cells, len(model.robots), model.claim_rows.shape[0]
    start_l = model.log_sums(np.asarray(start, dtype=int))
    cells = np.concatenate([np.arange(m)] * 4)
    points = np.concatenate([np.zeros(m), model.l_lower, 0.5 * model.l_lower, start_l])
    lp.add_tangents(cells, points)
    have = np.zeros(model.n_columns, dtype=bool)
    new = _initial_columns(model, start, initial)
    best: LagrangianBound | None = None
    trace: list[float] = []
    converged = False
    rounds = 0
    while rounds < max_rounds:
        if clock is not None and clock.out_of_time():
            break
        lp.add_columns(new)
        have[new] = True
        x, y = lp.solve()
        rounds += 1
        mu = y[:k]
        pi = np.maximum(y[k:k + nv], 0.0)
        lam = y[k + nv:k + nv + m]
        sig = np.maximum(y[k + nv + m:k + nv + 2 * m], 0.0)
        lb = lagrangian_bound(model, lam, sig, pi)
        if best is None or lb.bound < best.bound:
            best = lb
        trace.append(lb.bound)
        if on_round is not None:
            on_round(rounds, best.bound)
        if best.bound <= target:
            break
        new = _priced(model, lb, mu, np.flatnonzero(have), per_round)
        ell, u = x[:m], x[m:2 * m]
        over = np.flatnonzero(u + np.expm1(ell) > _TANGENT_TOL)
        lp.add_tangents(over, ell[over])
        if not new.size and not over.size:
            converged = True
            break
    weights = np.zeros(model.n_columns)
    if best is None:  # no round ran: the bound at zero multipliers
        best = lagrangian_bound(model, np.zeros(m), np.zeros(m), np.zeros(nv))
    else:
        weights[lp.cols] = x[2 * m:]
    gen = np.flatnonzero(have)
    return ColgenOutcome(best, gen, weights[gen], rounds, converged, trace)
