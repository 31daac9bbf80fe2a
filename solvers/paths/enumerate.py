"""Per-robot enumeration of the paths with their exact stand-alone values: a branch and bound.

The columns (:mod:`~saropt.formulations.path_columns`) of robot i are found by a
level-by-level branch and bound over prefixes, vectorised over all prefixes of a
level:

- *de-duplication by cell set*: of all orders of one cell set with the same claims
  only the best-graded one is kept (only it can be in an optimum);
- *prefix dominance*: two prefixes with the same cell set and the same last cell
  (chance version: also the same meeting bounds) have the same completions with
  the same certainty and claims, so only the better-graded one is extended;
- *prefix bound*: a prefix whose value plus ``frame.ext`` (the most its completions
  can add, :mod:`~saropt.solvers.paths.frame`) is below the threshold is not
  extended, and paths whose value is below it are not kept;
- ``keep_top`` raises the threshold to the ``keep_top``-th best value found so far
  (every prefix is itself a path), which finds the best paths of a robot fast; a
  beam probe first sets a good starting threshold.

Work is counted in prefixes generated (``max_nodes``); the opt-in wall clock
(``clock.out_of_time()``) is checked between levels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from saropt.formulations.path_claims import CHANCE_TOL, pack_bits
from saropt.formulations.path_columns import RobotPaths
from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.paths.frame import RobotFrame, robot_frame
from saropt.solvers.paths.work import Clock

__all__ = ["enumerate_paths", "move_gains"]

_CHUNK = 4096  # prefixes expanded at once (bounds the memory of the sensing products)


def _first_per_key(keys: np.ndarray, hashes: np.ndarray, grade: np.ndarray) -> np.ndarray:
    """Indices of the best-graded row of every distinct row of ``keys`` (ties: first index).

    ``hashes`` is a 64-bit hash of each row; rows are grouped by it and every group
    is checked to hold one key only (exact grouping otherwise).
    """
    order = np.lexsort((-grade, hashes))  # (lexsort is stable: ties keep the index order)
    hs = hashes[order]
    new = np.empty(len(hs), dtype=bool)
    new[:1] = True
    new[1:] = hs[1:] != hs[:-1]
    group_first = order[np.maximum.accumulate(np.where(new, np.arange(len(hs)), 0))]
    if not np.array_equal(keys[order], keys[group_first]):  # a hash collision: group exactly
        order = np.argsort(-grade, kind="stable")
        k = np.ascontiguousarray(keys[order])
        view = k.view(np.dtype((np.void, k.dtype.itemsize * k.shape[1]))).ravel()
        _, first = np.unique(view, return_index=True)
        return np.sort(order[first])
    return np.sort(order[new])


def _mix(h: np.ndarray, words: np.ndarray) -> np.ndarray:
    """Hash of ``h`` combined with the rows of ``words`` (uint64, wrapping arithmetic)."""
    h = h.copy()
    for w in range(words.shape[1]):
        h ^= words[:, w] + np.uint64(0x9E3779B97F4A7C15) + (h << np.uint64(6)) + (h >> np.uint64(2))
        h *= np.uint64(0xBF58476D1CE4E5B9)
    return h


@dataclass
class _Level:
    cells: np.ndarray
    bits: np.ndarray
    zh: np.ndarray
    grade: np.ndarray
    gain: np.ndarray
    value: np.ndarray
    claims: np.ndarray
    meet: np.ndarray

    def take(self, idx: np.ndarray) -> _Level:
        return _Level(self.cells[idx], self.bits[idx], self.zh[idx], self.grade[idx],
                      self.gain[idx], self.value[idx], self.claims[idx], self.meet[idx])

    def __len__(self) -> int:
        return len(self.value)

    @staticmethod
    def concat(parts: list[_Level]) -> _Level:
        return _Level(*(np.concatenate([getattr(p, f) for p in parts])
                        for f in ("cells", "bits", "zh", "grade", "gain", "value", "claims",
                                  "meet")))


def _claims_of(fr: RobotFrame, lev: _Level) -> np.ndarray:
    """Claim masks of a level's paths (chance: from their meeting bounds)."""
    if not fr.rule.chance:
        return lev.claims
    return pack_bits(lev.meet > fr.rule.epsilon + CHANCE_TOL, fr.rule.words)


