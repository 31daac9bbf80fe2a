"""The multi-robot master program over path columns, as matrices (no solver involved).

Given columns (paths with their stand-alone values, :mod:`path_enum`) for the
robots of one group, choose one column per robot.  Variables, in this order:

- ``x_c`` in {0, 1}, one per column c (robot ``col_robot[c]``'s path ``col_index[c]``);
- ``L_q`` in ``[l_lower_q, 0]`` and ``u_q`` in [0, 1] for every *shared cell* q: a cell
  with z_q > 0 that columns of two or more robots can sense.

``L_q = sum_c log F_c(q) x_c`` is the log of the chosen paths' joint product at q
(eq. 2-3) and ``u_q`` stands for the certainty they add there, ``1 - exp(L_q)``.
Objective (11), maximised, the normalised form without its constant C:

    sum_c cost_c x_c + w2 * sum_q z_q u_q,
    cost_c = a(c) - w2 * sum_{q shared} z_q g_c(q)

(a column's stand-alone value minus its certainty on shared cells, which ``u``
adds back jointly; on every other cell only one robot senses and its certainty
is exact in ``cost``).  Rows:

- assignment: ``sum_{c of robot i} x_c = 1`` per robot;
- victim exclusivity (12c): ``sum_{c claims v} x_c <= 1`` per relevant victim;
- ``L_q - sum_c log F_c(q) x_c = 0``;
- union bound: ``u_q - sum_c g_c(q) x_c <= 0`` (the certainty added is at most the
  sum of the robots' detection probabilities);
- tangents (outer approximation of the concave ``1 - exp(L)``):
  ``u_q + e^t L_q <= 1 - e^t (1 - t)`` for tangent points t of cell q.

At every binary point feasible for the assignment and victim rows, the largest
``u_q`` allowed is ``min(1, sum_c g_c(q) x_c, min_t (tangent at t)(L_q))``, which is
at least ``1 - exp(L_q)``, with equality when a tangent sits at ``L_q``: the
program's optimum (and any dual bound of it) is an upper bound on the best J over
the columns, and it is exact at every point whose tangents were added.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from saropt.formulations.path_enum import RobotPaths

__all__ = ["MasterModel", "build_master"]


@dataclass(frozen=True, eq=False)
class MasterModel:
    """The master program of a group of robots (see the module docstring).

    ``columns[k]`` are robot ``robots[k]``'s columns; the flat column c is
    ``columns[col_robot[c]]`` index ``col_index[c]``.  ``cells`` are the shared
    cells' global ids, ``z`` their uncertainty, ``log_coef`` and ``det_coef``
    ``(cells, columns)`` sparse ``log F_c(q)`` and ``g_c(q)``; ``claim_rows``
    ``(victims, columns)`` 0/1; ``w2`` the certainty weight.
    """

    robots: tuple[int, ...]
    columns: tuple[RobotPaths, ...]
    col_robot: np.ndarray
    col_index: np.ndarray
    cost: np.ndarray
    cells: np.ndarray
    z: np.ndarray
    log_coef: sp.csr_matrix
    det_coef: sp.csr_matrix
    l_lower: np.ndarray
    claim_rows: sp.csr_matrix
    w2: float

    @property
    def n_columns(self) -> int:
        return len(self.cost)

    @property
    def n_cells(self) -> int:
        return len(self.cells)

    @property
    def n_vars(self) -> int:
        return self.n_columns + 2 * self.n_cells

    def integrality(self) -> np.ndarray:
        """1 for the binaries x, 0 for L and u."""
        return np.concatenate([np.ones(self.n_columns, dtype=np.int32),
                               np.zeros(2 * self.n_cells, dtype=np.int32)])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Column bounds: x in [0, 1], L in [l_lower, 0], u in [0, 1]."""
        m = self.n_cells
        lower = np.concatenate([np.zeros(self.n_columns), self.l_lower, np.zeros(m)])
        upper = np.concatenate([np.ones(self.n_columns), np.zeros(m), np.ones(m)])
        return lower, upper

    def objective(self) -> np.ndarray:
        """Coefficients of the maximised objective over all variables."""
        return np.concatenate([self.cost, np.zeros(self.n_cells), self.w2 * self.z])

    def base_rows(self) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
        """Assignment, victim, log-sum and union-bound rows: ``(A, lower, upper)``."""
        n, m, k = self.n_columns, self.n_cells, len(self.robots)
        assign = sp.csr_matrix((np.ones(n), (self.col_robot, np.arange(n))), shape=(k, n))
        eye = sp.identity(m, format="csr")
        zero_m = sp.csr_matrix((m, m))
        blocks = [
            [assign, sp.csr_matrix((k, m)), sp.csr_matrix((k, m))],
            [self.claim_rows, sp.csr_matrix((self.claim_rows.shape[0], m)),
             sp.csr_matrix((self.claim_rows.shape[0], m))],
            [-self.log_coef, eye, zero_m],
            [-self.det_coef, zero_m, eye],
        ]
        a = sp.bmat(blocks, format="csr")
        nv = self.claim_rows.shape[0]
        lower = np.concatenate([np.ones(k), np.full(nv, -np.inf), np.zeros(m), np.full(m, -np.inf)])
        upper = np.concatenate([np.ones(k), np.ones(nv), np.zeros(m), np.zeros(m)])
        return a, lower, upper

    def tangent_rows(self, cells: np.ndarray, points: np.ndarray
                     ) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray]:
        """Tangent rows ``u_q + e^t L_q <= 1 - e^t (1 - t)`` for pairs (shared cell index, t)."""
        cells = np.asarray(cells, dtype=int)
        t = np.asarray(points, dtype=float)
        r = len(cells)
        n, m = self.n_columns, self.n_cells
        et = np.exp(t)
        rows = np.repeat(np.arange(r), 2)
        cols = np.stack([n + cells, n + m + cells], axis=1).ravel()
        vals = np.stack([et, np.ones(r)], axis=1).ravel()
        a = sp.csr_matrix((vals, (rows, cols)), shape=(r, self.n_vars))
        return a, np.full(r, -np.inf), 1.0 - et * (1.0 - t)

    def flat_choice(self, choice: Sequence[int]) -> np.ndarray:
        """Flat column ids of a choice (one column index per robot of the group)."""
        out = []
        for k, idx in enumerate(choice):
            out.append(int(np.flatnonzero((self.col_robot == k) & (self.col_index == int(idx)))[0]))
        return np.array(out)

    def point(self, flat: np.ndarray) -> np.ndarray:
        """The full variable vector of a choice, with ``u_q = 1 - exp(L_q)`` exactly."""
        x = np.zeros(self.n_columns)
        x[flat] = 1.0
        logsum = self.log_coef @ x
        return np.concatenate([x, logsum, -np.expm1(logsum)])

    def log_sums(self, flat: np.ndarray) -> np.ndarray:
        """``L_q`` of a choice given as flat column ids."""
        return np.asarray(self.log_coef[:, flat].sum(axis=1)).ravel()

    def exact_value(self, flat: np.ndarray) -> float:
        """The group's J (without C) of a choice: costs plus the exact certainty on shared cells."""
        return float(self.cost[flat].sum() - self.w2 * self.z @ np.expm1(self.log_sums(flat)))

    def model_value(self, flat: np.ndarray, tangents: tuple[np.ndarray, np.ndarray]) -> float:
        """The program's value of a choice under the tangent points ``(cell, t)`` given."""
        logsum = self.log_sums(flat)
        det = np.asarray(self.det_coef[:, flat].sum(axis=1)).ravel()
        u = np.minimum(1.0, det)
        cells, t = tangents
        if len(cells):
            tan = 1.0 - np.exp(t) * (1.0 + logsum[cells] - t)
            np.minimum.at(u, cells, tan)
        return float(self.cost[flat].sum() + self.w2 * self.z @ u)

    def choice_of(self, x: np.ndarray) -> list[int]:
        """Per robot the column index selected by a (near-)binary x."""
        out = []
        for k in range(len(self.robots)):
            own = np.flatnonzero(self.col_robot == k)
            out.append(int(self.col_index[own[int(np.argmax(x[own]))]]))
        return out


