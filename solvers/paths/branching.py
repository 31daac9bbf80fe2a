"""Branch and bound over a group's enumerated columns, with exact Lagrangian bounds at every node.

After reduced-cost enumeration (:mod:`~saropt.solvers.paths.team_search`) every column that
can be in a solution worth the target is known, so a node's pricing is a sparse product
over them.  A node restricts, per robot, which of its columns are allowed.  It is solved
as the LP relaxation of the master over its allowed columns (HiGHS simplex, warm started
from the previous node, tangents added where the LP's certainty exceeds
``1 - exp(L_q)``); the node's bound is the Lagrangian bound at the LP's duals over the
allowed columns, computed in numpy (:func:`~saropt.formulations.path_lagrange.cell_terms`
and the reduced values), so no LP tolerance enters it.

*Branching on a robot-cell decision*: the robot whose LP weight is most split, and the
cell scanned by its fractional columns with weight nearest one half; one child keeps
only its columns that scan the cell, the other only those that do not.  Nodes are taken
best bound first, each child first bounded by its parent's multipliers (which prunes
it without an LP when that bound is low enough).  The heaviest column of every robot in a node's LP, when feasible,
is offered as an incumbent.

*Budget*: ``max_nodes`` nodes and ``max_work`` units of the LPs' simplex work
(:func:`~saropt.solvers.paths.work.lp_work`); a node whose LP the work budget stops
stays open at its parent's bound, so the tree's bound stays exact.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
from saropt.formulations.path_columns import RobotPaths
from saropt.formulations.path_lagrange import cell_terms
from saropt.solvers.paths.team_colgen import _LP, _duals
from saropt.solvers.paths.team import Team

__all__ = ["BranchOutcome", "branch_and_bound"]

_TANGENT_TOL = 1e-6  # (a tangent left out only weakens the LP, never the bound)
_INTEGRAL = 1e-6


@dataclass
class BranchOutcome:
    """The best choice found (index per robot into its columns, None if none beat
    ``known``), its exact value, the bound over every column set's choices, the nodes
    solved, LPs solved, whether the tree was closed, and the LPs' simplex work."""

    choice: list[int] | None
    value: float
    bound: float
    nodes: int
    lps: int
    finished: bool
    lp_work: int = 0


class _Tree:
    def __init__(self, team: Team, cols: list[RobotPaths], seed: int, threads: int) -> None:
        self.team, self.cols = team, cols
        self.lp = _LP(team, seed, threads)
        m = team.n_cells
        self.lp.add_tangents(np.concatenate([np.arange(m)] * 3),
                             np.concatenate([np.zeros(m), team.l_lower, 0.5 * team.l_lower]))
        self.coef = []
        self.offset = []
        for k, c in enumerate(cols):
            self.offset.append(len(self.lp.owner))
            self.lp.add_columns(k, 0, c)
            self.coef.append(team.coefficients(k, c))
        self.n = len(self.lp.owner)
        self.scans = [c.scans(np.arange(len(c))).tocsc() for c in cols]

    def set_allowed(self, allowed: list[np.ndarray]) -> None:
        ub = np.concatenate([a.astype(float) for a in allowed])
        idx = (2 * self.team.n_cells + np.arange(self.n)).astype(np.int32)
        self.lp.h.changeColsBounds(self.n, idx, np.zeros(self.n), ub)

    def solve(self, allowed: list[np.ndarray], rounds: int = 1, max_work: int | None = None):
        """LP of a node with tangent refinement: ``(weights per robot, bound, lps)``, or
        None when the node's LP is infeasible or ``max_work`` more LP work stopped it
        (``lp.stopped``)."""
        m = self.team.n_cells
        lps = 0
        start = self.lp.work
        for _ in range(rounds):
            left = None if max_work is None else max_work - (self.lp.work - start)
            sol = self.lp.solve(infeasible_ok=True, max_work=left)
            lps += 1
            if sol is None:
                return None
            x, y = sol
            ell, u = x[:m], x[m:2 * m]
            over = np.flatnonzero(u + np.expm1(ell) > _TANGENT_TOL)
            if not over.size:
                break
            self.lp.add_tangents(over, ell[over])
        fixed, reduced = self.reduced(y)
        w = x[2 * m:]
        return ([w[o:o + len(c)] for o, c in zip(self.offset, self.cols)],
                (fixed, reduced), _bound(fixed, reduced, allowed), lps)

    def reduced(self, y: np.ndarray) -> tuple[float, list[np.ndarray]]:
        """The Lagrangian bound's parts at the LP duals ``y``: ``sum_v pi_v + sum_q h_q``
        and every column's reduced value."""
        team = self.team
        _mu, pi_rows, lam, sig, _ = _duals(team, y)
        fixed = float(pi_rows.sum() + cell_terms(team, lam, sig).sum())
        out = []
        for cost, log_coef, det_coef, claims in self.coef:
            r = cost + log_coef.T @ lam + det_coef.T @ sig
            if claims.shape[0]:
                r = r - claims.T @ pi_rows
            out.append(np.asarray(r, dtype=float))
        return fixed, out

    def cells_of(self, k: int, idx: np.ndarray) -> np.ndarray:
        """``(len(idx), W)`` 0/1 dense: the cells robot k's columns ``idx`` scan."""
        return self.scans[k][idx].toarray() > 0


