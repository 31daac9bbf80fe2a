"""Exact local planner: depth-first branch-and-bound over all simple paths in the region.

Maximises the grade of eq. 10 over every simple 8-neighbour path that starts at the
robot's cell and uses only free cells of the region.  Yen's candidates
(:mod:`saropt.planner.yen`) are such paths, so the optimum here is never below
the Yen reference.

Writing ``w_j(c) = c2 * lam**j * rho(c) - c1`` for the gain of putting cell ``c`` at
position ``j``, the grade of a path is ``sum_j w_j(p_j)``.  Two admissible upper
bounds on what the positions ``j, j+1, ...`` after a cell ``c`` can still add are
combined (their minimum is used):

- *walk bound* ``U_j(c) = max(0, max_{m ~ c} w_j(m) + U_{j+1}(m))``: the best
  continuation if cells could be revisited (a dynamic programme over the
  neighbour table, so it knows the geometry and the obstacles);
- *sorted bound* ``B_j = sum_t max(0, c2 * lam**(j+t) * r_t - c1)`` with ``r_0 >= r_1 >= ...``
  the region's priorities sorted (distinct cells, rearrangement inequality).

A cell at a position ``j`` with ``c2 * lam**j * max(rho) <= c1`` adds a gain ``<= 0``,
so cutting a path there never lowers its grade: the depth is capped at the first
such position (and at ``max_length``).  With the paper's constants and rho up to
100 that is 11 cells.  A node is
expanded only if its bound beats the incumbent by more than ``TIE_TOL``.

Tie-breaking (deterministic): the children of a node are searched in decreasing
order of their bound (ties: neighbour direction order ``(-1,-1), (-1,0), (-1,1),
(0,-1), (0,1), (1,-1), (1,0), (1,1)``), starting from the stay path; a path
replaces the incumbent only if its grade is larger by more than ``TIE_TOL``, so the
first best path found in that order is returned.

Safeguard: when the bound is loose (``lam`` close to 1 with varied priorities, where
the optimum is a long simple path through most of the region) the search can
blow up; it stops after ``params.node_budget`` expanded nodes and returns the best
path so far with ``proven_optimal = False``.
"""

from __future__ import annotations

from operator import itemgetter

import numpy as np

from saropt.planner.grade import path_grade
from saropt.planner.params import PathResult, PlannerParams, check_inputs

__all__ = ["TIE_TOL", "bnb_best_path"]

TIE_TOL = 1e-9
"""Grades closer than this count as ties (the earlier path in search order is kept)."""

_OFFSETS = np.array(
    [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)], dtype=np.intp
)


def _local_graph(allowed: np.ndarray, start: tuple[int, int]):
    """Cells of ``allowed`` (row-major), index of ``start``, padded neighbour table ``(n, 8)``.

    Entry ``n`` of the table means "no neighbour in that direction".
    """
    cells = np.argwhere(allowed)
    n = len(cells)
    lo = cells.min(axis=0) - 1  # local frame: bounding box with a one-cell border
    hi = cells.max(axis=0) + 2
    loc = cells - lo
    idx = np.full(hi - lo, n, dtype=np.intp)
    idx[loc[:, 0], loc[:, 1]] = np.arange(n)
    s = int(idx[start[0] - lo[0], start[1] - lo[1]])
    nbr = idx[loc[:, 0:1] + _OFFSETS[:, 0], loc[:, 1:2] + _OFFSETS[:, 1]]
    return cells, s, nbr


def _depth_cap(r: np.ndarray, s: int, params: PlannerParams) -> int:
    """The number of path positions that can possibly add a positive gain (at least 1)."""
    lam, c1, c2 = float(params.lam), float(params.c1), float(params.c2)
    rest = np.delete(r, s)
    l_max = len(r) if params.max_length is None else min(len(r), int(params.max_length))
    if not (rest.size and l_max > 1):
        return 1
    j = np.arange(1, l_max)
    return 1 + int(np.count_nonzero(c2 * lam**j * rest.max() - c1 > 0.0))


