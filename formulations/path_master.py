"""The multi-robot master program over path columns, as matrices (no solver involved).

Given columns (paths with their stand-alone values, :mod:`path_columns`) for the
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
from saropt.formulations.path_columns import RobotPaths

__all__ = ["MasterModel", "build_master"]


@dataclass(frozen=True, eq=False)
class MasterModel:
    """The master program of a group of robots (see the module docstring).

    ``columns[k]`` are robot ``robots[k]``'s columns; the flat column c is
    ``columns[col_robot[c]]`` index ``col_index[c]``.  ``cells`` are the shared
    cells' global ids, ``z`` their uncertainty, ``log_coef`` and ``det_coef``
    ``(cells, columns)`` sparse (column-major) ``log F_c(q)`` and ``g_c(q)``; ``claim_rows``
    ``(victims, columns)`` 0/1; ``w2`` the certainty weight.
    """

    robots: tuple[int, ...]
    columns: tuple[RobotPaths, ...]
    col_robot: np.ndarray
    col_index: np.ndarray
    cost: np.ndarray
    cells: np.ndarray
    z: np.ndarray
    log_coef: sp.csc_matrix
    det_coef: sp.csc_matrix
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


def _sensed_cells(c: RobotPaths) -> np.ndarray:
    """Window ids of the cells with z > 0 that some column of ``c`` senses."""
    fr = c.frame
    scanned = np.unique(c.cells[:, 1:][c.cells[:, 1:] >= 0])
    table = fr.scan_log[scanned]
    hit = np.zeros(fr.size, dtype=bool)
    hit[table.indices[table.data < 0]] = True
    return np.flatnonzero(hit & (fr.cell_of >= 0) & (fr.z > 0))


def _log_factors_on(c: RobotPaths, cells: np.ndarray) -> sp.csr_matrix:
    """``(columns, len(cells))`` sparse ``log F_i(P)`` of every column of ``c`` on the
    window cells ``cells``, zeros dropped."""
    logs = sp.csr_matrix(c.scans(np.arange(len(c))) @ c.frame.scan_log[:, cells])
    logs.data[logs.data > 0.0] = 0.0
    logs.eliminate_zeros()
    return logs


def _claim_matrix(columns: Sequence[RobotPaths], offs: np.ndarray, n: int) -> sp.csr_matrix:
    """``(victims claimed by columns of two or more robots, columns)`` 0/1 rows."""
    rule = columns[0].frame.rule if columns else None
    if rule is None or not rule.n:
        return sp.csr_matrix((0, n))
    bits = np.arange(rule.n)
    word, bit = bits // 64, (bits % 64).astype(np.uint64)
    per_robot = []
    for c in columns:  # (columns of the robot, victims) claimed
        per_robot.append(((c.claims[:, word] >> bit) & np.uint64(1)).astype(bool))
    robots_claiming = sum(b.any(axis=0).astype(int) for b in per_robot)
    rows = np.flatnonzero(robots_claiming >= 2)
    if not rows.size:
        return sp.csr_matrix((0, n))
    blocks = [sp.csr_matrix(b[:, rows].T.astype(float)) for b in per_robot]
    return sp.csr_matrix(sp.hstack(blocks, format="csr"))


def build_master(robots: Sequence[int], columns: Sequence[RobotPaths], w2: float) -> MasterModel:
    """The master program of ``robots`` over ``columns`` (one :class:`RobotPaths` per robot)."""
    robots = tuple(int(r) for r in robots)
    columns = tuple(columns)
    sensed = [_sensed_cells(c) for c in columns]
    ids = np.concatenate([columns[k].frame.cell_of[s] for k, s in enumerate(sensed)]) \
        if sensed else np.zeros(0, dtype=int)
    uniq, counts = np.unique(ids, return_counts=True)
    shared = uniq[counts >= 2]
    n_cols = [len(c) for c in columns]
    offs = np.concatenate([[0], np.cumsum(n_cols)]).astype(int)
    n, m = int(offs[-1]), len(shared)
    cost_parts, data, dets, indices, counts = [], [], [], [], []
    z = np.zeros(m)
    l_lower = np.zeros(m)
    for c, s in zip(columns, sensed):
        fr = c.frame
        mine = s[np.isin(fr.cell_of[s], shared)]
        qidx = np.searchsorted(shared, fr.cell_of[mine])
        z[qidx] = fr.z[mine]
        on = _log_factors_on(c, mine)
        cells = qidx.astype(np.int32)[on.indices]
        det = -np.expm1(on.data)
        det_z = sp.csr_matrix((det, cells, on.indptr), shape=(len(c), m)) @ z
        cost_parts.append(c.value - w2 * det_z)
        low = np.zeros(m)
        np.minimum.at(low, cells, on.data)
        l_lower += low
        data.append(on.data)
        dets.append(det)
        indices.append(cells)
        counts.append(np.diff(on.indptr))
    index = np.int32 if n * max(m, 1) < 2**31 else np.int64
    indptr = np.zeros(n + 1, dtype=index)
    if counts:
        np.cumsum(np.concatenate(counts), out=indptr[1:])
    parts = (np.concatenate(indices).astype(index, copy=False) if indices
             else np.zeros(0, dtype=index), indptr)
    log_coef = sp.csc_matrix((np.concatenate(data) if data else np.zeros(0), *parts), shape=(m, n))
    det_coef = sp.csc_matrix((np.concatenate(dets) if dets else np.zeros(0), *parts), shape=(m, n))
    col_robot = np.repeat(np.arange(len(columns)), n_cols)
    col_index = np.concatenate([np.arange(k) for k in n_cols]) if n_cols else np.zeros(0, int)
    return MasterModel(robots=robots, columns=columns, col_robot=col_robot, col_index=col_index,
                       cost=np.concatenate(cost_parts) if cost_parts else np.zeros(0),
                       cells=shared, z=z, log_coef=log_coef, det_coef=det_coef, l_lower=l_lower,
                       claim_rows=_claim_matrix(columns, offs, n), w2=float(w2))