def _bound(fixed: float, reduced: list[np.ndarray], allowed: list[np.ndarray]) -> float:
    """The Lagrangian bound over the allowed columns (-inf when a robot has none)."""
    total = fixed
    for r, a in zip(reduced, allowed):
        if not a.any():
            return -np.inf
        total += float(r[a].max())
    return total


def _branch_cell(tree: _Tree, weights: list[np.ndarray]) -> tuple[int, np.ndarray] | None:
    """(robot, columns that scan the branching cell), or None when no robot's weight is
    split over columns with different cells."""
    split = [1.0 - float(w.max()) if len(w) else 0.0 for w in weights]
    k = int(np.argmax(split))
    if split[k] <= _INTEGRAL:
        return None
    w = weights[k]
    frac = np.flatnonzero(w > _INTEGRAL)
    cover = (tree.cells_of(k, frac) * w[frac, None]).sum(axis=0)
    cand = np.flatnonzero((cover > _INTEGRAL) & (cover < w.sum() - _INTEGRAL))
    if not cand.size:
        return None
    cell = int(cand[np.argmin(np.abs(cover[cand] - 0.5))])
    return k, tree.cells_of(k, np.arange(len(w)))[:, cell]


def _branch_column(allowed: list[np.ndarray], choice: list[int]) -> tuple[int, np.ndarray] | None:
    """(robot, its chosen column alone) for the robot with most allowed columns, or None
    when every robot has one column left (the node is a single choice)."""
    sizes = [int(a.sum()) for a in allowed]
    k = int(np.argmax(sizes))
    if sizes[k] <= 1:
        return None
    keep = np.zeros(len(allowed[k]), dtype=bool)
    keep[choice[k]] = True
    return k, keep


def branch_and_bound(team: Team, cols: list[RobotPaths], value_of, known: float, abs_tol: float,
                     max_nodes: int, seed: int = 0, threads: int = 1,
                     on_node=None, max_work: int | None = None) -> BranchOutcome:
    """Best-bound branch and bound over ``cols`` (see the module docstring).

    ``value_of(choice)`` is the exact value of a choice (None when infeasible); ``known``
    the incumbent's value: nodes whose bound is within ``abs_tol`` of the best value are
    pruned.  ``on_node(nodes, bound)`` is called after every node.  A node whose LP puts
    every robot on one column but whose bound is still open is split on that column
    (it alone / without it).  ``max_work``: the LPs' simplex work budget (None: none).
    """
    tree = _Tree(team, cols, seed, threads)
    best_v, best = known, None
    heap: list = [(-np.inf, 0, [np.ones(len(c), dtype=bool) for c in cols])]
    counter = nodes = lps = 0
    dropped = -np.inf  # the largest bound of a node closed without branching (pruned)
    while heap:
        key, _, allowed = heap[0]
        left = None if max_work is None else max_work - tree.lp.work
        if -key <= best_v + abs_tol or nodes >= max_nodes or (left is not None and left <= 0):
            break
        heapq.heappop(heap)
        tree.set_allowed(allowed)
        solved = tree.solve(allowed, max_work=left)
        if tree.lp.stopped:  # the work budget ran out inside its LP: the node stays open
            counter += 1
            heapq.heappush(heap, (key, counter, allowed))
            break
        nodes += 1
        if solved is None:  # no choice of the allowed columns is feasible
            continue
        weights, parts, node_bound, used = solved
        lps += used
        choice = [int(np.argmax(np.where(a, w, -1.0))) for w, a in zip(weights, allowed)]
        v = value_of(choice)
        if v is not None and v > best_v:
            best_v, best = v, choice
        node_bound = min(node_bound, -key)
        if node_bound <= best_v + abs_tol:
            dropped = max(dropped, node_bound)
        else:
            cut = _branch_cell(tree, weights) or _branch_column(allowed, choice)
            if cut is None:  # a single choice: its exact value (-inf when it is infeasible)
                dropped = max(dropped, v if v is not None else -np.inf)
            else:
                k, keep = cut
                for side in (keep, ~keep):
                    child = [a.copy() for a in allowed]
                    child[k] &= side
                    # the parent's multipliers bound the child too (weak duality)
                    first = min(node_bound, _bound(*parts, child))
                    if first > best_v + abs_tol:
                        counter += 1
                        heapq.heappush(heap, (-first, counter, child))
                    else:
                        dropped = max(dropped, first)
        if on_node is not None:
            on_node(nodes, max(max((-h[0] for h in heap), default=-np.inf), dropped, best_v))
    open_bound = max((-h[0] for h in heap), default=-np.inf)
    if open_bound <= best_v + abs_tol:
        heap = []
    return BranchOutcome(best, best_v, max(open_bound, dropped, best_v), nodes, lps, not heap,
                         tree.lp.work)
