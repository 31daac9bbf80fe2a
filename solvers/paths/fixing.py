"""Bounds that drop columns: the response bounds and the star relaxation's best responses.

A column P of robot i can be dropped from a group when its stand-alone value plus
an upper bound on what the other robots can add given P falls short of the
target (the incumbent's value plus the group's tolerance):

- :func:`response_bounds`: robot j adds at most the prefix bound of its best path on
  the map P leaves (cheap, from the frame's tables, no pair evaluated);
- :func:`best_responses`: robot j adds at most its exact best response to P over its
  own columns, claims ignored (pairs evaluated; for three or more robots the sum
  over j along the star centred on i bounds J);
- :func:`keep_reaching`: the columns whose value plus such a bound reaches the target.
"""

from __future__ import annotations

import numpy as np
from saropt.formulations.path_columns import RobotPaths
from saropt.formulations.path_set import FIX_TOL, shared_cells
from saropt.solvers.paths.frame import RobotFrame, ScanTable

__all__ = ["ResponseBound", "best_responses", "keep_reaching", "response_bounds"]


def keep_reaching(cols: RobotPaths, resp: np.ndarray, target: float) -> RobotPaths:
    """The columns of ``cols`` whose value plus ``resp`` reaches ``target`` (up to FIX_TOL)."""
    reach = cols.value + resp
    return cols.subset(np.flatnonzero(reach >= target - FIX_TOL * (1.0 + abs(target))))


def response_bounds(columns: RobotPaths, other: RobotFrame, idx: np.ndarray | None = None,
                    chunk: int = 4096) -> np.ndarray:
    """Per column P of ``columns`` (robot i), an upper bound on robot j's best response.

    Robot j (``other``) adds to J at most the stand-alone value of its best path
    on the map ``z F_i(P)`` that P leaves (its certainty on cells P senses shrinks
    by ``z g_P``; other robots and victim exclusivity only lower it further).  The
    bound is the prefix bound of :mod:`~saropt.solvers.paths.frame` at robot j's start on that map:
    the stay path's value plus, for each index k = 1..H, the most one cell within
    k moves can add -- grade ``w1/G (c2 lam^k rho_j(c) - c1)`` plus, for k = 1, the
    exact first-scan gain on ``z F_i(P)`` and, for k >= 2, an upper bound on the
    gain after a scan from a neighbour (its reduction by P's footprint taken with
    the smallest factor any neighbour's scan leaves).  So for every pair,
    ``J(P, Q) <= a_i(P) + response_bounds(P)`` (plus the other robots' bounds).

    The bound only falls as P scans more cells (``g_P`` only grows), so the bound of a
    prefix bounds it for every completion of the prefix (:class:`ResponseBound`).
    """
    idx = np.arange(len(columns)) if idx is None else np.asarray(idx, dtype=int)
    return ResponseBound(columns.frame, other)(columns.cells[idx], chunk)