def build_master(robots: Sequence[int], columns: Sequence[RobotPaths], w2: float) -> MasterModel:
    """The master program of ``robots`` over ``columns`` (one :class:`RobotPaths` per robot)."""
    robots = tuple(int(r) for r in robots)
    columns = tuple(columns)
    fps = [c.footprints(np.arange(len(c))) for c in columns]
    logs = [c.log_factors(np.arange(len(c))) for c in columns]
    # global cells each robot's columns can sense (z > 0)
    sensed = []
    for c, g in zip(columns, fps):
        fr = c.frame
        on = (g > 0).any(axis=0) & (fr.cell_of >= 0) & (fr.z > 0)
        sensed.append(np.flatnonzero(on))
    ids = np.concatenate([columns[k].frame.cell_of[s] for k, s in enumerate(sensed)]) \
        if sensed else np.zeros(0, dtype=int)
    uniq, counts = np.unique(ids, return_counts=True)
    shared = uniq[counts >= 2]
    n_cols = [len(c) for c in columns]
    offs = np.concatenate([[0], np.cumsum(n_cols)])
    cost_parts, rows_l, cols_l, log_v, det_v = [], [], [], [], []
    z = np.zeros(len(shared))
    for k, (c, g, s) in enumerate(zip(columns, fps, sensed)):
        fr = c.frame
        mine = s[np.isin(fr.cell_of[s], shared)]
        qidx = np.searchsorted(shared, fr.cell_of[mine])
        if len(mine):
            z[qidx] = fr.z[mine]
        gm = g[:, mine] if len(mine) else np.zeros((len(c), 0))
        cost_parts.append(c.value - w2 * gm @ (fr.z[mine] if len(mine) else np.zeros(0)))
        r, q = np.nonzero(gm > 0)
        rows_l.append(qidx[q])
        cols_l.append(offs[k] + r)
        det_v.append(gm[r, q])
        log_v.append(logs[k][:, mine][r, q])
    n = int(offs[-1])
    m = len(shared)
    rr = np.concatenate(rows_l) if rows_l else np.zeros(0, dtype=int)
    cc = np.concatenate(cols_l) if cols_l else np.zeros(0, dtype=int)
    log_coef = sp.csr_matrix((np.concatenate(log_v) if log_v else np.zeros(0), (rr, cc)),
                             shape=(m, n))
    det_coef = sp.csr_matrix((np.concatenate(det_v) if det_v else np.zeros(0), (rr, cc)),
                             shape=(m, n))
    col_robot = np.repeat(np.arange(len(columns)), n_cols)
    col_index = np.concatenate([np.arange(k) for k in n_cols]) if n_cols else np.zeros(0, int)
    l_lower = np.zeros(m)
    lc = log_coef.tocsc()
    for k in range(len(columns)):
        blk = lc[:, offs[k]:offs[k + 1]]
        if blk.shape[1]:
            l_lower += np.asarray(blk.min(axis=1).todense()).ravel()
    rule = columns[0].frame.rule if columns else None
    claim_r, claim_c = [], []
    n_rows = 0
    if rule is not None and rule.n:
        for v in range(rule.n):
            word, bit = divmod(v, 64)
            who = []
            for k, c in enumerate(columns):
                hit = np.flatnonzero((c.claims[:, word] >> np.uint64(bit)) & np.uint64(1))
                if hit.size:
                    who.append(offs[k] + hit)
            if len(who) >= 2:
                cols = np.concatenate(who)
                claim_r.append(np.full(len(cols), n_rows))
                claim_c.append(cols)
                n_rows += 1
    claim_rows = sp.csr_matrix(
        (np.ones(sum(len(c) for c in claim_c)),
         (np.concatenate(claim_r) if claim_r else np.zeros(0, int),
          np.concatenate(claim_c) if claim_c else np.zeros(0, int))), shape=(n_rows, n))
    return MasterModel(robots=robots, columns=columns, col_robot=col_robot, col_index=col_index,
                       cost=np.concatenate(cost_parts) if cost_parts else np.zeros(0),
                       cells=shared, z=z, log_coef=log_coef, det_coef=det_coef, l_lower=l_lower,
                       claim_rows=claim_rows, w2=float(w2))
