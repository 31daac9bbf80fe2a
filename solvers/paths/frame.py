"""A robot's window with the tables the path enumeration needs (the search state of a robot).

:class:`RobotFrame` is the column model's :class:`~saropt.formulations.path_columns.RobotWindow`
plus what the branch and bound of :mod:`~saropt.solvers.paths.enumerate` and the
response bounds of :mod:`~saropt.solvers.paths.fixing` read:

- ``box_words``: 64-bit words of a visited-set bitmask (one bit per box cell);
- ``moves``: the flat offsets of the 8 moves;
- ``g0``: the certainty one scan from each cell adds to the current map; ``g1``: the
  most it adds right after a scan from one of the cell's free neighbours;
- the *patch* of a cell e (offsets ``u`` with ``|u| <= half + 1``, flat ``patch``),
  on which the gains of all 8 moves from a prefix ending at e are computed:
  ``shifted_sigma[d, u]`` is sigma_i at 2-D offset ``u + d`` from a scan (``d = e - c``
  for a scanned cell c, ``|d| <= 2H``, 1 outside the stencil), so the prefix's product
  F on the patch is a product of rows; ``z_patch[e]`` is z on e's patch and
  ``move_weight[u, k] = 1 - sigma_i(u - move_k)``, so that ``(F * z_patch[e]) @
  move_weight`` are the 8 gains;
- ``zobrist``: random 64-bit keys of the cells (a cell set's key is the XOR of its
  cells' keys);
- ``ext[m, w]``: the prefix bound, the most a path with m moves ending at w can
  still gain.  With ``s_j(c) = w1/G (c2 lam^j rho(c) - c1) + w2 g_j(c)`` (``g_1 = g0``,
  ``g_j = g1`` for j >= 2; a scan never adds more after other scans) the most index j
  can add at cell c, ``ext`` is the best walk of the moves left (any number of them,
  revisits allowed, which only loosens it): ``ext[H, w] = 0`` and ``ext[m, w] = max(0,
  max_{w' one move from w} s_{m+1}(w') + ext[m+1, w'])`` over the free box cells w'.
  It is at most the sum over j of the best ``s_j`` within ``j - m`` moves of w
  (the per-index bound), since a walk's j-th cell is one of those.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.ndimage import maximum_filter
from saropt.formulations.path_claims import ClaimRule
from saropt.formulations.path_columns import RobotWindow, robot_window
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.victim_spread import NEIGHBOURS

from saropt.world.sensor import stencil

__all__ = ["RobotFrame", "ScanTable", "robot_frame"]

_ROWS_CHUNK = 1 << 15  # entries of the footprint rows summed at once (cache-sized)


@dataclass(frozen=True, eq=False)
class RobotFrame(RobotWindow):
    """A :class:`RobotWindow` with the enumeration's tables (see the module docstring)."""

    box_words: int
    moves: np.ndarray
    g0: np.ndarray
    g1: np.ndarray
    patch: np.ndarray
    shifted_sigma: np.ndarray
    move_weight: np.ndarray
    z_patch: np.ndarray
    zobrist: np.ndarray
    ext: np.ndarray


@dataclass(frozen=True, eq=False)
class _SensorTables:
    """What a frame needs of one sensor at one horizon (see the module docstring);
    ``after_weight[s, k]`` is ``(1 - sigma(s)) sigma(s - move_k)``, the weight of a
    stencil cell in a scan's gain right after a scan one move ``k`` away."""

    moves: np.ndarray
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
    weight = 1.0 - np.array(st.sigma, dtype=float)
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
    out = _SensorTables(moves, after_weight, patch, shifted_sigma, move_weight)
    for a in (moves, after_weight, patch, shifted_sigma, move_weight):
        a.setflags(write=False)
    return out


_MOVES_AROUND = np.ones((3, 3), dtype=bool)
_MOVES_AROUND[1, 1] = False  # the 8 moves (no staying: a path never revisits a cell)


def _extension_bounds(h: int, width: int, ok: np.ndarray, rho: np.ndarray, g0: np.ndarray,
                      g1: np.ndarray, grade_weight: float, w2: float, c1: float, c2: float,
                      lam: float) -> np.ndarray:
    """``ext[m, w]``: most a path with m moves ending at w can gain by further moves (the
    best walk of the module docstring, by dynamic programming from the last index)."""
    shape = (width, width)
    ext = np.zeros((h + 1, width * width))
    for m in range(h - 1, -1, -1):
        j = m + 1
        val = grade_weight * (c2 * lam ** j * rho - c1) + w2 * (g0 if j == 1 else g1)
        step = np.where(ok, val + ext[j], -np.inf).reshape(shape)
        best = maximum_filter(step, footprint=_MOVES_AROUND, mode="constant", cval=-np.inf)
        ext[m] = np.maximum(best.ravel(), 0.0)
    return ext


