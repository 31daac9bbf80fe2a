"""Pricing paths on the dual-adjusted map: the best paths of one robot by reduced value.

For multipliers ``lam`` (log-sum rows), ``sig >= 0`` (union rows) on a set S of
shared cells and ``pi >= 0`` on the victim rows, the reduced value of a path P of
robot i (:mod:`~saropt.formulations.path_lagrange`, the master of
:mod:`~saropt.formulations.path_master` with S as its shared cells) is

    r(P) = w1/G g(P) + sum_{c in P after p_0} A(c) + sum_w zeta_w (1 - F_i(P)(w))
           - sum_v pi_v [P claims v],
    A(c) = sum_{q in S} lam_q log sigma_i(c, q),
    zeta_w = w2 z_w (w not in S),  sig_w (w in S)                          (eq. 1-3, 10-12)

(the column's cost counts its certainty off S only; the log-sum term
``sum_q lam_q log F_i(P)(q)`` is additive over the cells P scans; the certainty a path
adds is the coverage of the map ``zeta >= 0``).  With hard
exclusivity a claim is a visit of the victim's cell, so ``pi`` enters ``A``; with
the chance version the penalty of a prefix only grows as the path goes on.

:func:`best_paths` is a labelling algorithm over the time-expanded grid, level by
level (one level per move), vectorised over the labels of a level, as the
stand-alone enumeration of :mod:`~saropt.solvers.paths.enumerate`:

- a label is a prefix (its cell set, last cell, value so far);
- *dominance*: of two labels with the same cell set and last cell (chance: and the
  same meeting bounds) only the better one is extended, since both have the same
  completions worth the same;
- *bound*: a completion adds, per later index j, at most
  ``max(0, max_c w1/G (c2 lam^j rho(c) - c1) + A(c) + gplus_j(c))`` over the cells c
  within reach, ``gplus`` the coverage of ``zeta`` one scan from c adds (after a
  neighbour's scan for j >= 2): claim penalties only lower it; labels that cannot
  reach the threshold are dropped.

Every path of reduced value at least the threshold is returned (up to
de-duplication by cell set and claims), unless the work budget stops the search;
then nothing unreturned is worth more than ``unexplored_bound``.

*Branching decisions* (:class:`CellDecisions`, a node of
:mod:`~saropt.solvers.paths.branch_price`): cells the path must not scan are closed to
the moves, and only paths that scan every forced cell are kept (the cell set of a label
tells which it has scanned; a label farther from a forced cell it lacks than the moves
left is dropped).  The search then returns exactly what it returns without decisions,
filtered by them (dominance compares labels with the same cell set, so it keeps the
filter).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter
from saropt.formulations.path_claims import CHANCE_TOL, pack_bits
from saropt.solvers.paths.enumerate import _first_per_key, _mix, move_gains
from saropt.solvers.paths.frame import RobotFrame

__all__ = ["CellDecisions", "DualMap", "PricedPaths", "best_paths", "dual_map", "reduced_value_of"]

_CHUNK = 4096


@dataclass(frozen=True, eq=False)
class DualMap:
    """Robot ``frame.robot``'s reduced-value map on its window (see the module docstring).

    ``zeta`` ``(W,)`` the coverage weights, ``add`` ``(W,)`` the additive value
    of scanning from a cell (``A`` minus the hard-exclusivity penalties), ``pen``
    ``(R,)`` the chance-version penalties (None for hard), ``gain_frame`` the frame
    with ``zeta`` on its patches (for the move gains), ``ext[m, w]`` the bound on what
    moves after the m-th, from w, can add.
    """

    frame: RobotFrame
    zeta: np.ndarray
    add: np.ndarray
    pen: np.ndarray | None
    gain_frame: RobotFrame
    ext: np.ndarray


@dataclass(frozen=True, eq=False)
class CellDecisions:
    """One robot's branching decisions: window ids of the cells its path must not scan
    (``forbid``) and must scan (``force``), both after ``p_0``."""

    forbid: np.ndarray
    force: np.ndarray

    @property
    def empty(self) -> bool:
        return not (len(self.forbid) or len(self.force))

    def allows(self, scans) -> np.ndarray:
        """Which paths, given as their ``(n, W)`` 0/1 scan matrix, obey the decisions."""
        n = scans.shape[0]
        ok = np.ones(n, dtype=bool)
        if len(self.forbid):
            ok &= np.asarray(scans[:, self.forbid].sum(axis=1)).ravel() == 0
        if len(self.force):
            ok &= np.asarray(scans[:, self.force].sum(axis=1)).ravel() == len(self.force)
        return ok


@dataclass(frozen=True, eq=False)
class PricedPaths:
    """Paths of a robot by reduced value, best first: ``cells`` ``(n, H + 1)`` window ids
    (-1 padded), ``length``, ``value`` (reduced); ``threshold`` the final threshold,
    ``complete`` (False: the budget stopped the search and ``unexplored_bound`` bounds
    what was left), ``nodes`` the labels generated."""

    cells: np.ndarray
    length: np.ndarray
    value: np.ndarray
    threshold: float
    complete: bool
    unexplored_bound: float
    nodes: int

    def __len__(self) -> int:
        return len(self.value)

    @property
    def upper_bound(self) -> float:
        """An upper bound on the reduced value of every path of the robot."""
        best = float(self.value[0]) if len(self.value) else -np.inf
        return max(best, self.threshold, self.unexplored_bound)


def dual_map(frame: RobotFrame, shared: np.ndarray, lam: np.ndarray, sig: np.ndarray,
             pi: np.ndarray) -> DualMap:
    """The reduced-value map of ``frame``'s robot for multipliers on the shared cells
    ``shared`` (sorted global ids; ``lam``, ``sig`` per cell) and the rule's relevant
    victims (``pi``, one per victim of ``frame.rule``)."""
    fr = frame
    lam, sig, pi = (np.asarray(a, dtype=float) for a in (lam, sig, pi))
    pos = np.searchsorted(shared, fr.cell_of)
    pos = np.minimum(pos, max(len(shared) - 1, 0))
    in_s = (fr.cell_of >= 0) & (len(shared) > 0)
    if len(shared):
        in_s &= shared[pos] == fr.cell_of
    zeta = fr.w2 * fr.z.copy()
    zeta[in_s] = sig[pos[in_s]]
    lamw = np.zeros(fr.size)
    lamw[in_s] = lam[pos[in_s]]
    add = np.asarray(fr.scan_log @ lamw).ravel()
    pen = None
    if fr.rule.n:
        if fr.rule.chance:
            pen = pi.copy()
        else:
            bits = np.arange(fr.rule.n)
            have = (fr.victim_bits[:, bits // 64] >> (bits % 64).astype(np.uint64)) & np.uint64(1)
            add = add - have.astype(float) @ pi
    h = fr.horizon
    bb = fr.box_bit
    bx, by = np.where(bb >= 0, bb // (2 * h + 1), -1), np.where(bb >= 0, bb % (2 * h + 1), -1)
    inner = np.flatnonzero((np.abs(bx - h) < h) & (np.abs(by - h) < h) & (bb >= 0))
    z_patch = np.zeros((fr.size, len(fr.patch)))
    z_patch[inner] = zeta[inner[:, None] + fr.patch[None, :]]
    gain_frame = dataclasses.replace(fr, z_patch=z_patch)
    ext = _extension(fr, zeta, add)
    return DualMap(fr, zeta, add, pen, gain_frame, ext)


def _extension(fr: RobotFrame, zplus: np.ndarray, add: np.ndarray) -> np.ndarray:
    """``ext[m, w]``: the most moves m+1..H can add to a path whose m-th cell is w."""
    h, width = fr.horizon, fr.width
    box = np.flatnonzero(fr.box_bit >= 0)
    zs = zplus[box[:, None] + fr.offsets[None, :]]
    g0 = np.zeros(fr.size)
    g0[box] = zs @ fr.weight
    after = zs @ _after_weight(fr)
    nb_free = fr.free[box[:, None] + fr.moves[None, :]]
    best1 = np.where(nb_free, after, -np.inf).max(axis=1)
    g1 = np.zeros(fr.size)
    g1[box] = np.where(np.isfinite(best1), best1, 0.0)
    ok = fr.free & (fr.box_bit >= 0)
    ext = np.zeros((h + 1, fr.size))
    for j in range(1, h + 1):
        val = fr.grade_weight * (fr.c2 * fr.lam ** j * fr.rho - fr.c1) + add + (g0 if j == 1 else g1)
        cur = np.where(ok, val, -np.inf).reshape(width, width)
        for t in range(1, j + 1):
            cur = maximum_filter(cur, size=3, mode="constant", cval=-np.inf)
            ext[j - t] += np.maximum(cur.ravel(), 0.0)
    return ext


def _after_weight(fr: RobotFrame) -> np.ndarray:
    """``(stencil, 8)``: ``(1 - sigma(s)) sigma(s - move_k)``, the weight of a stencil cell in
    a scan's gain right after a scan one move ``k`` away (sigma 1 off the stencil)."""
    order = np.argsort(fr.offsets)
    sorted_off = fr.offsets[order]
    diff = fr.offsets[:, None] - fr.moves[None, :]
    at = np.minimum(np.searchsorted(sorted_off, diff), len(sorted_off) - 1)
    hit = sorted_off[at] == diff
    sig = np.where(hit, fr.sigma[order][at], 1.0)
    return fr.weight[:, None] * sig


