"""Best-first search over pairs of paths: the exact optimum for two interacting robots.

For two robots with columns ``P`` (robot 1) and ``Q`` (robot 2), each sorted by
stand-alone value, the program's value of a pair is

    v(P, Q) = a_1(P) + a_2(Q) - w2 * sum_q z_q g_1(P)(q) g_2(Q)(q)

(:mod:`~saropt.formulations.path_set`), feasible when the claim masks are
disjoint.  The penalty is never negative, so ``a_1(P) + a_2(Q)`` bounds v(P, Q).
The search evaluates the pairs in bands of decreasing ``a_1 + a_2`` (each band
all pairs with ``T_new <= a_1 + a_2 < T_old``, chosen to hold about twice as many
pairs as were evaluated before) with dense matrix products over the cells both
robots can sense; after a band, every pair not evaluated is worth less than
``T_new``, so ``max(best value found, T_new)`` bounds the best pair.  It stops when
that bound is within ``abs_tol`` of the best value known, when the work budget
(pairs evaluated) is spent, or at the deadline.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from saropt.formulations.path_claims import masks_disjoint
from saropt.formulations.path_enum import RobotPaths
from saropt.formulations.path_set import shared_cells

__all__ = ["PairOutcome", "best_pair"]

_BLOCK = 64  # rows of one matrix product


class _Rows:
    """Footprint rows (times ``scale``) on the shared cells, computed on demand, in order."""

    def __init__(self, paths: RobotPaths, on: np.ndarray, scale: np.ndarray) -> None:
        self.paths, self.on, self.scale = paths, on, scale
        self.data = np.zeros((0, len(on)))

    def upto(self, n: int) -> np.ndarray:
        """Rows 0..n-1 (more are computed, doubling, when needed)."""
        have = len(self.data)
        if n > have:
            new = min(len(self.paths), max(n, 2 * have, 256))
            more = self.paths.footprints(np.arange(have, new), self.on) * self.scale
            self.data = np.concatenate([self.data, more])
        return self.data


@dataclass
class PairOutcome:
    """The best pair found (``choice`` indices into the two column lists, None if no
    feasible pair was evaluated), its ``value``, an upper ``bound`` on every pair's
    value, whether the search ``finished`` (bound within ``abs_tol`` of the best
    value known), the ``pairs`` evaluated and the ``trace`` of (pairs, bound) after
    each band."""

    choice: tuple[int, int] | None
    value: float
    bound: float
    finished: bool
    pairs: int
    trace: list[tuple[int, float]] = field(default_factory=list)


def _count(a: np.ndarray, neg_b: np.ndarray, t: float) -> np.ndarray:
    """Per row p: how many q have ``a[p] + b[q] >= t`` (``neg_b = -b``, ascending)."""
    return np.searchsorted(neg_b, a - t, side="right")


def best_pair(first: RobotPaths, second: RobotPaths, w2: float, known: float = -np.inf,
              abs_tol: float = 0.0, max_pairs: int | None = None,
              deadline: float | None = None, on_band=None) -> PairOutcome:
    """Best feasible pair of ``first`` x ``second`` (both sorted by value, best first).

    ``known``: a value already attained elsewhere (pairs must beat it to matter);
    ``on_band(pairs, bound)`` is called after every band (anytime reporting).
    """
    a, b = first.value, second.value
    n1, n2 = len(a), len(b)
    if n1 == 0 or n2 == 0:
        return PairOutcome(None, -np.inf, -np.inf, True, 0)
    wa, wb, zq = shared_cells(first.frame, second.frame)
    rows1 = _Rows(first, wa, np.ones(len(wa)))
    rows2 = _Rows(second, wb, w2 * zq)
    c1, c2 = first.claims, second.claims
    neg_b = -b
    done = np.zeros(n1, dtype=np.int64)
    t_old = float(a[0] + b[0])
    best_v, best = -np.inf, None
    pairs = 0
    trace: list[tuple[int, float]] = []
    finished = False
    while True:
        floor = max(known, best_v) + abs_tol
        if t_old <= floor:
            finished = True
            break
        if max_pairs is not None and pairs >= max_pairs:
            break
        if deadline is not None and time.perf_counter() >= deadline:
            break
        target = max(2 * pairs, 4096)
        if max_pairs is not None:
            target = min(target, max(max_pairs - pairs, 1) + pairs)
        lo_t, hi_t = floor, t_old
        if _count(a, neg_b, lo_t).sum() <= target:
            t_new = lo_t
        else:
            for _ in range(60):  # bisection on the band's lower threshold
                mid = 0.5 * (lo_t + hi_t)
                if _count(a, neg_b, mid).sum() > target:
                    lo_t = mid
                else:
                    hi_t = mid
                if hi_t - lo_t <= 1e-12 * max(1.0, abs(hi_t)):
                    break
            t_new = hi_t
            if _count(a, neg_b, t_new).sum() <= pairs:  # ties: take the whole tied band
                t_new = lo_t
        hi = _count(a, neg_b, t_new)
        rows = np.flatnonzero(hi > done)
        for k in range(0, len(rows), _BLOCK):
            blk = rows[k:k + _BLOCK]
            lo, up = int(done[blk].min()), int(hi[blk].max())
            q = np.arange(lo, up)
            g1 = rows1.upto(int(blk[-1]) + 1)
            g2 = rows2.upto(up)
            vals = a[blk, None] + b[None, lo:up] - g1[blk] @ g2[lo:up].T
            ok = (q[None, :] >= done[blk, None]) & (q[None, :] < hi[blk, None])
            ok &= masks_disjoint(c1[blk, None, :], c2[None, lo:up, :])
            pairs += int(((q[None, :] >= done[blk, None]) & (q[None, :] < hi[blk, None])).sum())
            vals = np.where(ok, vals, -np.inf)
            arg = int(np.argmax(vals))
            r, c = divmod(arg, vals.shape[1])
            if vals[r, c] > best_v:
                best_v, best = float(vals[r, c]), (int(blk[r]), int(q[c]))
        done = np.maximum(done, hi)
        t_old = t_new
        bound = max(best_v, t_old)
        trace.append((pairs, bound))
        if on_band is not None:
            on_band(pairs, bound)
    bound = max(best_v, t_old) if not finished else max(best_v, min(t_old, max(known, best_v) + abs_tol))
    return PairOutcome(best, best_v, bound, finished, pairs, trace)
