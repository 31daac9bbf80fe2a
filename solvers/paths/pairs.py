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
(pairs evaluated) is spent, or when the opt-in wall clock runs out.

When :data:`SEPARATE_MIN_PAIRS` pairs evaluated in that order do not finish the
search, it goes on over the tighter separable bound of
:func:`~saropt.formulations.path_set.separable_overlap_bounds` (``a_1 - c_1`` and
``a_2 - c_2 + c_0``, each sorted anew), with the best value found so far to beat: the
same search over fewer pairs, at the cost of every path's footprint computed up front.

Before those bands, the *prefix-group bound* drops the paths that cannot be in a pair
beating that value (:func:`prefix_group_bounds`): the paths of one robot that share
their first k cells form a group; for a group H of robot 2 with ``A_H`` its best
``a_2`` and ``m_H`` the cell-wise least of its members' footprints, every pair with
``Q`` in H has ``v(P, Q) <= a_1(P) + A_H - g_1(P) . m_H`` (``g_2(Q) >= m_H``,
``a_2(Q) <= A_H``), so ``a_1(P) + max_H (A_H - g_1(P) . m_H)`` bounds every pair
of P; a path whose bound does not beat the value to beat is dropped (robot 2 alike,
then again with longer prefixes over the paths left).  Every pair with a dropped
path is worth at most the largest bound dropped, which the search's bound keeps.  A
probe (the best few paths left of each robot against every path left of the other)
raises the value to beat between the rounds.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from saropt.formulations.path_claims import masks_disjoint
from saropt.formulations.path_columns import RobotPaths
from saropt.formulations.path_set import separable_overlap_bounds, shared_cells
from saropt.solvers.paths.frame import ScanTable
from saropt.solvers.paths.work import Clock

__all__ = ["SEPARATE_MIN_PAIRS", "PairOutcome", "best_pair", "prefix_group_bounds"]

_BLOCK = 128  # rows of one matrix product
#: Pairs evaluated in the ``a_1 + a_2`` order before the bands go on over the separable bound.
SEPARATE_MIN_PAIRS = 1 << 18
#: ... if both footprint matrices hold at most this many entries each.
_SEPARATE_MAX_ENTRIES = 1 << 24
#: The prefix-group bound keeps a robot's footprint rows in memory up to this many entries
#: (beyond, they are computed anew each round).
_PRUNE_MAX_ENTRIES = 1 << 26
#: The prefix lengths (moves) of the prefix-group bound's rounds.
_GROUP_PREFIXES = (2, 3, 4, 5, 6, 8)
#: The most (path, group) bounds one robot's step of a round may evaluate.
_GROUP_WORK = 1 << 24
_GROUP_CHUNK = 4096  # paths whose footprint rows are computed at once
#: Rounds of prefix-group bound and probe; the probe pairs the best this many paths of each
#: robot left with the best paths of the other left.
_PROBE_ROUNDS = 3
_PROBE_PATHS = 32
_PROBE_OTHER = 1 << 15


class _Fixed:
    """Footprint rows computed up front (the :class:`_Rows` interface); row p of this set
    is row ``rowmap[p]`` of ``data`` (every row in order if ``rowmap`` is None)."""

    def __init__(self, data: np.ndarray, rowmap: np.ndarray | None = None) -> None:
        self.data, self.rowmap = data, rowmap

    def upto(self, n: int) -> np.ndarray:
        return self.data


class _Rows:
    """Footprint rows (times ``scale``) on the shared cells, computed on demand, in order
    (:class:`~saropt.solvers.paths.frame.ScanTable`)."""

    def __init__(self, paths: RobotPaths, on: np.ndarray, scale: np.ndarray) -> None:
        self.paths, self.scale, self.on = paths, scale, on
        self.scan = ScanTable(paths.frame, on, scale)
        self.data: np.ndarray | None = None  # allocated on the first upto
        self.have = 0

    def upto(self, n: int) -> np.ndarray:
        """The array whose rows 0..n-1 are computed (more, doubling, when needed)."""
        if self.data is None:
            self.data = np.empty((len(self.paths), len(self.scale)))
        if n > self.have:
            lo, hi = self.have, min(len(self.paths), max(n, 2 * self.have, 256))
            self.scan.fill(self.paths.cells[lo:hi, 1:], self.data[lo:hi])
            self.have = hi
        return self.data

    def rows_of(self, idx: np.ndarray) -> np.ndarray:
        """The footprint rows of the paths ``idx`` (computed now, nothing kept)."""
        return self.scan.rows(self.paths.cells[idx, 1:])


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