@dataclass
class _Labels:
    cells: np.ndarray
    bits: np.ndarray
    zh: np.ndarray
    value: np.ndarray
    meet: np.ndarray

    def take(self, idx: np.ndarray) -> _Labels:
        return _Labels(self.cells[idx], self.bits[idx], self.zh[idx], self.value[idx],
                       self.meet[idx])

    def __len__(self) -> int:
        return len(self.value)


def _penalty(dm: DualMap, meet: np.ndarray) -> np.ndarray:
    if dm.pen is None:
        return np.zeros(len(meet))
    return (meet > dm.frame.rule.epsilon + CHANCE_TOL).astype(float) @ dm.pen


def _expand(dm: DualMap, lab: _Labels, moves: int, free: np.ndarray | None = None) -> _Labels:
    """All one-move extensions of labels with ``moves`` moves (into ``free`` cells: the
    frame's by default)."""
    fr = dm.frame
    free = fr.free if free is None else free
    j = moves + 1
    disc = fr.grade_weight * (fr.c2 * fr.lam ** j)
    parts = []
    for lo in range(0, len(lab), _CHUNK):
        part = lab.take(np.arange(lo, min(lo + _CHUNK, len(lab))))
        ends = part.cells[:, moves]
        cand = ends[:, None] + fr.moves[None, :]
        ok = free[cand]
        bb = fr.box_bit[cand]
        word = np.where(ok, bb >> 6, 0)
        bit = np.where(ok, bb & 63, 0).astype(np.uint64)
        ok &= ((np.take_along_axis(part.bits, word, axis=1) >> bit) & np.uint64(1)) == 0
        r, d = np.nonzero(ok)
        if not r.size:
            continue
        c = cand[r, d]
        gains = move_gains(dm.gain_frame, part.cells, moves)[r, d]
        meet = part.meet[r]
        value = part.value[r] + gains + disc * fr.rho[c] - fr.grade_weight * fr.c1 + dm.add[c]
        if dm.pen is not None:
            new_meet = meet + fr.pi[:, j, c].T
            value = value - (_penalty(dm, new_meet) - _penalty(dm, meet))
            meet = new_meet
        bits = part.bits[r]
        bbc = fr.box_bit[c]
        bits[np.arange(len(c)), bbc >> 6] |= np.left_shift(np.uint64(1), (bbc & 63).astype(np.uint64))
        cells = np.concatenate([part.cells[r], c[:, None].astype(part.cells.dtype)], axis=1)
        parts.append(_Labels(cells, bits, part.zh[r] ^ fr.zobrist[c], value, meet))
    if not parts:
        return _Labels(np.zeros((0, moves + 2), dtype=np.int32), lab.bits[:0], lab.zh[:0],
                       lab.value[:0], lab.meet[:0])
    return _Labels(*(np.concatenate([getattr(p, f) for p in parts])
                     for f in ("cells", "bits", "zh", "value", "meet")))


