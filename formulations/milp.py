"""The supervisory MILP: the time-expanded model with tangent cuts of exp (solver-independent).

Columns ``[y | n | L | t | f | e]``: the model's binaries y (:mod:`time_expanded`),
visit indicators ``n = S y`` in [0, 1] (the model's "simple" rows become these
bounds), ``L_q = sum n log sigma`` in ``[L_lower_q, 0]``, ``t_q`` in [0, 1] standing
for ``exp(L_q)``, and with ``flow=True`` (default) arc flows ``f`` on the model's
``arc_pairs()`` (replacing its "predecessor" rows: in-flow ``x = sum f``, out-flow
``sum f <= x``) and, for the chain cuts, undirected edge uses ``e = sum f`` per pair
of neighbouring visit indicators.  Rows: the model's rows (without "simple", and
without "predecessor" under ``flow``), ``n - S y = 0``, ``L - sensing_visit n = 0``,
the flow rows, the certainty cuts below, and the tangent cuts
``t_q - e^a L_q >= e^a (1 - a)`` for each tangent point a of cell q.

Objective, *minimised* by the solvers: ``cost @ col + offset = -J_model``, with
``J_model = objective_const + objective_linear @ y + w2 * sum_q z_q (1 - t_q)``.
Every row on t under-estimates ``exp(L_q)`` at every *binary* y, so at a solver's
optimum ``t_q <= exp(L_q)`` and ``J_model(y) >= J(y)``: the MILP optimum (and any
dual bound of it, and its LP relaxation) bounds the true optimum of J from above;
add the model's ``truncation_error`` to cover the sensing cut-off.

Certainty cuts (``cuts``), valid on binaries only; they tighten the LP
relaxation a lot (docs/solvers.md has the measured bounds):

- "secant": ``t_q >= 1 - sum_p (1 - sigma_p(q)) n_p`` (exp of a sum of log sigmas is
  supermodular; exact at a single visit);
- "chain" (default): the secant plus ``(1 - sigma_a(q)) (1 - sigma_b(q)) e_ab`` for
  every edge a-b walked by a path -- Hunter's bound on the probability of a union
  (``1 - prod sigma``) along the spanning tree formed by a path's consecutive cells.
  Products below ``chain_cutoff`` (default 1e-3) are dropped, which only weakens
  the cut (it stays valid);
- "none": tangents only.

Tangent points.  Per sensed cell, from a = 0 downwards to ``L_lower_q``, spaced so
that the under-estimation ``z_q (exp(L) - t(L))`` stays below ``tangent_tol``
(default 5e-3, in units of uncertainty of one cell) for every L in the cell's range;
a cell near the robots' reach needs about ``2 sqrt(z_q / (8 tangent_tol))`` points
(~10 at z = 1), a cell sensed only from afar one or two.  A priori, then,
``0 <= J_model(y) - J(y) <= max_error`` = ``w2 * sum_q max error of cell q``
(:attr:`MilpFormulation.max_error`; it counts every cell as if at its worst L and is
much larger than the error of a real path, which is still larger than a solver's
gap tolerance -- hence the refinement).

Cut refinement: after a solve, :meth:`MilpFormulation.refine` adds a tangent at the
incumbent's ``L_q`` for every cell whose under-estimation there exceeds
``refine_tol`` (default 1e-5 per cell); after that the incumbent's model value is
exact at those cells up to ``refine_tol``.  The solvers repeat until the exact gap
``(bound - J) / |bound|`` is within their gap tolerance, no cell exceeds ``refine_tol``
(then ``J_model(incumbent) - J(incumbent) <= w2 * refine_tol * n_sensed``, in
practice far less), or the round or time limit is reached.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from saropt.errors import InputError
from saropt.formulations.time_expanded import TimeExpandedModel

__all__ = ["CUTS", "MilpFormulation", "tangent_error", "tangent_points"]

CUTS = ("chain", "secant", "none")


def tangent_error(z: np.ndarray, a_hi: np.ndarray, a_lo: np.ndarray) -> np.ndarray:
    """Largest ``z (exp(L) - max(tangent at a_lo, tangent at a_hi))`` for L in [a_lo, a_hi]."""
    h = np.asarray(a_hi, dtype=float) - np.asarray(a_lo, dtype=float)
    small = h < 1e-12
    hs = np.where(small, 1.0, h)
    u = hs * np.exp(hs) / np.expm1(hs) - 1.0  # intersection, measured from a_lo
    err = z * np.exp(a_lo) * (np.expm1(u) - u)
    return np.where(small, 0.0, err)


def tangent_points(z: np.ndarray, l_lower: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Tangent points per cell: arrays ``(cell, a)`` with 0 and ``l_lower`` always included.

    Between consecutive points the under-estimation stays below ``tol`` (see
    :func:`tangent_error`).
    """
    z = np.asarray(z, dtype=float)
    lo = np.asarray(l_lower, dtype=float)
    cells_out = [np.arange(z.size)]
    a_out = [np.zeros(z.size)]
    cur = np.zeros(z.size)
    active = np.flatnonzero(lo < 0)
    while active.size:
        # largest step h from cur[active] down (to at most lo) keeping the error below tol
        a = cur[active]
        room = a - lo[active]
        fits = tangent_error(z[active], a, lo[active]) <= tol
        step = np.where(fits, room, 0.0)
        need = ~fits
        if need.any():
            lo_h = np.zeros(int(need.sum()))
            hi_h = room[need]
            zz, aa = z[active][need], a[need]
            for _ in range(40):
                mid = 0.5 * (lo_h + hi_h)
                ok = tangent_error(zz, aa, aa - mid) <= tol
                lo_h = np.where(ok, mid, lo_h)
                hi_h = np.where(ok, hi_h, mid)
            step[need] = np.maximum(lo_h, 1e-6 * np.maximum(room[need], 1.0))
        new = np.maximum(a - step, lo[active])
        cells_out.append(active)
        a_out.append(new)
        cur[active] = new
        active = active[new > lo[active] + 1e-12]
    cells = np.concatenate(cells_out)
    a = np.concatenate(a_out)
    order = np.lexsort((a, cells))
    return cells[order], a[order]