def _scan_gains(win: RobotWindow, tab: _SensorTables) -> tuple[np.ndarray, np.ndarray]:
    """``(g0, g1)`` of a window (see the module docstring)."""
    g0 = np.zeros(win.size)
    interior = np.flatnonzero(win.box_bit >= 0)
    zs = win.z[interior[:, None] + win.offsets[None, :]]
    g0[interior] = zs @ win.weight
    after = zs @ tab.after_weight  # (cells, 8): gain after a scan from each neighbour
    nb_free = win.free[interior[:, None] + tab.moves[None, :]]
    best1 = np.where(nb_free, after, -np.inf).max(axis=1)
    g1 = np.zeros(win.size)
    g1[interior] = np.where(np.isfinite(best1), best1, 0.0)
    return g0, g1


def robot_frame(problem: SupervisorProblem, robot: int, rule: ClaimRule | None = None) -> RobotFrame:
    """Robot ``robot``'s :class:`RobotFrame` (``rule`` defaults to the problem's claim rule)."""
    win = robot_window(problem, robot, rule)
    h = win.horizon
    tab = _sensor_tables(float(problem.radius[robot]), float(problem.eta[robot]), h)
    g0, g1 = _scan_gains(win, tab)
    size = win.size
    idx = np.arange(size)
    bx, by = idx // win.width - win.margin, idx % win.width - win.margin
    z_patch = np.zeros((size, len(tab.patch)))
    inner = np.flatnonzero((np.abs(bx - h) < h) & (np.abs(by - h) < h))
    z_patch[inner] = win.z[inner[:, None] + tab.patch[None, :]]
    zobrist = np.random.default_rng(0x5A5A).integers(0, 2 ** 63, size, dtype=np.int64).astype(
        np.uint64) * np.uint64(2) + np.uint64(1)
    ext = _extension_bounds(h, win.width, win.free & (win.box_bit >= 0), win.rho, g0, g1,
                            win.grade_weight, win.w2, win.c1, win.c2, win.lam)
    for a in (g0, g1, z_patch, zobrist, ext):
        a.setflags(write=False)
    base = {f.name: getattr(win, f.name) for f in dataclasses.fields(RobotWindow)}
    return RobotFrame(**base, box_words=-(-((2 * h + 1) ** 2) // 64), moves=tab.moves,
                      g0=g0, g1=g1, patch=tab.patch, shifted_sigma=tab.shifted_sigma,
                      move_weight=tab.move_weight, z_patch=z_patch, zobrist=zobrist, ext=ext)


class ScanTable:
    """A frame's scan table on some of its cells ``on``: footprints of paths on those cells.

    ``log F`` on the cells ``on`` is a sum of rows of the frame's ``scan_log`` (one per
    scanned cell), so a block of paths costs one gather-and-add per move; the rows are
    ``(1 - F) * scale``.
    """

    def __init__(self, frame: RobotFrame, on: np.ndarray, scale: np.ndarray | None = None) -> None:
        table = frame.scan_log[:, on].toarray()
        self.table = np.vstack([table, np.zeros((1, len(on)))])  # row W: the -1 padding
        self.pad = frame.size
        self.scale = np.ones(len(on)) if scale is None else scale

    def fill(self, cells: np.ndarray, out: np.ndarray) -> np.ndarray:
        """The rows of the paths scanning ``cells`` (window ids after p_0, -1 padded) into
        ``out``; returns ``out``."""
        cells = np.where(cells >= 0, cells, self.pad)
        width = self.table.shape[1]
        step = max(1, _ROWS_CHUNK // max(width, 1))  # rows that stay in cache
        acc = np.empty((min(step, len(cells)), width))
        tmp = np.empty_like(acc)
        for r in range(0, len(cells), step):
            c = cells[r:r + step]
            a, t = acc[:len(c)], tmp[:len(c)]
            if c.shape[1]:
                np.take(self.table, c[:, 0], axis=0, out=a)
            else:
                a.fill(0.0)
            for j in range(1, c.shape[1]):
                np.take(self.table, c[:, j], axis=0, out=t)
                a += t
            np.expm1(a, out=a)
            np.negative(a, out=a)
            np.multiply(a, self.scale, out=out[r:r + len(c)])
        return out

    def rows(self, cells: np.ndarray) -> np.ndarray:
        """The rows of the paths scanning ``cells``, newly allocated."""
        return self.fill(cells, np.empty((len(cells), len(self.scale))))