def _dedup(dm: DualMap, lab: _Labels, last: bool) -> np.ndarray:
    """Indices of the best label per cell set (and last cell when ``last``; chance: and
    claims or meeting bounds)."""
    if not len(lab):
        return np.zeros(0, dtype=int)
    extra = []
    if last:
        extra.append(lab.cells[:, -1:].astype(np.uint64))
    if dm.pen is not None:
        if last:
            extra.append(lab.meet.view(np.uint64))
        else:
            extra.append(pack_bits(lab.meet > dm.frame.rule.epsilon + CHANCE_TOL,
                                   dm.frame.rule.words))
    if extra:
        ex = np.concatenate(extra, axis=1)
        return _first_per_key(np.concatenate([lab.bits, ex], axis=1), _mix(lab.zh, ex), lab.value)
    return _first_per_key(lab.bits, lab.zh, lab.value)


def best_paths(dm: DualMap, threshold: float = -np.inf, keep_top: int | None = None,
               max_nodes: int | None = None, beam: int | None = None,
               decisions: CellDecisions | None = None) -> PricedPaths:
    """The robot's paths of reduced value >= ``threshold`` (see the module docstring).

    ``keep_top``: also raise the threshold to the ``keep_top``-th best value found (the
    result then holds the ``keep_top`` best paths at least); a beam pass of width
    ``4 * keep_top`` first gives a starting threshold.  ``max_nodes``: the work budget in
    labels; ``beam``: extend only the ``beam`` most promising labels per level (a
    heuristic: the result is then not complete); ``decisions``: only paths that obey
    them (see the module docstring).
    """
    rule = None if decisions is None or decisions.empty else _Rule(dm.frame, decisions)
    if keep_top and beam is None:
        probe = _search(dm, threshold, None, None, 4 * keep_top, rule)
        if len(probe) >= keep_top:
            v = float(probe.value[keep_top - 1])
            threshold = max(float(threshold), v - 1e-12 * (1.0 + abs(v)))
        out = _search(dm, threshold, keep_top, max_nodes, None, rule)
        return dataclasses.replace(out, nodes=out.nodes + probe.nodes)
    return _search(dm, threshold, keep_top, max_nodes, beam, rule)