def _bounds(r: np.ndarray, s: int, nbr: np.ndarray, coef: np.ndarray, c1: float) -> list[list[float]]:
    """``bound[j][c]``: an upper bound on what positions ``j..`` of a path entering ``c`` at
    position ``j`` add: the walk bound ``U_j(c)`` (column ``n``: "no neighbour") capped by the
    sorted bound ``B_j`` (the best distinct priorities, best first)."""
    n, l_max = len(r), len(coef)
    rs = np.sort(np.delete(r, s))[::-1][: l_max - 1]
    pos = np.arange(l_max + 1)[:, None] + np.arange(rs.size)[None, :]
    terms = coef[np.minimum(pos, l_max - 1)] * rs[None, :] - c1
    sorted_bound = np.where(pos < l_max, np.maximum(terms, 0.0), 0.0).sum(axis=1)
    r_pad = np.append(r, 0.0)
    gain = coef[:, None] * r_pad[None, :] - c1  # (l_max, n + 1)
    nbr_t = np.ascontiguousarray(nbr.T)  # (8, n): reducing over axis 0 is fast
    walk = np.zeros((l_max + 1, n + 1))
    walk[:, n] = -np.inf
    for j in range(l_max - 1, 0, -1):
        v = (gain[j] + walk[j + 1]).take(nbr_t)
        np.maximum(np.maximum.reduce(v, axis=0), 0.0, out=walk[j, :n])
    return np.minimum(walk, sorted_bound[:, None]).tolist()


def _depth_first(r: np.ndarray, s: int, nbr: np.ndarray, coef: np.ndarray, c1: float,
                 budget: float) -> tuple[list[int], bool, int]:
    """The best path (cell indices from ``s``) by depth-first branch and bound, whether the
    search finished within ``budget`` nodes, and the nodes used."""
    n, l_max = len(r), len(coef)
    bound_l = _bounds(r, s, nbr, coef, c1)
    r_l = np.append(r, 0.0).tolist()
    coef_l = coef.tolist()
    nbr_l = nbr.tolist()
    visited = [False] * n + [True]  # index n = "no neighbour", never entered
    visited[s] = True
    path = [s]
    best = coef_l[0] * r_l[s] - c1
    best_path = [s]
    nodes = 0
    first = itemgetter(0)

    def children(c: int, depth: int, cur: float) -> list[tuple[float, float, int]]:
        """Unvisited neighbours ``m`` of ``c`` at position ``depth`` whose bound beats the incumbent,
        as ``(bound, gain, m)`` in search order."""
        a = coef_l[depth]
        ub = bound_l[depth + 1]
        thr = best + TIE_TOL - cur
        kids = []
        for m in nbr_l[c]:
            if not visited[m]:
                d = a * r_l[m] - c1
                b = d + ub[m]
                if b > thr:
                    kids.append((b, d, m))
        if len(kids) > 1:
            kids.sort(key=first, reverse=True)  # stable: direction order on ties
        return kids

    # iterative (no recursion limit); a frame = (children, cur, depth)
    stack = [(iter(children(s, 1, best)), best, 1)]
    while stack:
        kids, cur, depth = stack[-1]
        deeper = depth + 1 < l_max
        descended = False
        for b, d, m in kids:
            thr = best + TIE_TOL - cur
            if b <= thr:
                continue
            nodes += 1
            if nodes > budget:
                return best_path, False, int(budget)
            if d > thr:
                best = cur + d
                best_path = path + [m]
            if deeper and b > d:
                grand = children(m, depth + 1, cur + d)
                if grand:
                    path.append(m)
                    visited[m] = True
                    stack.append((iter(grand), cur + d, depth + 1))
                    descended = True
                    break
        if not descended:
            stack.pop()
            if stack:
                visited[path.pop()] = False
    return best_path, True, nodes


def bnb_best_path(
    rho: np.ndarray,
    free: np.ndarray,
    region: np.ndarray,
    start: tuple[int, int],
    params: PlannerParams,
) -> PathResult:
    """Grade-maximising simple path inside the region (exact unless the node budget runs out).

    ``rho``, ``free``, ``region`` are ``(Lx, Ly)`` arrays (``free``/``region`` bool), ``start``
    the robot's cell.  Returns a :class:`PathResult` ``(path, grade)`` whose
    ``proven_optimal`` says whether the search finished.
    """
    rho, allowed, start = check_inputs(rho, free, region, start)
    lam, c1, c2 = float(params.lam), float(params.c1), float(params.c2)
    cells, s, nbr = _local_graph(allowed, start)
    r = rho[cells[:, 0], cells[:, 1]]
    l_max = _depth_cap(r, s, params)
    if l_max <= 1:
        stay = np.array([start], dtype=int)
        return PathResult(stay, path_grade(stay, rho, lam, c1, c2), True, 0)
    coef = c2 * lam ** np.arange(l_max)  # w_j(c) = coef[j] * rho(c) - c1
    budget = float("inf") if params.node_budget is None else params.node_budget
    best_path, proven, nodes = _depth_first(r, s, nbr, coef, c1, budget)
    out = cells[best_path].astype(int)
    return PathResult(out, path_grade(out, rho, lam, c1, c2), proven, nodes)