def _band_threshold(a: np.ndarray, neg_b: np.ndarray, floor: float, top: float, target: int,
                    pairs: int) -> float:
    """The lower value threshold of the next band: about ``target`` pairs of value above it
    in all (bisection between ``floor`` and ``top``; a tied band is taken whole)."""
    lo_t, hi_t = floor, top
    if _count(a, neg_b, lo_t).sum() <= target:
        return lo_t
    for _ in range(40):
        mid = 0.5 * (lo_t + hi_t)
        cnt = int(_count(a, neg_b, mid).sum())
        if cnt > target:
            lo_t = mid
        else:
            hi_t = mid
            if cnt >= target // 2:
                break
        if hi_t - lo_t <= 1e-12 * max(1.0, abs(hi_t)):
            break
    if _count(a, neg_b, hi_t).sum() <= pairs:  # ties: take the whole tied band
        return lo_t
    return hi_t


def _separable(a, b, c1, c2, rows1: _Rows, rows2: _Rows) -> tuple:
    """Both column sets reordered by the separable bound: ``(order, ua, ub, (a, b, c1, c2,
    rows1, rows2))``, ``ua[p] + ub[q] >= v(p, q)`` both descending, the rest permuted alike."""
    g1, g2 = rows1.upto(len(a)), rows2.upto(len(b))
    s1, s2, s0 = separable_overlap_bounds(g1, g2)
    o1 = np.argsort(s1 - a, kind="stable")
    o2 = np.argsort(s2 - b, kind="stable")
    return ((o1, o2), (a - s1)[o1], (b - s2 + s0)[o2],
            (a[o1], b[o2], c1[o1], c2[o2], _Fixed(g1, o1), _Fixed(g2[o2])))


def _prefix_groups(cells: np.ndarray, k: int) -> tuple[np.ndarray, int]:
    """``(group of each path, groups)``: paths grouped by their first ``k`` moves (the
    window ids of p_0..p_k, -1 padded for shorter paths)."""
    head = cells[:, :k + 1].astype(np.int64) + 1
    base = int(head.max()) + 1 if head.size else 1
    key = np.zeros(len(cells), dtype=np.int64)
    if base ** head.shape[1] < 2 ** 62:
        for j in range(head.shape[1]):
            key = key * base + head[:, j]
        _, inv = np.unique(key, return_inverse=True)
    else:
        _, inv = np.unique(head, axis=0, return_inverse=True)
    inv = inv.ravel()
    return inv, int(inv.max()) + 1 if len(inv) else 0


def _group_bound(a: np.ndarray, rows, b: np.ndarray, low: np.ndarray,
                 top: np.ndarray) -> np.ndarray:
    """Per path p of one robot (values ``a``, footprint rows ``rows(chunk)``):
    ``a[p] + max_H (top[H] - g[p] . low[H])`` over the other robot's groups H."""
    out = np.empty(len(a))
    for lo in range(0, len(a), _GROUP_CHUNK):
        sel = np.arange(lo, min(lo + _GROUP_CHUNK, len(a)))
        out[sel] = a[sel] + (top[None, :] - rows(sel) @ low.T).max(axis=1)
    return out


def _group_minima(rows, value: np.ndarray, inv: np.ndarray, n_groups: int,
                  width: int) -> tuple[np.ndarray, np.ndarray]:
    """``(low, top)``: per group of ``inv``, the cell-wise least footprint row and the
    largest value of its paths (rows ``rows(chunk)``)."""
    order = np.argsort(inv, kind="stable")
    low = np.full((n_groups, width), np.inf)
    top = np.full(n_groups, -np.inf)
    np.maximum.at(top, inv, value)
    for lo in range(0, len(order), _GROUP_CHUNK):
        sel = order[lo:lo + _GROUP_CHUNK]
        gid = inv[sel]
        starts = np.flatnonzero(np.r_[True, gid[1:] != gid[:-1]])
        part = np.minimum.reduceat(rows(sel), starts, axis=0)
        low[gid[starts]] = np.minimum(low[gid[starts]], part)
    return low, top