class _Rule:
    """:class:`CellDecisions` in the search's terms: the open cells, the forced cells'
    box bits as a mask, and their window coordinates."""

    def __init__(self, fr: RobotFrame, d: CellDecisions) -> None:
        self.free = fr.free.copy()
        self.free[np.asarray(d.forbid, dtype=int)] = False
        force = np.asarray(d.force, dtype=int)
        self.need = np.zeros(fr.box_words, dtype=np.uint64)
        bb = fr.box_bit[force]
        if (bb < 0).any():  # a forced cell out of reach: no path obeys
            self.need = None
        else:
            one = np.left_shift(np.uint64(1), (bb & 63).astype(np.uint64))
            np.bitwise_or.at(self.need, bb >> 6, one)
        self.fx, self.fy = force // fr.width, force % fr.width
        self.width = fr.width
        self.bits = [np.left_shift(np.uint64(1), np.uint64(b & 63)) for b in bb]
        self.words = [int(b >> 6) for b in bb]

    def done(self, lab: _Labels) -> np.ndarray:
        """Labels whose cell set holds every forced cell."""
        if self.need is None:
            return np.zeros(len(lab), dtype=bool)
        return ((lab.bits & self.need[None, :]) == self.need[None, :]).all(axis=1)

    def reachable(self, lab: _Labels, moves: int, h: int) -> np.ndarray:
        """Labels (of ``moves`` moves) that can still scan every forced cell they lack."""
        if self.need is None:
            return np.zeros(len(lab), dtype=bool)
        ends = lab.cells[:, moves]
        ex, ey = ends // self.width, ends % self.width
        ok = np.ones(len(lab), dtype=bool)
        for x, y, w, b in zip(self.fx, self.fy, self.words, self.bits):
            have = (lab.bits[:, w] & b) != 0
            far = np.maximum(np.abs(ex - x), np.abs(ey - y)) > h - moves
            ok &= have | ~far
        return ok