def move_gains(fr: RobotFrame, cells: np.ndarray, moves: int) -> np.ndarray:
    """``(n, 8)``: the certainty each of the 8 moves from the end of each prefix adds.

    ``cells`` are prefixes of ``moves`` moves (window ids, p_0 first); the gains are
    on the map already reduced by the prefix's own scans (eq. 1-3).
    """
    n = len(cells)
    ends = cells[:, moves]
    ex, ey = ends // fr.width, ends % fr.width
    span = 4 * fr.horizon + 1
    fac = np.ones((n, len(fr.patch)))
    for j in range(1, moves + 1):
        d = (ex - cells[:, j] // fr.width + 2 * fr.horizon) * span \
            + (ey - cells[:, j] % fr.width + 2 * fr.horizon)
        fac *= fr.shifted_sigma[d]
    fac *= fr.z_patch[ends]
    return fac @ fr.move_weight


def _expand(fr: RobotFrame, lev: _Level, moves: int) -> _Level:
    """All one-move extensions of the prefixes ``lev`` (each with ``moves`` moves)."""
    out = []
    j = moves + 1
    disc = fr.c2 * fr.lam ** j
    for lo in range(0, len(lev), _CHUNK):
        part = lev.take(np.arange(lo, min(lo + _CHUNK, len(lev))))
        ends = part.cells[:, moves]
        cand = ends[:, None] + fr.moves[None, :]
        ok = fr.free[cand]
        bb = fr.box_bit[cand]
        word = np.where(ok, bb >> 6, 0)
        bit = np.where(ok, bb & 63, 0).astype(np.uint64)
        seen = (np.take_along_axis(part.bits, word, axis=1) >> bit) & np.uint64(1)
        ok &= seen == 0
        r, d = np.nonzero(ok)
        if not r.size:
            continue
        c = cand[r, d]
        gain = part.gain[r] + move_gains(fr, part.cells, moves)[r, d]
        grade = part.grade[r] - fr.c1 + disc * fr.rho[c]
        bits = part.bits[r]
        bb = fr.box_bit[c]
        bits[np.arange(len(c)), bb >> 6] |= np.left_shift(np.uint64(1), (bb & 63).astype(np.uint64))
        claims = part.claims[r] | fr.victim_bits[c] if not fr.rule.chance else part.claims[r]
        meet = part.meet[r] + fr.pi[:, j, c].T if fr.rule.chance else part.meet[r]
        cells = np.concatenate([part.cells[r], c[:, None].astype(part.cells.dtype)], axis=1)
        out.append(_Level(cells, bits, part.zh[r] ^ fr.zobrist[c], grade, gain,
                          fr.grade_weight * grade + fr.w2 * gain, claims, meet))
    if not out:
        return _Level(np.zeros((0, moves + 2), dtype=np.int32), lev.bits[:0], lev.zh[:0],
                      lev.grade[:0], lev.gain[:0], lev.value[:0], lev.claims[:0], lev.meet[:0])
    return _Level.concat(out)


def enumerate_paths(problem: SupervisorProblem, robot: int, threshold: float = -np.inf,
                    keep_top: int | None = None, max_nodes: int | None = None,
                    frame: RobotFrame | None = None, dominance: bool = True,
                    beam: int | None = None, clock: Clock | None = None) -> RobotPaths:
    """Robot ``robot``'s paths of stand-alone value >= ``threshold`` (see the module docstring),
    sorted by value, best first.

    ``keep_top``: also raise the threshold to the ``keep_top``-th best value found;
    the result then holds (at least) the ``keep_top`` best paths.  ``max_nodes``:
    the work budget in generated prefixes (None: unlimited); when it would be
    exceeded the enumeration stops at a level boundary and reports an upper bound
    on what it did not explore.  ``dominance=False`` extends every prefix (for
    tests: the result must not change).  ``clock``: no further level is expanded
    once ``clock.out_of_time()`` (as when the budget runs out).

    ``beam``: extend only the ``beam`` most promising prefixes of each level (by
    value plus prefix bound).  The result is then a heuristic sample (``complete``
    False); with ``keep_top`` and no beam, a beam pass of width ``4 * keep_top``
    runs first and its ``keep_top``-th best value is the starting threshold (the
    best paths are found with far fewer prefixes).
    """
    fr = robot_frame(problem, robot) if frame is None else frame
    if not keep_top or beam is not None:
        return _enumerate(fr, threshold, keep_top, max_nodes, dominance, beam, clock)
    probe = _enumerate(fr, threshold, None, None, dominance, 4 * keep_top, clock)
    if len(probe) >= keep_top:  # (slack: the same path may round differently via another prefix)
        v = float(probe.value[keep_top - 1])
        threshold = max(float(threshold), v - 1e-12 * (1.0 + abs(v)))
    out = _enumerate(fr, threshold, keep_top, max_nodes, dominance, None, clock)
    return RobotPaths(out.frame, out.cells, out.length, out.grade, out.gain, out.value,
                      out.claims, out.threshold, out.complete, out.unexplored_bound,
                      out.nodes + probe.nodes)


def _root(fr: RobotFrame) -> _Level:
    """The level of the stay path (p_0 alone)."""
    start_bits = np.zeros((1, fr.box_words), dtype=np.uint64)
    sb = int(fr.box_bit[fr.start])
    start_bits[0, sb >> 6] = np.left_shift(np.uint64(1), np.uint64(sb & 63))
    g_start = -fr.c1 + fr.c2 * fr.rho[fr.start]
    return _Level(np.array([[fr.start]], dtype=np.int32), start_bits, fr.zobrist[[fr.start]],
                  np.array([g_start]),
                  np.zeros(1), np.array([fr.grade_weight * g_start]),
                  np.zeros((1, fr.rule.words), dtype=np.uint64),
                  np.zeros((1, fr.rule.n if fr.rule.chance else 0)))


def _distinct(fr: RobotFrame, lev: _Level) -> tuple[np.ndarray, np.ndarray]:
    """``(claims, best)``: the level's claim masks and its best-graded path of every cell
    set (and claims)."""
    claims = _claims_of(fr, lev)
    if fr.rule.chance:
        key, hashes = np.concatenate([lev.bits, claims], axis=1), _mix(lev.zh, claims)
    else:
        key, hashes = lev.bits, lev.zh
    best = _first_per_key(key, hashes, lev.grade) if len(lev) else np.zeros(0, dtype=int)
    return claims, best


def _dominant(fr: RobotFrame, lev: _Level) -> _Level:
    """The prefixes of a level not dominated by another (same cell set, last cell, meetings)."""
    extra = lev.cells[:, -1:].astype(np.uint64)
    if fr.rule.chance:
        extra = np.concatenate([extra, lev.meet.view(np.uint64)], axis=1)
    key = np.concatenate([lev.bits, extra], axis=1)
    return lev.take(_first_per_key(key, _mix(lev.zh, extra), lev.grade))


def _enumerate(fr: RobotFrame, threshold: float, keep_top: int | None, max_nodes: int | None,
               dominance: bool, beam: int | None, clock: Clock | None = None) -> RobotPaths:
    """The level-by-level branch and bound of :func:`enumerate_paths`."""
    h = fr.horizon
    lev = _root(fr)
    thr = float(threshold)
    kept: list[tuple[_Level, np.ndarray]] = []
    top: np.ndarray = np.zeros(0)
    nodes = 1
    complete = True
    unexplored = -np.inf
    for moves in range(h + 1):
        # keep this level's paths (de-duplicated by cell set and claims) above the threshold
        claims, best = _distinct(fr, lev)
        if keep_top:
            top = np.concatenate([top, lev.value[best]])
            if len(top) > keep_top:
                top = np.partition(top, len(top) - keep_top)[len(top) - keep_top:]
            if len(top) >= keep_top:
                thr = max(thr, float(top.min()))
        final = best[lev.value[best] >= thr]
        kept.append((lev.take(final), claims[final]))
        if moves == h:
            break
        # extend the prefixes that can still reach the threshold
        reach = lev.value + fr.ext[moves][lev.cells[:, moves]]
        grow = np.flatnonzero(reach >= thr)
        if beam is not None and len(grow) > beam:
            grow = np.sort(grow[np.argsort(-reach[grow], kind="stable")[:beam]])
            complete = False
        if not grow.size:
            break
        lev = lev.take(grow)
        late = clock is not None and clock.out_of_time()
        if late or (max_nodes is not None and nodes + 8 * len(lev) > max_nodes):
            complete = False
            unexplored = float(np.max(lev.value + fr.ext[moves][lev.cells[:, moves]]))
            break
        lev = _expand(fr, lev, moves)
        nodes += len(lev)
        if dominance and len(lev):
            lev = _dominant(fr, lev)
    return _collect(fr, kept, thr, complete, unexplored, nodes)


def _collect(fr: RobotFrame, kept: list[tuple[_Level, np.ndarray]], thr: float, complete: bool,
             unexplored: float, nodes: int) -> RobotPaths:
    """The kept paths of every level at or above the final threshold, sorted by value."""
    width = fr.horizon + 1
    cells, length, grade, gain, value, claims = [], [], [], [], [], []
    for lv, cl in kept:
        sel = lv.value >= thr
        n, m = int(sel.sum()), lv.cells.shape[1]
        pad = np.full((n, width), -1, dtype=np.int32)
        pad[:, :m] = lv.cells[sel]
        cells.append(pad)
        length.append(np.full(n, m, dtype=np.int32))
        grade.append(lv.grade[sel])
        gain.append(lv.gain[sel])
        value.append(lv.value[sel])
        claims.append(cl[sel])
    value_all = np.concatenate(value)
    order = np.argsort(-value_all, kind="stable")
    return RobotPaths(frame=fr, cells=np.concatenate(cells)[order],
                      length=np.concatenate(length)[order], grade=np.concatenate(grade)[order],
                      gain=np.concatenate(gain)[order], value=value_all[order],
                      claims=np.concatenate(claims)[order], threshold=thr, complete=complete,
                      unexplored_bound=unexplored, nodes=nodes)