def prefix_group_bounds(first: RobotPaths, second: RobotPaths, rows1, rows2,
                        beat: float, prefixes: Sequence[int] = _GROUP_PREFIXES,
                        budget: int | None = None) -> tuple[np.ndarray, np.ndarray, float, int]:
    """The paths left by the prefix-group bound (see the module docstring).

    ``rows1(idx)``, ``rows2(idx)``: the footprint rows of paths ``idx`` of ``first`` and
    ``second`` on the shared cells (``rows2``'s columns times ``w2 z_q``); ``beat``: the
    value a pair must exceed; ``prefixes``: the prefix lengths of the rounds.  Returns ``(kept first, kept second, dropped, work)``: the
    indices of the paths kept (ascending), the largest bound of a dropped path (every
    pair with a dropped path is worth at most it; -inf if none) and the (path, group)
    bounds evaluated.  A round is skipped when it would evaluate more than
    :data:`_GROUP_WORK` of them, or take the work past ``budget``.
    """
    keep = [np.arange(len(first)), np.arange(len(second))]
    sides = ((first, rows1), (second, rows2))
    dropped, work = -np.inf, 0
    slack = 1e-12 * (1.0 + abs(beat))  # rounding of the products never drops a pair above it
    for k in prefixes:
        before = sum(len(x) for x in keep)
        for s in (0, 1):
            (mine, rm), (other, ro) = sides[s], sides[1 - s]
            ks, ko = keep[s], keep[1 - s]
            if not len(ks) or not len(ko):
                return keep[0][:0], keep[1][:0], dropped, work
            inv, n_groups = _prefix_groups(other.cells[ko], k)
            cost = n_groups * (len(ks) + len(ko))
            if cost > _GROUP_WORK or (budget is not None and work + cost > budget):
                continue
            probe = ro(ko[:1])
            low, top = _group_minima(lambda sel: ro(ko[sel]), other.value[ko], inv, n_groups,
                                     probe.shape[1])
            ub = _group_bound(mine.value[ks], lambda sel: rm(ks[sel]), None, low, top)
            work += (len(ks) + len(ko)) * n_groups
            low_ub = ub <= beat - slack
            if low_ub.any():
                dropped = max(dropped, float(ub[low_ub].max()))
                keep[s] = ks[~low_ub]
        if sum(len(x) for x in keep) > 0.9 * before and k >= 4:
            break
    return keep[0], keep[1], dropped, work


def best_pair(first: RobotPaths, second: RobotPaths, w2: float, known: float = -np.inf,
              abs_tol: float = 0.0, max_pairs: int | None = None,
              clock: Clock | None = None, on_band=None) -> PairOutcome:
    """Best feasible pair of ``first`` x ``second`` (both sorted by value, best first).

    ``known``: a value already attained elsewhere (pairs must beat it to matter);
    ``on_band(pairs, bound)`` is called after every band (anytime reporting).
    """
    n1, n2 = len(first), len(second)
    if n1 == 0 or n2 == 0:
        return PairOutcome(None, -np.inf, -np.inf, True, 0)
    wa, wb, zq = shared_cells(first.frame, second.frame)
    rows = (_Rows(first, wa, np.ones(len(wa))), _Rows(second, wb, w2 * zq))
    probe = SEPARATE_MIN_PAIRS if max_pairs is None else min(SEPARATE_MIN_PAIRS, max_pairs)
    out = _bands(first, second, rows, known, abs_tol, probe if len(wa) else max_pairs, clock,
                 on_band, separable=False)
    if (not len(wa) or out.finished or (max_pairs is not None and out.pairs >= max_pairs)
            or (clock is not None and clock.out_of_time())):
        return out
    return _pruned_bands(first, second, rows, out, max(known, out.value), abs_tol, max_pairs,
                         clock, on_band)


