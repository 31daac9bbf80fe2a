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

__all__ = ["best_responses", "keep_reaching", "response_bounds"]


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
    """
    fr_i, fr_j = columns.frame, other
    idx = np.arange(len(columns)) if idx is None else np.asarray(idx, dtype=int)
    wi, wj, zq = shared_cells(fr_i, fr_j)
    cand = np.flatnonzero(fr_j.free & (fr_j.box_bit >= 0))
    sx, sy = divmod(fr_j.start, fr_j.width)
    cx, cy = np.divmod(cand, fr_j.width)
    dist = np.maximum(np.abs(cx - sx), np.abs(cy - sy))
    by_dist = np.argsort(dist, kind="stable")  # in this order, the cells within k moves
    h = fr_j.horizon                              # are a prefix
    near = np.searchsorted(dist[by_dist], np.arange(1, h + 1), side="right")
    stay = fr_j.grade_weight * (-fr_j.c1 + fr_j.c2 * fr_j.rho[fr_j.start])
    base = [(fr_j.grade_weight * (fr_j.c2 * fr_j.lam ** k * fr_j.rho[cand] - fr_j.c1)
             + fr_j.w2 * (fr_j.g0[cand] if k == 1 else fr_j.g1[cand]))[by_dist[:near[k - 1]]]
            for k in range(1, h + 1)]
    out = np.empty(len(idx))
    if len(wi) == 0:
        total = stay + sum(max(0.0, float(b.max())) if len(b) else 0.0 for b in base)
        out[:] = total
        return out
    table = fr_j.scan_log[:, wj].toarray()  # (window, shared): log sigma_j(c -> q)
    logs = table[cand]
    first = (-np.expm1(logs)).T * zq[:, None]  # weight of q in a first scan from c, times z
    nb = cand[:, None] + fr_j.moves[None, :]
    low = np.ones_like(logs)
    for k in range(8):
        low = np.minimum(low, np.exp(table[nb[:, k]]))
    later = first * low.T  # ... in a scan right after any neighbour's scan, at least
    scan = ScanTable(fr_i, wi)
    for lo in range(0, len(idx), chunk):
        sel = idx[lo:lo + chunk]
        g = scan.rows(columns.cells[sel, 1:])
        red_first = fr_j.w2 * (g @ first[:, by_dist[:near[0]]])
        red_later = fr_j.w2 * (g @ later)[:, by_dist[:near[-1]]]
        acc = np.full(len(sel), stay)
        for k in range(1, h + 1):
            n_k = near[k - 1]
            if not n_k:
                continue
            red = red_first if k == 1 else red_later[:, :n_k]
            acc += np.maximum((base[k - 1][None, :] - red).max(axis=1), 0.0)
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
