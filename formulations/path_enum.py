"""Per-robot enumeration of the supervisor's paths with their exact stand-alone values.

A path of robot i is simple, starts at p_0, has at most H 8-neighbour moves and
stays off known obstacles (constraints (12a), (12b), (12d)).  Its *stand-alone
value*

    a_i(P) = w1 * g(P) / G  +  w2 * sum_q z_q (1 - F_i(P)(q)),
    F_i(P)(q) = prod_{c in P after p_0} sigma_i(c, q)          (eq. 1-3)

is what J (objective (11), normalised as in
:mod:`~saropt.formulations.evaluator`) would be if robot i moved alone: its grade
(10) plus the certainty it adds.  ``1 - F_i(P)(q)`` is P's *detection probability*
at cell q, its sensing footprint.  The certainty part depends on P's cell set
alone and the claims on victims (constraint (12c)) on the cell set (hard) or on
which meeting bounds exceed epsilon (chance), so of all orders of one cell set
with the same claims only the best-graded one can be in an optimum: the
enumeration keeps exactly those (*de-duplication by cell set*).

The enumeration is a level-by-level branch and bound over prefixes, vectorised
over all prefixes of a level:

- *prefix dominance*: two prefixes with the same cell set and the same last cell
  (chance version: also the same meeting bounds) have the same completions with
  the same certainty and claims, so only the better-graded one is extended;
- *prefix bound*: a completion of a prefix with m moves adds, for each later
  index j, at most ``max(0, max_c w1/G (c2 lam^j rho(c) - c1) + w2 g_j(c))`` over
  the cells c within ``j - m`` moves of its last cell, where ``g_1(c)`` is the
  certainty one scan from c adds to the current map and, for j >= 2, ``g_j(c)``
  the most it adds after a scan from one of its free neighbours (the cell before
  it on the path; a scan never adds more after other scans); prefixes whose
  value plus this bound is below the threshold are not extended, and paths whose
  value is below it are not kept;
- ``keep_top`` raises the threshold to the ``keep_top``-th best value found so far
  (every prefix is itself a path), which finds the best paths of a robot fast.

Everything is computed in a robot-local window (:class:`RobotFrame`): the cells
within H moves of p_0 plus the sensor's reach, with z = 0 outside the grid.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.sparse as sp
from scipy.ndimage import maximum_filter
from saropt.formulations.evaluator import grade_scale
from saropt.formulations.path_claims import CHANCE_TOL, ClaimRule, claim_rule, pack_bits
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.victim_spread import NEIGHBOURS

from saropt.world.sensor import stencil

__all__ = [
    "RobotFrame",
    "RobotPaths",
    "columns_of",
    "concat_columns",
    "enumerate_paths",
    "move_gains",
    "robot_frame",
]

_CHUNK = 4096  # prefixes expanded at once (bounds the memory of the sensing products)


@dataclass(frozen=True, eq=False)
class RobotFrame:
    """Robot ``robot``'s local window and the maps on it (flat window ids ``w``).

    Window cell ``w = (x - origin[0]) * width + (y - origin[1])``; ``start`` is
    p_0's id; ``free`` marks cells inside the grid and off known obstacles;
    ``z``, ``rho`` the scan uncertainty and the robot's priority (0 outside the
    grid); ``cell_of`` the global flat id ``x * Ly + y`` (-1 outside the grid);
    ``box_bit`` a cell's bit in the visited-set bitmask (-1 farther than H from
    p_0); ``moves`` the flat offsets of the 8 moves; ``offsets``, ``sigma``,
    ``log_sigma``, ``weight = 1 - sigma`` the sensor stencil (eq. 3); ``g0`` the
    certainty one scan from each cell adds to the current map, ``g1`` the most it
    adds right after a scan from one of the cell's free neighbours; ``victim_bits``
    ``(W, words)`` the relevant victims whose cell each window cell is (hard
    version); ``pi`` ``(R, H + 1, W)`` their distributions on the window (chance).

    The gains of all 8 moves from a prefix ending at e are computed on the *patch*
    of e (offsets ``u`` with ``|u| <= half + 1``, flat ``patch``):
    ``shifted_sigma[d, u]`` is sigma_i at 2-D offset ``u + d`` from a scan
    (``d = e - c`` for a scanned cell c, ``|d| <= 2H``, 1 outside the stencil), so
    the prefix's product F on the patch is a product of rows; ``z_patch[e]`` is z
    on e's patch and ``move_weight[u, k] = 1 - sigma_i(u - move_k)``, so that
    ``(F * z_patch[e]) @ move_weight`` are the 8 gains.  ``zobrist`` are random
    64-bit keys of the cells (a cell set's key is the XOR of its cells' keys).
    ``scan_log`` ``(W, W)`` sparse: row c is ``log sigma_i`` of a scan from c on every
    cell (box cells only), so that ``log F_i(P)`` is a sum of rows.  ``ext[m, w]``
    is the prefix bound: the most a path with m moves ending at w can still gain.
    """

    robot: int
    horizon: int
    origin: tuple[int, int]
    width: int
    start: int
    free: np.ndarray
    z: np.ndarray
    rho: np.ndarray
    cell_of: np.ndarray
    box_bit: np.ndarray
    box_words: int
    moves: np.ndarray
    offsets: np.ndarray
    sigma: np.ndarray
    log_sigma: np.ndarray
    weight: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    rule: ClaimRule
    victim_bits: np.ndarray
    pi: np.ndarray | None
    patch: np.ndarray
    shifted_sigma: np.ndarray
    move_weight: np.ndarray
    z_patch: np.ndarray
    zobrist: np.ndarray
    scan_log: sp.csr_matrix
    ext: np.ndarray
    grade_weight: float
    w2: float
    c1: float
    c2: float
    lam: float

    @property
    def size(self) -> int:
        return self.width * self.width

    def xy(self, w: np.ndarray) -> np.ndarray:
        """Global ``(x, y)`` cells of window ids ``w`` (any shape, trailing axis 2)."""
        w = np.asarray(w)
        return np.stack([w // self.width + self.origin[0], w % self.width + self.origin[1]],
                        axis=-1)

    def window_ids(self, cells: np.ndarray) -> np.ndarray:
        """Window ids of global ``(x, y)`` cells (which must lie in the window)."""
        cells = np.asarray(cells, dtype=int).reshape(-1, 2)
        return (cells[:, 0] - self.origin[0]) * self.width + cells[:, 1] - self.origin[1]


@dataclass(frozen=True, eq=False)
class _SensorTables:
    """What a frame needs of one sensor at one horizon (see :class:`RobotFrame`);
    ``after_weight[s, k]`` is ``(1 - sigma(s)) sigma(s - move_k)``, the weight of a
    stencil cell in a scan's gain right after a scan one move ``k`` away."""

    moves: np.ndarray
    offsets: np.ndarray
    sigma: np.ndarray
    log_sigma: np.ndarray
    weight: np.ndarray
    after_weight: np.ndarray
    patch: np.ndarray
    shifted_sigma: np.ndarray
    move_weight: np.ndarray


