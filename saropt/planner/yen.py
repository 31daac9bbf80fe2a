"""The paper's local planner (section 3.1.2): Yen's k shortest simple paths to every cell.

The free cells of the region (the perception field) form an 8-connected graph with
unit edge weights (one move = one time step).  For every target cell, the
``k_paths`` shortest simple paths from the start are taken with
``networkx.shortest_simple_paths`` (Yen's algorithm); each is graded by eq. 10 and
the best grade wins.  The stay path ``(p_0,)`` is a candidate too.

Tie-breaking (deterministic): candidates are graded in a fixed order -- first the
stay path, then the target cells in row-major order (increasing ``x``, then ``y``),
and for each target its paths in the order Yen's algorithm yields them (graph
nodes and edges are inserted in row-major order, so that order is fixed too).  A
candidate replaces the incumbent only if its grade is larger by more than
``TIE_TOL``; the first best candidate is kept.
"""

from __future__ import annotations

from itertools import islice

import networkx as nx
import numpy as np

from saropt.planner.grade import path_grade
from saropt.planner.params import PathResult, PlannerParams, check_inputs

__all__ = ["TIE_TOL", "region_graph", "yen_best_path"]

TIE_TOL = 1e-9
"""Grades closer than this count as ties (the earlier candidate is kept)."""

_OFFSETS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


def region_graph(allowed: np.ndarray) -> nx.Graph:
    """8-connected graph (unit weights) on the ``True`` cells of ``allowed``, row-major order."""
    graph = nx.Graph()
    cells = [tuple(int(v) for v in c) for c in np.argwhere(allowed)]
    graph.add_nodes_from(cells)
    lx, ly = allowed.shape
    for x, y in cells:
        for dx, dy in _OFFSETS:
            u, v = x + dx, y + dy
            if 0 <= u < lx and 0 <= v < ly and allowed[u, v]:
                graph.add_edge((x, y), (u, v), weight=1)
    return graph


def yen_best_path(
    rho: np.ndarray,
    free: np.ndarray,
    region: np.ndarray,
    start: tuple[int, int],
    params: PlannerParams,
) -> PathResult:
    """Best-graded path among Yen's ``k_paths`` shortest simple paths to every region cell.

    ``rho``, ``free``, ``region`` are ``(Lx, Ly)`` arrays (``free``/``region`` bool), ``start``
    the robot's cell.  Returns a :class:`PathResult` ``(path, grade)``.
    """
    rho, allowed, start = check_inputs(rho, free, region, start)
    lam, c1, c2 = float(params.lam), float(params.c1), float(params.c2)
    max_len = params.max_length
    graph = region_graph(allowed)

    best_path = np.array([start], dtype=int)
    best_grade = path_grade(best_path, rho, lam, c1, c2)
    graded = 1
    if max_len is not None and max_len <= 1:
        return PathResult(best_path, best_grade, None, graded)

    reachable = nx.node_connected_component(graph, start)
    for target in graph.nodes:  # row-major order
        if target == start or target not in reachable:
            continue
        for cells in islice(nx.shortest_simple_paths(graph, start, target), params.k_paths):
            if max_len is not None and len(cells) > max_len:
                break  # Yen yields paths by non-decreasing length
            path = np.array(cells, dtype=int)
            g = path_grade(path, rho, lam, c1, c2)
            graded += 1
            if g > best_grade + TIE_TOL:
                best_path, best_grade = path, g
    return PathResult(best_path, best_grade, None, graded)