def _probe_pairs(first: RobotPaths, second: RobotPaths, k1: np.ndarray, k2: np.ndarray,
                 provider, beat: float) -> tuple[tuple[int, int] | None, float, int]:
    """The best feasible pair above ``beat`` among the best :data:`_PROBE_PATHS` paths ``k1``
    of robot 1 against the best :data:`_PROBE_OTHER` paths ``k2`` of robot 2, and the other
    way round:
    ``(pair or None, its value, pairs evaluated)``."""
    best, best_v, pairs = None, beat, 0
    for s_, (mine, theirs) in enumerate(((k1, k2[:_PROBE_OTHER]), (k2, k1[:_PROBE_OTHER]))):
        top = mine[:_PROBE_PATHS]
        if not len(top) or not len(theirs):
            continue
        g_top = provider(s_)(top)
        for lo in range(0, len(theirs), _GROUP_CHUNK):
            other = theirs[lo:lo + _GROUP_CHUNK]
            p, q = (top, other) if s_ == 0 else (other, top)
            gp, gq = (g_top, provider(1)(other)) if s_ == 0 else (provider(0)(other), g_top)
            vals = first.value[p][:, None] + second.value[q][None, :] - gp @ gq.T
            pairs += vals.size
            cand = np.flatnonzero(vals.ravel() > best_v)
            if not cand.size:
                continue
            r, c = np.divmod(cand, vals.shape[1])
            feas = masks_disjoint(first.claims[p[r]], second.claims[q[c]])
            if feas.any():
                f = int(np.argmax(np.where(feas, vals.ravel()[cand], -np.inf)))
                best_v, best = float(vals[r[f], c[f]]), (int(p[r[f]]), int(q[c[f]]))
    return best, best_v, pairs


def _fits(n: int, width: int) -> bool:
    return n * width <= _SEPARATE_MAX_ENTRIES


def _pruned_bands(first: RobotPaths, second: RobotPaths, rows: tuple, out: PairOutcome,
                  beat: float, abs_tol: float, max_pairs: int | None, clock: Clock | None,
                  on_band) -> PairOutcome:
    """The search of :func:`best_pair` after its first bands (``out``): the prefix-group
    bound drops paths (its short-prefix rounds first), the probe pairs the best paths left
    of each robot with the other's and, while it finds a better pair, the bound drops
    more; then the bands go on over the paths left (over the separable bound if their
    footprints fit in memory)."""
    width = len(rows[0].scale)
    full = [r.upto(len(p)) if len(p) * width <= _PRUNE_MAX_ENTRIES else None
            for r, p in zip(rows, (first, second))]

    def provider(k: int):
        return (lambda idx: full[k][idx]) if full[k] is not None else rows[k].rows_of

    k1, k2 = np.arange(len(first)), np.arange(len(second))
    dropped, work, best, best_v = -np.inf, 0, out.choice, out.value
    left = None if max_pairs is None else max_pairs - out.pairs  # the pair budget left
    for r, prefixes in enumerate((_GROUP_PREFIXES[:2],) + (_GROUP_PREFIXES,) * _PROBE_ROUNDS):
        j1, j2, d, w = prefix_group_bounds(first.subset(k1), second.subset(k2),
                                           lambda i: provider(0)(k1[i]),
                                           lambda i: provider(1)(k2[i]), beat + abs_tol,
                                           prefixes, None if left is None else left - work)
        k1, k2, dropped, work = k1[j1], k2[j2], max(dropped, d), work + w
        if left is not None and work + _PROBE_PATHS * (min(len(k1), _PROBE_OTHER)
                                                   + min(len(k2), _PROBE_OTHER)) > left:
            break
        found, v, w = _probe_pairs(first, second, k1, k2, provider, beat)
        work += w
        if found is not None:
            best, best_v, beat = found, v, v
        elif r or not len(k1) or not len(k2):
            break
    out = PairOutcome(best, best_v, out.bound, out.finished, out.pairs, out.trace)
    base = out.pairs + work
    sub1, sub2 = first.subset(k1), second.subset(k2)
    separable = _fits(max(len(k1), len(k2)), width)
    if separable:
        sub_rows = (_Fixed(provider(0)(k1)), _Fixed(provider(1)(k2)))
    else:
        sub_rows = (_Rows(sub1, rows[0].on, rows[0].scale), _Rows(sub2, rows[1].on, rows[1].scale))

    def shifted(pairs_done: int, bound: float) -> None:
        on_band(base + pairs_done, max(bound, dropped))

    rest = _bands(sub1, sub2, sub_rows, beat, abs_tol,
                  None if max_pairs is None else max(max_pairs - base, 0), clock,
                  None if on_band is None else shifted, separable=separable)
    better = rest.choice is not None and rest.value > out.value
    choice = (int(k1[rest.choice[0]]), int(k2[rest.choice[1]])) if better else out.choice
    return PairOutcome(choice, max(out.value, rest.value),
                       max(rest.bound, out.value, dropped), rest.finished, base + rest.pairs,
                       out.trace + [(base + p, max(bd, dropped)) for p, bd in rest.trace])