@lru_cache(maxsize=32)
def _sensor_tables(radius: float, eta: float, h: int) -> _SensorTables:
    """The sensor tables of a (radius, eta) sensor at horizon ``h`` (cached)."""
    st = stencil(radius, eta)
    margin = max(st.half, 1)
    width = 2 * (h + margin) + 1
    moves = (NEIGHBOURS[:, 0] * width + NEIGHBOURS[:, 1]).astype(np.int64)
    offsets = (st.dx * width + st.dy).astype(np.int64)
    sigma = np.array(st.sigma, dtype=float)
    weight = 1.0 - sigma
    pr = st.half + 1
    pax = np.arange(-pr, pr + 1)
    pux, puy = np.meshgrid(pax, pax, indexing="ij")
    pux, puy = pux.ravel(), puy.ravel()
    patch = (pux * width + puy).astype(np.int64)
    c0 = 2 * h + pr + 1
    sig2d = np.ones((2 * c0 + 1,) * 2)
    sig2d[st.dx + c0, st.dy + c0] = st.sigma
    after_weight = np.stack([weight * sig2d[st.dx - mx + c0, st.dy - my + c0]
                             for mx, my in NEIGHBOURS], axis=1)
    dax = np.arange(-2 * h, 2 * h + 1)
    ddx, ddy = np.meshgrid(dax, dax, indexing="ij")
    shifted_sigma = sig2d[(ddx.ravel()[:, None] + pux[None, :]) + c0,
                          (ddy.ravel()[:, None] + puy[None, :]) + c0]
    full_w = np.zeros_like(sig2d)
    full_w[st.dx + c0, st.dy + c0] = weight
    move_weight = np.stack([full_w[pux - mx + c0, puy - my + c0] for mx, my in NEIGHBOURS], axis=1)
    out = _SensorTables(moves, offsets, sigma, np.log(sigma), weight, after_weight, patch,
                        shifted_sigma, move_weight)
    for a in (moves, offsets, sigma, out.log_sigma, weight, after_weight, patch, shifted_sigma,
              move_weight):
        a.setflags(write=False)
    return out


