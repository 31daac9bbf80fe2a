"""A group of interacting robots as the column-generation master sees it: the shared cells,
their bounds, and the coefficients of any path column on them.

The *shared cells* S of a group are the cells with z > 0 that two or more of its robots
can sense from some cell within H moves of their starts (a superset of what any choice
of paths shares; on a cell outside S at most one robot's paths sense, so its certainty is
exact in the column's cost).  For every shared cell q, ``l_lower_q`` is a lower end of
``L_q = sum_i log F_i(P_i)(q)`` over *all* paths: each robot's H scans each multiply by
at least the smallest sigma any of its reachable cells has at q (eq. 2-3).  With these,
the Lagrangian bound of :mod:`~saropt.formulations.path_lagrange` holds over every path
of every robot, not just over the columns generated.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from saropt.formulations.path_claims import CHANCE_TOL, ClaimRule, pack_bits
from saropt.formulations.path_columns import RobotPaths
from saropt.solvers.paths.frame import RobotFrame

__all__ = ["Team", "columns_from_cells", "make_team"]


@dataclass(frozen=True, eq=False)
class Team:
    """The group ``robots`` (problem indices) with their frames.

    ``cells`` the shared cells' global ids (sorted), ``z`` their uncertainty,
    ``l_lower`` the lower ends of their log-sums, ``w2`` the certainty weight;
    ``win[k]`` / ``pos[k]`` the window ids in robot k's frame of the shared cells it can
    sense and their positions in ``cells``; ``victims`` the rule's relevant victims that
    two or more robots of the group can claim (the victim rows).
    """

    robots: tuple[int, ...]
    frames: tuple[RobotFrame, ...]
    rule: ClaimRule
    cells: np.ndarray
    z: np.ndarray
    l_lower: np.ndarray
    w2: float
    win: tuple[np.ndarray, ...]
    pos: tuple[np.ndarray, ...]
    victims: np.ndarray

    @property
    def size(self) -> int:
        return len(self.robots)

    @property
    def n_cells(self) -> int:
        return len(self.cells)

    def coefficients(self, k: int, cols: RobotPaths) -> tuple[np.ndarray, sp.csc_matrix,
                                                               sp.csc_matrix, sp.csc_matrix]:
        """Robot k's columns in the master: ``(cost, log_coef, det_coef, claim_rows)``,
        the last three ``(rows, columns)`` sparse (log F, detection, victims claimed)."""
        n, m = len(cols), self.n_cells
        fr = self.frames[k]
        logs = sp.csr_matrix(cols.scans(np.arange(n)) @ fr.scan_log[:, self.win[k]])
        logs.data[logs.data > 0.0] = 0.0
        logs.eliminate_zeros()
        log_coef = sp.csr_matrix((logs.data, self.pos[k][logs.indices], logs.indptr),
                                 shape=(n, m)).T.tocsc()
        det_coef = log_coef.copy()
        det_coef.data = -np.expm1(det_coef.data)
        cost = cols.value - self.w2 * np.asarray(det_coef.T @ self.z).ravel()
        if len(self.victims):
            word = self.victims // 64
            bit = (self.victims % 64).astype(np.uint64)
            claimed = ((cols.claims[:, word] >> bit) & np.uint64(1)).astype(float)
            claims = sp.csc_matrix(claimed.T)
        else:
            claims = sp.csc_matrix((0, n))
        return cost, log_coef, det_coef, claims


def _sensable(fr: RobotFrame) -> np.ndarray:
    """Global ids of the cells with z > 0 the robot can sense from a cell within reach."""
    reach = np.flatnonzero(fr.free & (fr.box_bit >= 0))
    hit = np.unique(fr.scan_log[reach].indices)
    hit = hit[(fr.cell_of[hit] >= 0) & (fr.z[hit] > 0)]
    return fr.cell_of[hit]


def _log_floor(fr: RobotFrame, cells: np.ndarray) -> np.ndarray:
    """Per global cell of ``cells``: H times the smallest log sigma any reachable cell of
    the robot has there (0 where it senses nothing): a lower end of its log F."""
    reach = np.flatnonzero(fr.free & (fr.box_bit >= 0))
    low = np.asarray(fr.scan_log[reach].min(axis=0).todense()).ravel()  # (W,) <= 0
    on = fr.cell_of >= 0
    out = np.zeros(len(cells))
    at = np.searchsorted(cells, fr.cell_of[on])
    at = np.minimum(at, max(len(cells) - 1, 0))
    hit = (len(cells) > 0) & (cells[at] == fr.cell_of[on]) if len(cells) else np.zeros(0, bool)
    if len(cells):
        out[at[hit]] = fr.horizon * low[on][hit]
    return out


def make_team(robots: Sequence[int], frames: Sequence[RobotFrame], z_flat: np.ndarray,
              w2: float) -> Team:
    """The :class:`Team` of ``robots`` (their frames given in the same order)."""
    frames = tuple(frames)
    sens = [_sensable(fr) for fr in frames]
    ids, counts = np.unique(np.concatenate(sens), return_counts=True)
    cells = ids[counts >= 2]
    l_lower = np.zeros(len(cells))
    win, pos = [], []
    for fr in frames:
        l_lower += _log_floor(fr, cells)
        w = np.flatnonzero(np.isin(fr.cell_of, cells) & (fr.cell_of >= 0))
        win.append(w)
        pos.append(np.searchsorted(cells, fr.cell_of[w]))
    rule = frames[0].rule
    victims = np.zeros(0, dtype=int)
    if rule.n:
        idx = list(robots)
        victims = np.flatnonzero(rule.claimable[:, idx].sum(axis=1) >= 2)
    return Team(tuple(int(r) for r in robots), frames, rule, cells, z_flat[cells],
                l_lower, float(w2), tuple(win), tuple(pos), victims)


def columns_from_cells(fr: RobotFrame, cells: np.ndarray, length: np.ndarray) -> RobotPaths:
    """Paths given as window-id rows (-1 padded) as a :class:`RobotPaths` with their grades,
    gains, stand-alone values and claims (eq. 1-3, 8-10, 12c), in the order given."""
    cells = np.asarray(cells, dtype=np.int32)
    n, h = len(cells), fr.horizon
    on = cells >= 0
    safe = np.where(on, cells, 0)
    grade = -fr.c1 * np.asarray(length) + fr.c2 * ((fr.rho[safe] * on) @ (fr.lam ** np.arange(h + 1)))
    log_f = np.zeros((n, fr.size))
    for j in range(1, cells.shape[1]):
        sel = np.flatnonzero(on[:, j])
        if sel.size:
            log_f[sel] += fr.scan_log[cells[sel, j]].toarray()
    gain = (-np.expm1(log_f)) @ fr.z
    claims = np.zeros((n, fr.rule.words), dtype=np.uint64)
    if fr.rule.n:
        if fr.rule.chance:
            meet = np.zeros((n, fr.rule.n))
            for j in range(1, cells.shape[1]):
                sel = np.flatnonzero(on[:, j])
                meet[sel] += fr.pi[:, j, cells[sel, j]].T
            claims = pack_bits(meet > fr.rule.epsilon + CHANCE_TOL, fr.rule.words)
        else:
            for j in range(1, cells.shape[1]):
                sel = np.flatnonzero(on[:, j])
                claims[sel] |= fr.victim_bits[cells[sel, j]]
    return RobotPaths(frame=fr, cells=cells, length=np.asarray(length, dtype=np.int32),
                      grade=grade, gain=gain, value=fr.grade_weight * grade + fr.w2 * gain,
                      claims=claims, threshold=-np.inf, complete=False, unexplored_bound=np.inf,
                      nodes=0)