def _bands(first: RobotPaths, second: RobotPaths, rows: tuple, known: float, abs_tol: float,
           max_pairs: int | None, clock: Clock | None, on_band, separable: bool) -> PairOutcome:
    """The band search of :func:`best_pair` in the ``a_1 + a_2`` order or, ``separable``,
    over the separable bound."""
    if not len(first) or not len(second):
        return PairOutcome(None, -np.inf, -np.inf, True, 0)
    a, b = first.value, second.value
    rows1, rows2 = rows
    c1, c2 = first.claims, second.claims
    # the bands run over bounds ua[p] + ub[q] >= v(p, q), both sorted descending
    ua, ub, order = a, b, None
    if separable:
        order, ua, ub, (a, b, c1, c2, rows1, rows2) = _separable(a, b, c1, c2, rows1, rows2)
    rowmap = getattr(rows1, "rowmap", None)  # robot 1's rows are gathered per block
    n1 = len(a)
    neg_b = -ub
    done = np.zeros(n1, dtype=np.int64)
    t_old = float(ua[0] + ub[0])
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
        if clock is not None and clock.out_of_time():
            break
        target = max(2 * pairs, 4096)
        if max_pairs is not None:
            target = min(target, max(max_pairs - pairs, 1) + pairs)
        t_new = _band_threshold(ua, neg_b, floor, t_old, target, pairs)
        hi = _count(ua, neg_b, t_new)
        rows = np.flatnonzero(hi > done)
        if rows.size:
            g1 = rows1.upto(int(rows[-1]) + 1)
            g2 = rows2.upto(int(hi[rows].max()))
        for k in range(0, len(rows), _BLOCK):
            blk = rows[k:k + _BLOCK]
            lo, up = int(done[blk].min()), int(hi[blk].max())
            pairs += int((hi[blk] - done[blk]).sum())
            vals = a[blk, None] + b[None, lo:up] - \
                g1[blk if rowmap is None else rowmap[blk]] @ g2[lo:up].T
            q = np.arange(lo, up)
            out = (q[None, :] < done[blk, None]) | (q[None, :] >= hi[blk, None])
            vals[out] = -np.inf
            # candidates better than the best so far; the best feasible one wins (the first
            # in row-major order among equal values)
            flat = vals.ravel()
            cand = np.flatnonzero(flat > best_v)
            if not cand.size:
                continue
            r, c = np.divmod(cand, vals.shape[1])
            feas = masks_disjoint(c1[blk[r]], c2[lo + c])
            if feas.any():
                f = int(np.argmax(np.where(feas, flat[cand], -np.inf)))
                best_v, best = float(vals[r[f], c[f]]), (int(blk[r[f]]), int(lo + c[f]))
        done = np.maximum(done, hi)
        t_old = t_new
        bound = max(best_v, t_old)
        trace.append((pairs, bound))
        if on_band is not None:
            on_band(pairs, bound)
    if best is not None and order is not None:
        best = (int(order[0][best[0]]), int(order[1][best[1]]))
    return PairOutcome(best, best_v, max(best_v, t_old), finished, pairs, trace)