class ResponseBound:
    """The response bound of :func:`response_bounds` of robot j (``other``) for paths of
    robot i (frame ``frame``) given by their cells (:meth:`__call__`)."""

    def __init__(self, frame: RobotFrame, other: RobotFrame) -> None:
        fr_i, fr_j = frame, other
        wi, wj, zq = shared_cells(fr_i, fr_j)
        cand = np.flatnonzero(fr_j.free & (fr_j.box_bit >= 0))
        sx, sy = divmod(fr_j.start, fr_j.width)
        cx, cy = np.divmod(cand, fr_j.width)
        dist = np.maximum(np.abs(cx - sx), np.abs(cy - sy))
        by_dist = np.argsort(dist, kind="stable")  # in this order, the cells within k moves
        h = fr_j.horizon                              # are a prefix
        near = np.searchsorted(dist[by_dist], np.arange(1, h + 1), side="right")
        self.stay = fr_j.grade_weight * (-fr_j.c1 + fr_j.c2 * fr_j.rho[fr_j.start])
        base = [(fr_j.grade_weight * (fr_j.c2 * fr_j.lam ** k * fr_j.rho[cand] - fr_j.c1)
                 + fr_j.w2 * (fr_j.g0[cand] if k == 1 else fr_j.g1[cand]))[by_dist[:near[k - 1]]]
                for k in range(1, h + 1)]
        self.h, self.near, self.base, self.w2 = h, near, base, fr_j.w2
        self.shared = len(wi) > 0
        if not self.shared:
            self.total = self.stay + sum(max(0.0, float(b.max())) if len(b) else 0.0
                                         for b in base)
            return
        table = fr_j.scan_log[:, wj].toarray()  # (window, shared): log sigma_j(c -> q)
        logs = table[cand]
        first = (-np.expm1(logs)).T * zq[:, None]  # weight of q in a first scan from c, times z
        nb = cand[:, None] + fr_j.moves[None, :]
        low = np.ones_like(logs)
        for k in range(8):
            low = np.minimum(low, np.exp(table[nb[:, k]]))
        later = first * low.T  # ... in a scan right after any neighbour's scan, at least
        # For k >= 2 only the cells that P's footprint can reduce and whose unreduced value
        # beats every unreducible cell within k moves (and 0) can decide the k-th term.
        later = later[:, by_dist]
        touched = later.any(axis=0)
        floors, cells_k = [], []
        for k in range(2, h + 1):
            n_k = near[k - 1]
            b = base[k - 1]
            free_best = b[:n_k][~touched[:n_k]]
            floors.append(max(float(free_best.max()) if free_best.size else -np.inf, 0.0))
            cells_k.append(np.flatnonzero(touched[:n_k] & (b[:n_k] > floors[-1])))
        used = np.unique(np.concatenate(cells_k)) if cells_k else np.zeros(0, dtype=int)
        self.later_used = np.ascontiguousarray(later[:, used])
        self.at = [np.searchsorted(used, c) for c in cells_k]
        self.first_near = first[:, by_dist[:near[0]]]
        self.floors, self.cells_k = floors, cells_k
        self.scan = ScanTable(fr_i, wi)

    def __call__(self, cells: np.ndarray, chunk: int = 4096) -> np.ndarray:
        """The bounds of the paths ``cells`` (window ids, p_0 first, -1 padded)."""
        out = np.empty(len(cells))
        if not self.shared:
            out[:] = self.total
            return out
        h, near, base = self.h, self.near, self.base
        for lo in range(0, len(cells), chunk):
            g = self.scan.rows(cells[lo:lo + chunk, 1:])
            red_first = self.w2 * (g @ self.first_near)
            red_later = self.w2 * (g @ self.later_used)
            acc = np.full(len(g), self.stay)
            if near[0]:
                acc += np.maximum((base[0][None, :] - red_first).max(axis=1), 0.0)
            for k in range(2, h + 1):
                c_k = self.cells_k[k - 2]
                if c_k.size:
                    term = (base[k - 1][c_k][None, :] - red_later[:, self.at[k - 2]]).max(axis=1)
                    acc += np.maximum(term, self.floors[k - 2])
                else:
                    acc += self.floors[k - 2]
            out[lo:lo + chunk] = acc
        return out


def best_responses(columns: RobotPaths, other: RobotPaths, w2: float,
                   idx: np.ndarray | None = None, block: int = 512,
                   budget: int | None = None) -> tuple[np.ndarray, int]:
    """Per column P of ``columns`` (robot i): ``max_Q a_j(Q) - w2 sum_q z_q g_P(q) g_Q(q)``
    over the columns Q of ``other`` (robot j, sorted by value), claims ignored.

    With several robots, ``J <= a_i(P) + sum_{j != i} best_responses_j(P)``: the
    certainty all robots add is at most P's plus, for each other robot, what it adds
    on the cells P leaves (Hunter's bound on a union along the star centred on i).
    The columns Q are scanned best first, and a block of P stops as soon as no
    further Q can beat its best response so far (the penalty is never negative).
    Returns the bounds and the pairs evaluated; past ``budget`` pairs the remaining
    rows get the trivial bound ``max_Q a_j(Q)``.
    """
    idx = np.arange(len(columns)) if idx is None else np.asarray(idx, dtype=int)
    out = np.full(len(idx), -np.inf)
    if not len(other) or not len(idx):
        return out, 0
    wi, wj, zq = shared_cells(columns.frame, other.frame)
    b = other.value
    out[:] = b[0]
    if not len(wi):
        return out, 0
    pairs = 0
    gq_cache: dict[int, np.ndarray] = {}
    for lo in range(0, len(idx), block):
        if budget is not None and pairs >= budget:
            break
        sel = idx[lo:lo + block]
        gp = columns.footprints(sel, wi) * (w2 * zq)
        best = np.full(len(sel), -np.inf)
        for qlo in range(0, len(b), block):
            active = np.flatnonzero(best < b[qlo])  # rows a further Q may still improve
            if not active.size:
                break
            if qlo not in gq_cache:
                gq_cache[qlo] = other.footprints(np.arange(qlo, min(qlo + block, len(b))), wj)
            vals = b[None, qlo:qlo + block] - gp[active] @ gq_cache[qlo].T
            pairs += vals.size
            best[active] = np.maximum(best[active], vals.max(axis=1))
        out[lo:lo + block] = best
    return out, pairs
