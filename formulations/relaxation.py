"""The convex relaxation of the time-expanded program, with exact exponentials.

Built on :class:`~saropt.formulations.time_expanded.TimeExpandedModel` (its binaries
y, rows, grade coefficients, visit and sensing matrices).  The binaries are
relaxed to ``0 <= y <= 1`` and the program, maximised, is::

    J_relax(y) = objective_const + objective_linear @ y
                 + w2 * sum_q z_q (1 - t_q),     t_q >= exp(L_q),
    L = sensing_visit @ n,   n = visit_matrix @ y   (visit indicators)

a concave maximisation over a polytope (``exp`` of an affine function is convex),
which the solver backends hand to a library as an exponential-cone program or a
smooth convex NLP built from these matrices.  At a 0/1 point ``J_relax`` is the
model's J, i.e. the evaluator's J in the form in use (normalised or verbatim) up to the model's
``truncation_error``; so the relaxation's optimum plus ``truncation_error``
bounds the true optimum from above (:meth:`ConvexRelaxation.bound`).

Optional strengthenings, valid at every integer point (the first two on by default):

- ``flow``: arc-flow variables ``f >= 0`` on the moves of the time-expanded graph
  (``model.arc_pairs()``) with ``x[i, j, p] = sum_in f`` and ``sum_out f <= x[i, j-1, p']``
  replace the "predecessor" rows -- a fractional path can no longer feed two
  successors from one unit of mass;
- ``secant``: ``t_q >= 1 - sum_{i,p} (1 - sigma_i(q | p)) n[i, p]`` (for 0/1 visits
  ``prod sigma >= 1 - sum (1 - sigma)``, Weierstrass' product inequality), which
  cuts off fractional points where ``exp(L)`` is far below the chord;
- ``chain`` (needs both): the secant plus ``sum_arcs (1 - sigma(q | tail)) (1 - sigma(q | head)) f``
  (Hunter-Worsley's bound over the forest of path edges), coefficients below
  ``chain_cutoff`` dropped (which only weakens it).

The variables are lifted so that the nonlinear part is separable (a diagonal
Hessian for IPOPT): ``[y | f | n | L | t]`` with the linear rows ``n = S y`` and
``L = sensing_visit @ n``; ``t`` exists only with the secant (otherwise exp(L)
stands in the objective).  ``n_lin`` counts ``y`` and ``f``; :meth:`ConvexRelaxation.lifted_start`
gives the lifted vector of a point ``[y | f]``.

The relaxation is weak because exp is convex: splitting a robot's unit of mass
over several directions scores more certainty than any one path does.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from saropt.errors import InputError
from saropt.formulations.time_expanded import TimeExpandedModel

__all__ = ["ConvexRelaxation"]


class ConvexRelaxation:
    """The relaxation of one :class:`TimeExpandedModel` (see the module docstring)."""

    def __init__(self, model: TimeExpandedModel, flow: bool = True, secant: bool = True,
                 chain: bool = False, chain_cutoff: float = 1e-2) -> None:
        if chain and not (flow and secant):
            raise InputError("chain cuts need flow=True and secant=True")
        self.model = m = model
        self.flow, self.secant, self.chain = bool(flow), bool(secant), bool(chain)
        self.n_y = m.n_vars
        if self.flow:
            self.arc_tail, self.arc_head = m.arc_pairs()
        else:
            self.arc_tail = self.arc_head = np.zeros(0, dtype=int)
        self.n_f = int(self.arc_tail.size)
        self.n_lin = self.n_y + self.n_f
        self.n_n, self.n_q = m.n_visit, m.n_sensed
        self.z = np.asarray(m.z_sensed, dtype=float)
        self.w2 = float(m.certainty_weight)
        self.linear = np.concatenate([m.objective_linear, np.zeros(self.n_f)])
        self.const = float(m.objective_const)
        self.visit = sp.hstack([m.visit_matrix, sp.csr_matrix((self.n_n, self.n_f))]).tocsr()
        self.sensing = m.sensing_visit.tocsr()                     # L = sensing @ n
        one_minus = m.sensing_visit.copy()
        one_minus.data = -np.expm1(one_minus.data)
        self.secant_visit = one_minus.tocsr()                      # t >= 1 - this @ n + chain @ f
        self.chain_f = sp.csr_matrix((self.n_q, self.n_f))
        if self.chain:
            w = one_minus.tocsc()
            c = w[:, m.x_visit[self.arc_tail]].multiply(w[:, m.x_visit[self.arc_head]]).tocsr()
            c.data[c.data < chain_cutoff] = 0.0
            c.eliminate_zeros()
            self.chain_f = c
        self._build_rows()

    def _build_rows(self) -> None:
        m = self.model
        keep = np.ones(m.n_rows, dtype=bool)
        if self.flow and "predecessor" in m.row_groups:
            keep[m.row_groups["predecessor"]] = False
        blocks = [sp.hstack([m.A[keep], sp.csr_matrix((int(keep.sum()), self.n_f))])]
        lower, upper = [m.row_lower[keep]], [m.row_upper[keep]]
        if self.flow:
            arcs = np.arange(self.n_f)
            heads = np.flatnonzero(m.x_step >= 2)
            h_row = np.full(m.n_x, -1, dtype=np.int64)
            h_row[heads] = np.arange(heads.size)
            blocks.append(sp.csr_matrix(
                (np.r_[np.ones(heads.size), -np.ones(self.n_f)],
                 (np.r_[np.arange(heads.size), h_row[self.arc_head]],
                  np.r_[heads, self.n_y + arcs])), shape=(heads.size, self.n_lin)))
            lower.append(np.zeros(heads.size))
            upper.append(np.zeros(heads.size))
            tails = np.flatnonzero(m.x_step < m.horizon)
            t_row = np.full(m.n_x, -1, dtype=np.int64)
            t_row[tails] = np.arange(tails.size)
            blocks.append(sp.csr_matrix(
                (np.r_[-np.ones(tails.size), np.ones(self.n_f)],
                 (np.r_[np.arange(tails.size), t_row[self.arc_tail]],
                  np.r_[tails, self.n_y + arcs])), shape=(tails.size, self.n_lin)))
            lower.append(np.full(tails.size, -np.inf))
            upper.append(np.zeros(tails.size))
        self.A = sp.vstack(blocks).tocsr()                         # rows over [y | f]
        self.row_lower = np.concatenate(lower)
        self.row_upper = np.concatenate(upper)

    # ------------------------------------------------------------------ values
    def columns(self, y: np.ndarray) -> np.ndarray:
        """``[y | f]`` of a (binary) y, with ``f = y_tail * y_head``."""
        y = np.asarray(y, dtype=float)
        return np.concatenate([y, y[self.arc_tail] * y[self.arc_head]])

    def uncertainty_factor(self, lin: np.ndarray) -> np.ndarray:
        """t_q at ``[y | f]``: ``exp(L_q)``, or its max with the secant (chain) bound."""
        lin = np.asarray(lin, dtype=float)[: self.n_lin]
        n = self.visit @ lin
        t = np.exp(self.sensing @ n)
        if self.secant:
            cut = 1.0 - self.secant_visit @ n + self.chain_f @ lin[self.n_y:]
            t = np.maximum(t, cut)
        return t

    def objective(self, lin: np.ndarray) -> float:
        """J_relax at ``[y | f]`` (t at its least feasible value)."""
        lin = np.asarray(lin, dtype=float)[: self.n_lin]
        t = self.uncertainty_factor(lin)
        return float(self.const + self.linear @ lin + self.w2 * np.sum(self.z * (1.0 - t)))

    def y_of(self, cols: np.ndarray) -> np.ndarray:
        """The y part of a column vector."""
        return np.asarray(cols, dtype=float)[: self.n_y]

    def violation(self, lin: np.ndarray) -> float:
        """Largest violation of the linear rows and the bounds of ``[y | f]``."""
        lin = np.asarray(lin, dtype=float)[: self.n_lin]
        ay = self.A @ lin
        row = np.maximum(np.maximum(self.row_lower - ay, ay - self.row_upper), 0.0)
        col = np.maximum(np.maximum(-lin, lin - 1.0), 0.0)
        return float(max(row.max(initial=0.0), col.max(initial=0.0)))

    def bound(self, relaxation_value: float, solver_tol: float = 1e-6) -> float:
        """A valid upper bound on the true optimum of J from the relaxation's optimum."""
        return float(relaxation_value + self.model.truncation_error
                     + solver_tol * (1.0 + abs(relaxation_value)))

    # ------------------------------------------------------------------ lifted form
    def lifted_start(self, lin: np.ndarray) -> np.ndarray:
        """The lifted column vector ``[y | f | n | L | t]`` of ``[y | f]`` (see the module docstring)."""
        lin = np.asarray(lin, dtype=float)[: self.n_lin]
        n = self.visit @ lin
        L = np.clip(self.sensing @ n, self.model.L_lower, 0.0)
        parts = [lin, n, L]
        if self.secant:
            parts.append(self.uncertainty_factor(lin))
        return np.concatenate(parts)

    def size(self) -> dict[str, int]:
        """Columns and rows (for reports)."""
        return {"y": self.n_y, "arcs": self.n_f, "visits": self.n_n, "sensed": self.n_q,
                "rows": int(self.A.shape[0]), "nnz_A": int(self.A.nnz),
                "nnz_sensing": int(self.sensing.nnz), "nnz_chain": int(self.chain_f.nnz)}