def robot_frame(problem: SupervisorProblem, robot: int, rule: ClaimRule | None = None) -> RobotFrame:
    """Robot ``robot``'s :class:`RobotFrame` (``rule`` defaults to :func:`claim_rule`)."""
    rule = claim_rule(problem) if rule is None else rule
    h = int(problem.horizon)
    st = stencil(float(problem.radius[robot]), float(problem.eta[robot]))
    margin = max(st.half, 1)
    width = 2 * (h + margin) + 1
    sx, sy = (int(v) for v in problem.starts[robot])
    ox, oy = sx - h - margin, sy - h - margin
    lx, ly = problem.shape
    gx = np.arange(width)[:, None] + ox
    gy = np.arange(width)[None, :] + oy
    inside = (gx >= 0) & (gx < lx) & (gy >= 0) & (gy < ly)
    cx, cy = np.clip(gx, 0, lx - 1), np.clip(gy, 0, ly - 1)
    cx, cy = np.broadcast_to(cx, inside.shape), np.broadcast_to(cy, inside.shape)
    free = inside & ~problem.obstacles[cx, cy]
    z = np.where(inside, problem.z[cx, cy], 0.0).ravel()
    rho = np.where(inside, problem.priority[robot][cx, cy], 0.0).ravel()
    cell_of = np.where(inside, cx * ly + cy, -1).ravel()
    bx, by = gx - sx + h, gy - sy + h
    in_box = (bx >= 0) & (bx <= 2 * h) & (by >= 0) & (by <= 2 * h)
    box_bit = np.where(in_box, bx * (2 * h + 1) + by, -1).ravel()
    box_words = -(-((2 * h + 1) ** 2) // 64)
    tab = _sensor_tables(float(problem.radius[robot]), float(problem.eta[robot]), h)
    moves, offsets, sigma, weight = tab.moves, tab.offsets, tab.sigma, tab.weight
    size = width * width
    # certainty one scan adds at each box cell, and the most it adds after a neighbour's scan
    g0 = np.zeros(size)
    interior = np.flatnonzero(box_bit >= 0)
    zs = z[interior[:, None] + offsets[None, :]]
    g0[interior] = zs @ weight
    after = zs @ tab.after_weight  # (cells, 8): gain after a scan from each neighbour
    nb_free = free.ravel()[interior[:, None] + moves[None, :]]
    best1 = np.where(nb_free, after, -np.inf).max(axis=1)
    g1 = np.zeros(size)
    g1[interior] = np.where(np.isfinite(best1), best1, 0.0)
    victim_bits = np.zeros((size, rule.words), dtype=np.uint64)
    pi = None
    if rule.n:
        if rule.chance:
            pi = np.zeros((rule.n, h + 1, size))
            flat_in = np.flatnonzero(inside.ravel())
            pi[:, :, flat_in] = rule.pi.reshape(rule.n, h + 1, -1)[:, :, cell_of[flat_in]]
        else:
            wx, wy = rule.cells[:, 0] - ox, rule.cells[:, 1] - oy
            ok = (wx >= 0) & (wx < width) & (wy >= 0) & (wy < width)
            bits = np.zeros((size, rule.n), dtype=bool)
            bits[(wx * width + wy)[ok], np.flatnonzero(ok)] = True
            victim_bits = pack_bits(bits, rule.words)
    patch, shifted_sigma, move_weight = tab.patch, tab.shifted_sigma, tab.move_weight
    z_patch = np.zeros((size, len(patch)))
    inner = np.flatnonzero(((np.abs(bx - h) < h) & (np.abs(by - h) < h)).ravel())
    z_patch[inner] = z[inner[:, None] + patch[None, :]]
    zobrist = np.random.default_rng(0x5A5A).integers(0, 2 ** 63, size, dtype=np.int64).astype(
        np.uint64) * np.uint64(2) + np.uint64(1)
    grade_weight = problem.w1 / grade_scale(problem)
    ext = _extension_bounds(h, width, free.ravel() & (box_bit >= 0), rho, g0, g1, grade_weight,
                            float(problem.w2), float(problem.c1), float(problem.c2),
                            float(problem.lam))
    box = np.flatnonzero(box_bit >= 0)
    keep = tab.log_sigma != 0.0
    scan_log = sp.csr_matrix(
        (np.tile(tab.log_sigma[keep], len(box)),
         (np.repeat(box, int(keep.sum())), (box[:, None] + offsets[keep][None, :]).ravel())),
        shape=(size, size))
    for a in (free, z, rho, cell_of, box_bit, moves, offsets, sigma, weight, g0, g1, victim_bits,
              patch, shifted_sigma, move_weight, z_patch, zobrist, ext):
        a.setflags(write=False)
    return RobotFrame(
        robot=robot, horizon=h, origin=(ox, oy), width=width, start=int((sx - ox) * width + sy - oy),
        free=free.ravel(), z=z, rho=rho, cell_of=cell_of, box_bit=box_bit, box_words=box_words,
        moves=moves, offsets=offsets, sigma=sigma, log_sigma=tab.log_sigma, weight=weight, g0=g0, g1=g1,
        rule=rule, victim_bits=victim_bits, pi=pi, patch=patch, shifted_sigma=shifted_sigma,
        move_weight=move_weight, z_patch=z_patch, zobrist=zobrist, scan_log=scan_log,
        ext=ext, grade_weight=grade_weight,
        w2=float(problem.w2), c1=float(problem.c1), c2=float(problem.c2), lam=float(problem.lam))


@dataclass(frozen=True, eq=False)
class RobotPaths:
    """Robot ``frame.robot``'s paths: sorted by stand-alone value, best first, as
    :func:`enumerate_paths` returns them (:func:`columns_of` and :func:`concat_columns`
    keep the order given).

    ``cells`` ``(n, H + 1)`` window ids, padded with -1 after ``length`` cells;
    ``grade`` (10), ``gain`` the certainty the path adds alone, ``value`` a_i(P);
    ``claims`` ``(n, words)`` the relevant victims claimed (:mod:`path_claims`).

    Completeness: every path of the robot whose stand-alone value is at least
    ``threshold`` is here, up to de-duplication by cell set (its best-graded order
    is), unless ``complete`` is False -- the work budget stopped the enumeration;
    then no path outside the list has a value above ``unexplored_bound``.
    ``nodes`` counts the prefixes generated (the work).
    """

    frame: RobotFrame
    cells: np.ndarray
    length: np.ndarray
    grade: np.ndarray
    gain: np.ndarray
    value: np.ndarray
    claims: np.ndarray
    threshold: float
    complete: bool
    unexplored_bound: float
    nodes: int

    def __len__(self) -> int:
        return len(self.value)

    @property
    def best_value(self) -> float:
        """The largest stand-alone value present (-inf if none)."""
        return float(self.value[0]) if len(self.value) else -np.inf

    @property
    def value_bound(self) -> float:
        """An upper bound on the stand-alone value of any path of the robot (paths not
        listed are below the threshold or, when incomplete, the unexplored bound)."""
        below = self.threshold if not len(self.value) else -np.inf
        return max(self.best_value, self.unexplored_bound, below)

    def path(self, k: int) -> np.ndarray:
        """Path ``k`` as global ``(l, 2)`` cells."""
        return self.frame.xy(self.cells[k, : self.length[k]])

    def scans(self, idx: np.ndarray) -> sp.csr_matrix:
        """``(len(idx), W)`` 0/1: the cells paths ``idx`` scan from (after p_0)."""
        cells = self.cells[np.asarray(idx, dtype=int), 1:]
        on = cells >= 0
        rows = np.nonzero(on)[0]
        return sp.csr_matrix((np.ones(len(rows)), (rows, cells[on])),
                             shape=(len(cells), self.frame.size))

    def log_factors(self, idx: np.ndarray, on: np.ndarray | None = None) -> np.ndarray:
        """``log F_i(P)`` for paths ``idx`` over the window (or its cells ``on``)."""
        table = self.frame.scan_log if on is None else self.frame.scan_log[:, on]
        return np.asarray((self.scans(idx) @ table).todense())

    def factors(self, idx: np.ndarray, on: np.ndarray | None = None) -> np.ndarray:
        """``F_i(P)`` (eq. 2 for this robot alone) for paths ``idx`` over the window (or ``on``)."""
        return np.exp(self.log_factors(idx, on))

    def footprints(self, idx: np.ndarray, on: np.ndarray | None = None) -> np.ndarray:
        """Detection probabilities ``1 - F_i(P)`` for paths ``idx`` over the window (or ``on``)."""
        return -np.expm1(self.log_factors(idx, on))

    def subset(self, keep: np.ndarray) -> RobotPaths:
        """The paths ``keep`` (indices, in the order given)."""
        keep = np.asarray(keep, dtype=int)
        return RobotPaths(self.frame, self.cells[keep], self.length[keep], self.grade[keep],
                          self.gain[keep], self.value[keep], self.claims[keep], self.threshold,
                          self.complete, self.unexplored_bound, self.nodes)


def _products(fr: RobotFrame, cells: np.ndarray) -> np.ndarray:
    """``F_i(P)`` over the window for paths given as window-id rows (-1 padded)."""
    n = len(cells)
    out = np.ones((n, fr.size))
    flat = out.ravel()
    rows = np.arange(n)[:, None] * fr.size
    for j in range(1, cells.shape[1]):
        on = np.flatnonzero(cells[:, j] >= 0)
        if not on.size:
            break
        pos = rows[on] + cells[on, j][:, None] + fr.offsets[None, :]
        flat[pos] *= fr.sigma
    return out


def _extension_bounds(h: int, width: int, ok: np.ndarray, rho: np.ndarray, g0: np.ndarray,
                      g1: np.ndarray, grade_weight: float, w2: float, c1: float, c2: float,
                      lam: float) -> np.ndarray:
    """``ext[m, w]``: most a path with m moves ending at w can gain by further moves."""
    shape = (width, width)
    ext = np.zeros((h + 1, width * width))
    for j in range(1, h + 1):
        val = grade_weight * (c2 * lam ** j * rho - c1) + w2 * (g0 if j == 1 else g1)
        cur = np.where(ok, val, -np.inf).reshape(shape)
        for t in range(1, j + 1):  # max within t moves: t times the 3 x 3 max filter
            cur = maximum_filter(cur, size=3, mode="constant", cval=-np.inf)
            m = j - t
            ext[m] += np.maximum(cur.ravel(), 0.0)
    return ext


def _first_per_key(keys: np.ndarray, hashes: np.ndarray, grade: np.ndarray) -> np.ndarray:
    """Indices of the best-graded row of every distinct row of ``keys`` (ties: first index).

    ``hashes`` is a 64-bit hash of each row; rows are grouped by it and every group
    is checked to hold one key only (exact grouping otherwise).
    """
    order = np.lexsort((np.arange(len(grade)), -grade, hashes))
    hs = hashes[order]
    new = np.empty(len(hs), dtype=bool)
    new[:1] = True
    new[1:] = hs[1:] != hs[:-1]
    group_first = order[np.maximum.accumulate(np.where(new, np.arange(len(hs)), 0))]
    if not np.array_equal(keys[order], keys[group_first]):  # a hash collision: group exactly
        order = np.lexsort((np.arange(len(grade)), -grade))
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
                    beam: int | None = None, deadline: float | None = None) -> RobotPaths:
    """Robot ``robot``'s paths of stand-alone value >= ``threshold`` (see the module docstring).

    ``keep_top``: also raise the threshold to the ``keep_top``-th best value found;
    the result then holds (at least) the ``keep_top`` best paths.  ``max_nodes``:
    the work budget in generated prefixes (None: unlimited); when it would be
    exceeded the enumeration stops at a level boundary and reports an upper bound
    on what it did not explore.  ``dominance=False`` extends every prefix (for
    tests: the result must not change).  ``deadline``: a ``time.perf_counter()``
    instant after which no further level is expanded (as when the budget runs out).

    ``beam``: extend only the ``beam`` most promising prefixes of each level (by
    value plus prefix bound).  The result is then a heuristic sample (``complete``
    False); with ``keep_top`` and no beam, a beam pass of width ``4 * keep_top``
    runs first and its ``keep_top``-th best value is the starting threshold (the
    best paths are found with far fewer prefixes).
    """
    fr = robot_frame(problem, robot) if frame is None else frame
    if not keep_top or beam is not None:
        return _enumerate(fr, threshold, keep_top, max_nodes, dominance, beam, deadline)
    probe = _enumerate(fr, threshold, None, None, dominance, 4 * keep_top, deadline)
    if len(probe) >= keep_top:  # (slack: the same path may round differently via another prefix)
        v = float(probe.value[keep_top - 1])
        threshold = max(float(threshold), v - 1e-12 * (1.0 + abs(v)))
    out = _enumerate(fr, threshold, keep_top, max_nodes, dominance, None, deadline)
    return RobotPaths(out.frame, out.cells, out.length, out.grade, out.gain, out.value,
                      out.claims, out.threshold, out.complete, out.unexplored_bound,
                      out.nodes + probe.nodes)