def _search(dm: DualMap, threshold: float, keep_top: int | None, max_nodes: int | None,
            beam: int | None, rule: _Rule | None = None) -> PricedPaths:
    fr = dm.frame
    h = fr.horizon
    bits0 = np.zeros((1, fr.box_words), dtype=np.uint64)
    sb = int(fr.box_bit[fr.start])
    bits0[0, sb >> 6] = np.left_shift(np.uint64(1), np.uint64(sb & 63))
    v0 = fr.grade_weight * (-fr.c1 + fr.c2 * fr.rho[fr.start])
    n_meet = fr.rule.n if dm.pen is not None else 0
    lab = _Labels(np.array([[fr.start]], dtype=np.int32), bits0, fr.zobrist[[fr.start]],
                  np.array([v0]), np.zeros((1, n_meet)))
    thr = float(threshold)
    kept: list[_Labels] = []
    top = np.zeros(0)
    nodes, complete, unexplored = 1, beam is None, -np.inf
    for moves in range(h + 1):
        best = _dedup(dm, lab, last=False)
        if rule is not None:
            best = best[rule.done(lab.take(best))]
        if keep_top:
            top = np.concatenate([top, lab.value[best]])
            if len(top) > keep_top:
                top = np.partition(top, len(top) - keep_top)[len(top) - keep_top:]
            if len(top) >= keep_top:
                thr = max(thr, float(top.min()))
        kept.append(lab.take(best[lab.value[best] >= thr]))
        if moves == h:
            break
        reach = lab.value + dm.ext[moves][lab.cells[:, moves]]
        if rule is not None:
            reach = np.where(rule.reachable(lab, moves, h), reach, -np.inf)
        grow = np.flatnonzero(reach >= thr)
        if beam is not None and len(grow) > beam:
            grow = np.sort(grow[np.argsort(-reach[grow], kind="stable")[:beam]])
        if not grow.size:
            break
        lab = lab.take(grow)
        if max_nodes is not None and nodes + 8 * len(lab) > max_nodes:
            complete = False
            unexplored = float(np.max(reach[grow]))
            break
        lab = _expand(dm, lab, moves, None if rule is None else rule.free)
        nodes += len(lab)
        lab = lab.take(_dedup(dm, lab, last=True))
    width = h + 1
    cells, length, value = [], [], []
    for lv in kept:
        sel = lv.value >= thr
        n, m = int(sel.sum()), lv.cells.shape[1]
        pad = np.full((n, width), -1, dtype=np.int32)
        pad[:, :m] = lv.cells[sel]
        cells.append(pad)
        length.append(np.full(n, m, dtype=np.int32))
        value.append(lv.value[sel])
    value_all = np.concatenate(value)
    order = np.argsort(-value_all, kind="stable")
    return PricedPaths(np.concatenate(cells)[order], np.concatenate(length)[order],
                       value_all[order], thr, complete, unexplored, nodes)


def reduced_value_of(dm: DualMap, cells: np.ndarray) -> np.ndarray:
    """The reduced values of paths given as window-id rows (-1 padded), computed directly
    from the definition (the reference :func:`best_paths` is checked against)."""
    fr = dm.frame
    cells = np.asarray(cells)
    on = cells >= 0
    safe = np.where(on, cells, 0)
    h = cells.shape[1] - 1
    disc = fr.lam ** np.arange(h + 1)
    length = on.sum(axis=1)
    grade = -fr.c1 * length + fr.c2 * ((fr.rho[safe] * on) @ disc)
    scanned = on[:, 1:]
    add = (dm.add[safe[:, 1:]] * scanned).sum(axis=1)
    log_f = np.zeros((len(cells), fr.size))
    for j in range(1, h + 1):
        sel = np.flatnonzero(on[:, j])
        rows = fr.scan_log[cells[sel, j]]
        log_f[sel] += rows.toarray()
    cov = (-np.expm1(log_f)) @ dm.zeta
    value = fr.grade_weight * grade + add + cov
    if dm.pen is not None:
        meet = np.zeros((len(cells), fr.rule.n))
        for j in range(1, h + 1):
            sel = np.flatnonzero(on[:, j])
            meet[sel] += fr.pi[:, j, cells[sel, j]].T
        value = value - _penalty(dm, meet)
    return value