class MilpFormulation:
    """The MILP of one :class:`TimeExpandedModel`: columns, rows, cost and tangent cuts.

    ``cost, offset, col_lower, col_upper, integrality, A (CSR), row_lower, row_upper``
    describe the current program (minimise ``cost @ col + offset``); tangent rows
    are appended by :meth:`refine` and returned as :meth:`cut_rows` so a backend
    can add them incrementally.  ``flow`` and ``cuts`` choose the strengthening
    (module docstring); the column blocks start at ``off_n, off_L, off_t, off_f, off_e``.
    """

    def __init__(self, model: TimeExpandedModel, tangent_tol: float = 5e-3,
                 refine_tol: float = 1e-5, flow: bool = True, cuts: str = "chain",
                 chain_cutoff: float = 1e-3) -> None:
        if cuts not in CUTS:
            raise InputError(f"cuts must be one of {', '.join(CUTS)}, not {cuts!r}")
        if cuts == "chain" and not flow:
            raise InputError('cuts="chain" needs the arc-flow variables (flow=True)')
        self.model = model
        self.tangent_tol = float(tangent_tol)
        self.refine_tol = float(refine_tol)
        self.flow = bool(flow)
        self.cuts = cuts
        self.chain_cutoff = float(chain_cutoff)
        m = model
        self.n_y, self.n_n, self.n_q = m.n_vars, m.n_visit, m.n_sensed
        if self.flow:
            self.arc_tail, self.arc_head = m.arc_pairs()
        else:
            self.arc_tail = self.arc_head = np.zeros(0, dtype=int)
        self.n_f = int(self.arc_tail.size)
        # undirected edges between visit indicators, used by the chain cuts
        if cuts == "chain" and self.n_f:
            va, vb = m.x_visit[self.arc_tail], m.x_visit[self.arc_head]
            key = np.minimum(va, vb) * m.n_visit + np.maximum(va, vb)
            uniq, self.arc_edge = np.unique(key, return_inverse=True)
            self.edge_a, self.edge_b = np.divmod(uniq, m.n_visit)
        else:
            self.arc_edge = np.zeros(self.n_f, dtype=int)
            self.edge_a = self.edge_b = np.zeros(0, dtype=int)
        self.n_e = int(self.edge_a.size)
        self.off_n = self.n_y
        self.off_L = self.off_n + self.n_n
        self.off_t = self.off_L + self.n_q
        self.off_f = self.off_t + self.n_q
        self.off_e = self.off_f + self.n_f
        self.n_cols = self.off_e + self.n_e
        w2z = m.certainty_weight * m.z_sensed
        self.cost = np.concatenate([-m.objective_linear, np.zeros(self.n_n + self.n_q), w2z,
                                    np.zeros(self.n_f + self.n_e)])
        self.offset = -(m.objective_const + float(w2z.sum()))
        self.col_lower = np.concatenate([m.col_lower, np.zeros(self.n_n), m.L_lower,
                                         np.zeros(self.n_q + self.n_f + self.n_e)])
        self.col_upper = np.concatenate([m.col_upper, np.ones(self.n_n), np.zeros(self.n_q),
                                         np.ones(self.n_q + self.n_f + self.n_e)])
        self.integrality = np.concatenate(
            [m.integrality, np.zeros(self.n_cols - self.n_y, dtype=bool)])
        self._one_minus_sigma = m.sensing_visit.copy()
        self._one_minus_sigma.data = -np.expm1(self._one_minus_sigma.data)
        self._build_base_rows()
        cells, a = tangent_points(m.z_sensed, m.L_lower, self.tangent_tol)
        self.tangent_cell = np.zeros(0, dtype=int)
        self.tangent_a = np.zeros(0)
        self.n_base_rows = self.A_base.shape[0]
        self._add_tangents(cells, a)
        self.max_error = float(m.certainty_weight * self._cell_max_error().sum())

    def _pad(self, block: sp.spmatrix, offset: int) -> sp.csr_matrix:
        """``block`` placed at column ``offset`` of a full-width row block."""
        block = sp.coo_matrix(block)
        return sp.csr_matrix((block.data, (block.row, block.col + offset)),
                             shape=(block.shape[0], self.n_cols))

    def _build_base_rows(self) -> None:
        m = self.model
        keep = np.ones(m.n_rows, dtype=bool)
        if "simple" in m.row_groups:
            keep[m.row_groups["simple"]] = False
        if self.flow:
            keep[m.row_groups["predecessor"]] = False
        blocks = [self._pad(m.A[keep], 0)]
        lower = [m.row_lower[keep]]
        upper = [m.row_upper[keep]]
        # n - S y = 0
        blocks.append(self._pad(-m.visit_matrix, 0) + self._pad(sp.identity(self.n_n), self.off_n))
        # L - M n = 0
        blocks.append(self._pad(-m.sensing_visit, self.off_n)
                      + self._pad(sp.identity(self.n_q), self.off_L))
        lower.append(np.zeros(self.n_n + self.n_q))
        upper.append(np.zeros(self.n_n + self.n_q))
        if self.flow:
            blocks += list(self._flow_rows(lower, upper))
        if self.cuts != "none":
            # secant: t_q + sum_p (1 - sigma_p(q)) n_p >= 1 (exact at a single visit);
            # chain: minus (1 - sigma_a)(1 - sigma_b) e_ab for every edge of a path
            row = (self._pad(self._one_minus_sigma, self.off_n)
                   + self._pad(sp.identity(self.n_q), self.off_t))
            if self.n_e:
                self._chain = self._chain_coefficients()
                row = row - self._pad(self._chain, self.off_e)
            blocks.append(row)
            lower.append(np.ones(self.n_q))
            upper.append(np.full(self.n_q, np.inf))
        self.A_base = sp.vstack(blocks).tocsr()
        self.row_lower_base = np.concatenate(lower)
        self.row_upper_base = np.concatenate(upper)

    def _chain_coefficients(self) -> sp.csr_matrix:
        """``(1 - sigma_a(q)) (1 - sigma_b(q))`` per sensed cell and edge, small ones dropped."""
        w = self._one_minus_sigma.tocsc()
        prod = w[:, self.edge_a].multiply(w[:, self.edge_b]).tocsr()
        prod.data[prod.data < self.chain_cutoff] = 0.0
        prod.eliminate_zeros()
        return prod

    def _flow_rows(self, lower: list, upper: list):
        """In-flow ``x[j, p] - sum f = 0`` (j >= 2), out-flow ``sum f - x[j-1, p'] <= 0``
        and, for the chain cuts, edge use ``e - sum f = 0``."""
        m = self.model
        arcs = np.arange(self.n_f)
        heads = np.flatnonzero(m.x_step >= 2)
        h_row = np.full(m.n_x, -1, dtype=np.int64)
        h_row[heads] = np.arange(heads.size)
        inflow = sp.csr_matrix(
            (np.r_[np.ones(heads.size), -np.ones(self.n_f)],
             (np.r_[np.arange(heads.size), h_row[self.arc_head]],
              np.r_[heads, self.off_f + arcs])),
            shape=(heads.size, self.n_cols))
        tails = np.flatnonzero(m.x_step < m.horizon)
        t_row = np.full(m.n_x, -1, dtype=np.int64)
        t_row[tails] = np.arange(tails.size)
        outflow = sp.csr_matrix(
            (np.r_[-np.ones(tails.size), np.ones(self.n_f)],
             (np.r_[np.arange(tails.size), t_row[self.arc_tail]],
              np.r_[tails, self.off_f + arcs])),
            shape=(tails.size, self.n_cols))
        lower += [np.zeros(heads.size), np.full(tails.size, -np.inf)]
        upper += [np.zeros(heads.size), np.zeros(tails.size)]
        out = [inflow, outflow]
        if self.n_e:
            edges = sp.csr_matrix(
                (np.r_[np.ones(self.n_e), -np.ones(self.n_f)],
                 (np.r_[np.arange(self.n_e), self.arc_edge],
                  np.r_[self.off_e + np.arange(self.n_e), self.off_f + arcs])),
                shape=(self.n_e, self.n_cols))
            out.append(edges)
            lower.append(np.zeros(self.n_e))
            upper.append(np.zeros(self.n_e))
        return out

    # ------------------------------------------------------------------ tangent cuts
    def _tangent_rows(self, cells: np.ndarray, a: np.ndarray):
        k = cells.size
        ea = np.exp(a)
        rows = np.repeat(np.arange(k), 2)
        cols = np.column_stack([self.off_t + cells, self.off_L + cells]).ravel()
        vals = np.column_stack([np.ones(k), -ea]).ravel()
        mat = sp.csr_matrix((vals, (rows, cols)), shape=(k, self.n_cols))
        return mat, ea * (1.0 - a), np.full(k, np.inf)

    def _add_tangents(self, cells: np.ndarray, a: np.ndarray) -> None:
        self.tangent_cell = np.concatenate([self.tangent_cell, np.asarray(cells, dtype=int)])
        self.tangent_a = np.concatenate([self.tangent_a, np.asarray(a, dtype=float)])
        order = np.lexsort((self.tangent_a, self.tangent_cell))
        self._sorted_cell = self.tangent_cell[order]
        self._sorted_a = self.tangent_a[order]

    def cut_rows(self, start: int = 0):
        """Tangent rows ``start ..`` as ``(CSR over all columns, lower, upper)``."""
        return self._tangent_rows(self.tangent_cell[start:], self.tangent_a[start:])

    @property
    def n_cuts(self) -> int:
        return int(self.tangent_cell.size)

    @property
    def A(self) -> sp.csr_matrix:
        return sp.vstack([self.A_base, self.cut_rows()[0]]).tocsr()

    @property
    def row_lower(self) -> np.ndarray:
        return np.concatenate([self.row_lower_base, self.cut_rows()[1]])

    @property
    def row_upper(self) -> np.ndarray:
        return np.concatenate([self.row_upper_base, self.cut_rows()[2]])

    def model_exp(self, L: np.ndarray) -> np.ndarray:
        """t_q the MILP assigns to ``L_q``: ``max(0, max over the cell's tangents)``."""
        L = np.asarray(L, dtype=float)
        vals = np.exp(self._sorted_a) * (1.0 + L[self._sorted_cell] - self._sorted_a)
        out = np.zeros(self.n_q)
        np.maximum.at(out, self._sorted_cell, vals)
        return np.minimum(out, 1.0)

    def _cell_max_error(self) -> np.ndarray:
        hi = self._sorted_a[1:]
        lo = self._sorted_a[:-1]
        same = self._sorted_cell[1:] == self._sorted_cell[:-1]
        err = np.where(same, tangent_error(self.model.z_sensed[self._sorted_cell[1:]], hi, lo), 0.0)
        out = np.zeros(self.n_q)
        np.maximum.at(out, self._sorted_cell[1:], err)
        return out

    # ------------------------------------------------------------------ values
    def columns(self, y: np.ndarray) -> np.ndarray:
        """The full column vector of y (n, L exact; t the MILP's value): a warm start."""
        y = np.asarray(y, dtype=float)
        n = self.model.visits(y)
        L = np.clip(self.model.sensing_visit @ n, self.model.L_lower, 0.0)
        f = y[self.arc_tail] * y[self.arc_head]
        e = np.bincount(self.arc_edge, weights=f, minlength=self.n_e) if self.n_e else f[:0]
        t = self.model_exp(L)
        if self.cuts != "none":
            cut = 1.0 - self._one_minus_sigma @ n
            if self.n_e:
                cut += self._chain @ e
            t = np.maximum(t, np.clip(cut, 0.0, 1.0))
        return np.concatenate([y, n, L, t, f, e])

    def model_objective(self, y: np.ndarray) -> float:
        """J_model(y): the MILP's objective (maximised) at the binaries y."""
        return float(-(self.cost @ self.columns(y) + self.offset))

    def model_error(self, y: np.ndarray) -> np.ndarray:
        """Per sensed cell ``z_q (exp(L_q) - t_q)`` >= 0 at y."""
        col = self.columns(y)
        L = col[self.off_L:self.off_t]
        return self.model.z_sensed * (np.exp(L) - col[self.off_t:self.off_f])

    def refine(self, y: np.ndarray) -> int:
        """Add tangents at y's ``L_q`` where the cell's error exceeds ``refine_tol``; how many."""
        err = self.model_error(y)
        cells = np.flatnonzero(err > self.refine_tol)
        if cells.size:
            L = self.model.sensing_visit @ self.model.visits(y)
            self._add_tangents(cells, L[cells])
        return int(cells.size)

    def size(self) -> dict[str, int]:
        """Columns, binaries, rows and nonzeros of the current program."""
        return {
            "cols": self.n_cols,
            "arcs": self.n_f,
            "edges": self.n_e,
            "binaries": int(self.integrality.sum()),
            "rows": self.n_base_rows + self.n_cuts,
            "tangent_cuts": self.n_cuts,
            "nnz": int(self.A_base.nnz + 2 * self.n_cuts),
        }