def _enumerate(fr: RobotFrame, threshold: float, keep_top: int | None, max_nodes: int | None,
               dominance: bool, beam: int | None, deadline: float | None = None) -> RobotPaths:
    """The level-by-level branch and bound of :func:`enumerate_paths`."""
    h = fr.horizon
    ext = fr.ext
    nbw = fr.box_words
    n_rel = fr.rule.n
    start_bits = np.zeros((1, nbw), dtype=np.uint64)
    sb = int(fr.box_bit[fr.start])
    start_bits[0, sb >> 6] = np.left_shift(np.uint64(1), np.uint64(sb & 63))
    g_start = -fr.c1 + fr.c2 * fr.rho[fr.start]
    lev = _Level(np.array([[fr.start]], dtype=np.int32), start_bits, fr.zobrist[[fr.start]],
                 np.array([g_start]),
                 np.zeros(1), np.array([fr.grade_weight * g_start]),
                 np.zeros((1, fr.rule.words), dtype=np.uint64),
                 np.zeros((1, n_rel if fr.rule.chance else 0)))
    thr = float(threshold)
    kept: list[tuple[_Level, np.ndarray]] = []
    top: np.ndarray = np.zeros(0)
    nodes = 1
    complete = True
    unexplored = -np.inf
    for moves in range(h + 1):
        # keep this level's paths (de-duplicated by cell set and claims) above the threshold
        claims = _claims_of(fr, lev)
        if fr.rule.chance:
            key, hashes = np.concatenate([lev.bits, claims], axis=1), _mix(lev.zh, claims)
        else:
            key, hashes = lev.bits, lev.zh
        best = _first_per_key(key, hashes, lev.grade) if len(lev) else np.zeros(0, dtype=int)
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
        reach = lev.value + ext[moves][lev.cells[:, moves]]
        grow = np.flatnonzero(reach >= thr)
        if beam is not None and len(grow) > beam:
            grow = np.sort(grow[np.argsort(-reach[grow], kind="stable")[:beam]])
            complete = False
        if not grow.size:
            break
        lev = lev.take(grow)
        late = deadline is not None and time.perf_counter() >= deadline
        if late or (max_nodes is not None and nodes + 8 * len(lev) > max_nodes):
            complete = False
            unexplored = float(np.max(lev.value + ext[moves][lev.cells[:, moves]]))
            break
        lev = _expand(fr, lev, moves)
        nodes += len(lev)
        if dominance and len(lev):
            extra = lev.cells[:, -1:].astype(np.uint64)
            if fr.rule.chance:
                extra = np.concatenate([extra, lev.meet.view(np.uint64)], axis=1)
            key = np.concatenate([lev.bits, extra], axis=1)
            lev = lev.take(_first_per_key(key, _mix(lev.zh, extra), lev.grade))
    # the final threshold applies to every level (keep_top may have raised it)
    width = h + 1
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


def columns_of(frame: RobotFrame, paths: list[np.ndarray]) -> RobotPaths:
    """Given paths of robot ``frame.robot`` (global ``(l, 2)`` cells, legal, at most H moves)
    as a :class:`RobotPaths` in the given order, with their grades, gains, values and claims."""
    fr = frame
    h = fr.horizon
    n = len(paths)
    cells = np.full((n, h + 1), -1, dtype=np.int32)
    length = np.zeros(n, dtype=np.int32)
    for k, p in enumerate(paths):
        w = fr.window_ids(p)
        if len(w) > h + 1 or (fr.box_bit[w] < 0).any():
            raise ValueError(f"path {k} of robot {fr.robot} is not within {h} moves of its start")
        cells[k, : len(w)] = w
        length[k] = len(w)
    on = cells >= 0
    safe = np.where(on, cells, 0)
    disc = fr.lam ** np.arange(h + 1)
    grade = -fr.c1 * length + fr.c2 * ((fr.rho[safe] * on) @ disc)
    gain = (1.0 - _products(fr, cells)) @ fr.z
    claims = np.zeros((n, fr.rule.words), dtype=np.uint64)
    if fr.rule.n:
        if fr.rule.chance:
            meet = np.zeros((n, fr.rule.n))
            for j in range(1, h + 1):
                sel = np.flatnonzero(on[:, j])
                meet[sel] += fr.pi[:, j, cells[sel, j]].T
            claims = pack_bits(meet > fr.rule.epsilon + CHANCE_TOL, fr.rule.words)
        else:
            for j in range(1, h + 1):
                sel = np.flatnonzero(on[:, j])
                claims[sel] |= fr.victim_bits[cells[sel, j]]
    return RobotPaths(frame=fr, cells=cells, length=length, grade=grade, gain=gain,
                      value=fr.grade_weight * grade + fr.w2 * gain, claims=claims,
                      threshold=-np.inf, complete=False, unexplored_bound=np.inf, nodes=0)


def concat_columns(parts: list[RobotPaths]) -> RobotPaths:
    """The columns of ``parts`` (of one robot) one after the other, in that order.

    The result is complete only as far as its first part is (its threshold and
    unexplored bound are the first part's).
    """
    head = parts[0]
    return RobotPaths(frame=head.frame,
                      cells=np.concatenate([p.cells for p in parts]),
                      length=np.concatenate([p.length for p in parts]),
                      grade=np.concatenate([p.grade for p in parts]),
                      gain=np.concatenate([p.gain for p in parts]),
                      value=np.concatenate([p.value for p in parts]),
                      claims=np.concatenate([p.claims for p in parts]),
                      threshold=head.threshold, complete=head.complete,
                      unexplored_bound=head.unexplored_bound, nodes=sum(p.nodes for p in parts))
