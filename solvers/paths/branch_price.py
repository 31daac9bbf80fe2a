"""Branch-and-price over a group's paths: column generation at every node, priced under the
node's robot-cell decisions, with an exact Lagrangian bound at every node.

A *node* holds, per robot, the cells its path must not scan and the cells it must scan
(:class:`~saropt.solvers.paths.pricing.CellDecisions`); its subproblem is the group's
program over the paths that obey them.  All nodes share one restricted master LP in HiGHS
(:class:`~saropt.solvers.paths.team_colgen._LP`) over the pool of every column generated
so far: a node sets the upper bound of the columns that disobey its decisions to 0, so
its simplex starts from the basis the last node left.  The victim rows are elastic (a
slack of cost ``elastic`` per unit), so a node's LP is feasible whenever every robot has
an obeying column; its duals are multipliers like any others.

A round solves the LP and prices every robot under the node's decisions
(:func:`~saropt.solvers.paths.pricing.best_paths`), which maximises the reduced value
over exactly the paths the node allows, so

    LR = sum_v pi_v + sum_i UB_i + sum_q h_q(lam_q, sig_q)

bounds the node's subproblem (:mod:`~saropt.formulations.path_lagrange`); it is computed
in numpy from the multipliers, never taken from the LP.  A node's bound is the least LR
of its rounds and its parent's bound.  Its rounds stop when nothing is added (the node's
LP is solved over every obeying path), when the bound falls to the incumbent plus the
tolerance (pruned), when two rounds lowered it by less than ``tailing`` (relative:
tailing off, branch now), or after ``node_rounds``.

*Branching*: on the robot and undecided cell that maximise ``min(f, 1 - f)`` times what
a scan from the cell adds to the certainty on its own, ``f`` the share of the robot's LP
weight on columns that scan the cell (the most split decisions where the coverage, whose
concave value the LP overstates when a robot is split, is worth most); the children
forbid and force that cell for that robot.  When the LP's choice is integral and the node
still open, the robot whose best priced path is worth most is branched on a cell that one
of that path and its chosen column scans and the other does not (else on any cell a robot
may still scan).  Nodes are taken best bound
first, deeper first among equal bounds.  The heaviest obeying column of every robot in a
node's LP, when the choice is feasible, is offered as an incumbent; a node bound below
that choice's value is a bug (:class:`~saropt.errors.InternalError`), never adjusted.

The tree's bound is the largest of the open nodes' bounds, the bounds of the nodes
pruned by bound, and the incumbent's value.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from saropt.errors import InternalError
from saropt.formulations.path_columns import RobotPaths
from saropt.formulations.path_lagrange import cell_terms
from saropt.solvers.base import SolverError
from saropt.solvers.paths.pricing import CellDecisions, PricedPaths, best_paths, dual_map
from saropt.solvers.paths.team import Team, columns_from_cells
from saropt.solvers.paths.team_colgen import _LP, ColumnPool, _duals

__all__ = ["BranchPriceBudget", "BranchPriceOutcome", "Node", "branch_and_price", "node_bound"]

_PRICE_TOL = 1e-9
_TANGENT_TOL = 1e-6  # relative to the bound (and at most 1 % of the tolerance): a tangent
# enters where the LP overstates a cell's certainty value w2 z_q (u_q - 1 + exp L_q) by
# more (tangents shape the LP's duals only; the bound never depends on them)
_INTEGRAL = 1e-6


@dataclass(frozen=True)
class Node:
    """A node: per robot the window ids its path must not scan (``forbid``) and must scan
    (``force``), its ``bound`` (its parent's) and ``depth``."""

    forbid: tuple[tuple[int, ...], ...]
    force: tuple[tuple[int, ...], ...]
    bound: float = np.inf
    depth: int = 0

    @staticmethod
    def root(size: int) -> Node:
        return Node(((),) * size, ((),) * size)

    def decisions(self, k: int) -> CellDecisions:
        return CellDecisions(np.array(self.forbid[k], dtype=int),
                             np.array(self.force[k], dtype=int))

    def child(self, k: int, cell: int, force: bool, bound: float) -> Node:
        forbid, forced = list(self.forbid), list(self.force)
        if force:
            forced[k] = forced[k] + (cell,)
        else:
            forbid[k] = forbid[k] + (cell,)
        return Node(tuple(forbid), tuple(forced), bound, self.depth + 1)


@dataclass
class BranchPriceOutcome:
    """The best paths found (one per robot; None if none beat ``known``), their value,
    the tree's bound, nodes solved, LPs solved, labels priced, whether the tree was
    closed, and the LPs' simplex work."""

    paths: list[np.ndarray] | None
    value: float
    bound: float
    nodes: int
    lps: int
    labels: int
    finished: bool
    lp_work: int = 0


@dataclass
class _Solved:
    bound: float
    weights: list[np.ndarray]
    allowed: list[np.ndarray]
    priced: list[PricedPaths]
    converged: bool
    duals: tuple[np.ndarray, np.ndarray, np.ndarray]


class _Tree:
    """The shared LP, the pool's columns with their scanned cells, and node solving."""

    def __init__(self, team: Team, pool: ColumnPool, tangents: np.ndarray, elastic: float,
                 seed: int, threads: int) -> None:
        self.team, self.pool = team, pool
        self.lp = _LP(team, seed, threads, elastic=elastic)
        m = team.n_cells
        self.lp.add_tangents(np.concatenate([np.arange(m)] * 3 + [np.arange(m)] * len(tangents)),
                             np.concatenate([np.zeros(m), team.l_lower, 0.5 * team.l_lower,
                                             *tangents]))
        # what a scan from each cell can add to the certainty on its own (branching scores)
        self.worth = [np.asarray((-fr.scan_log.expm1()) @ (fr.w2 * fr.z)).ravel() + 1e-12
                      for fr in team.frames]
        self.scans: list[np.ndarray] = []
        self.lp_index: list[np.ndarray] = []
        for k, c in enumerate(pool.cols):
            self.scans.append(np.zeros((0, team.frames[k].size), dtype=bool))
            self.lp_index.append(np.zeros(0, dtype=np.int64))
            self._add(k, c)
        self.lps = self.labels = 0

    def _add(self, k: int, cols: RobotPaths) -> None:
        first = int(self.lp.first + len(self.lp.owner))
        self.lp.add_columns(k, len(self.scans[k]), cols)
        self.scans[k] = np.vstack([self.scans[k], cols.scans(np.arange(len(cols))).toarray() > 0])
        self.lp_index[k] = np.concatenate([self.lp_index[k], first + np.arange(len(cols))])

    def add(self, k: int, pr: PricedPaths) -> int:
        """Robot k's priced paths not yet in the pool, added; how many."""
        if not len(pr):
            return 0
        new = self.pool.add(k, columns_from_cells(self.team.frames[k], pr.cells, pr.length))
        if new is None:
            return 0
        self._add(k, new)
        return len(new)

    def allowed(self, node: Node) -> list[np.ndarray]:
        out = []
        for k in range(self.team.size):
            s = self.scans[k]
            ok = np.ones(len(s), dtype=bool)
            if node.forbid[k]:
                ok &= ~s[:, list(node.forbid[k])].any(axis=1)
            if node.force[k]:
                ok &= s[:, list(node.force[k])].all(axis=1)
            out.append(ok)
        return out

    def restrict(self, allowed: list[np.ndarray]) -> None:
        idx = np.concatenate(self.lp_index).astype(np.int32)
        ub = np.concatenate(allowed).astype(float)
        self.lp.h.changeColsBounds(len(idx), idx, np.zeros(len(idx)), ub)

    def price(self, node: Node, lam, sig, pi_full, thresholds, keep_top, max_labels
              ) -> list[PricedPaths]:
        out = []
        for k, fr in enumerate(self.team.frames):
            dm = dual_map(fr, self.team.cells, lam, sig, pi_full)
            pr = best_paths(dm, threshold=float(thresholds[k]), keep_top=keep_top,
                            max_nodes=max_labels, decisions=node.decisions(k))
            self.labels += pr.nodes
            out.append(pr)
        return out


def node_bound(team: Team, y: np.ndarray, priced: list[PricedPaths]) -> float:
    """The Lagrangian bound at the LP duals ``y`` with every robot's priced maximum."""
    _mu, pi_rows, lam, sig, _ = _duals(team, y)
    return float(pi_rows.sum() + sum(p.upper_bound for p in priced)
                 + cell_terms(team, lam, sig).sum())


def _stalled(trace: list[float], tailing: float) -> bool:
    if len(trace) < 3 or tailing <= 0:
        return False
    return min(trace[:-2]) - min(trace) <= tailing * max(abs(trace[-1]), 1e-9)


def _seed_columns(tree: _Tree, node: Node, allowed: list[np.ndarray], start, per_round: int,
                  max_labels: int | None) -> bool:
    """Columns for the robots without an obeying one, priced at the multipliers ``start``;
    False when some robot has no obeying path at all."""
    team = tree.team
    lam, sig, pi_full = start
    for k in range(team.size):
        if allowed[k].any():
            continue
        dm = dual_map(team.frames[k], team.cells, lam, sig, pi_full)
        pr = best_paths(dm, keep_top=per_round, max_nodes=max_labels, decisions=node.decisions(k))
        tree.labels += pr.nodes
        if not len(pr):
            if pr.complete:
                return False
            raise SolverError("branch-and-price: the pricing budget found no path obeying "
                              "a node's decisions")
        tree.add(k, pr)
    return True


def _solve_node(tree: _Tree, node: Node, start, prune: Callable[[float], bool],
                per_round: int, node_rounds: int, tailing: float, max_labels: int | None,
                tangent_tol: float = 0.0) -> _Solved | None:
    """Column generation at ``node`` (see the module docstring); None when no choice obeys
    its decisions.  A node whose LP choice is integral keeps pricing past ``node_rounds``
    and tailing off (up to five times as many rounds) until its LP is solved.  Tangents
    enter where the LP overstates a cell's value by more than ``tangent_tol``."""
    team, m = tree.team, tree.team.n_cells
    if not _seed_columns(tree, node, tree.allowed(node), start, per_round, max_labels):
        return None
    bound, trace, converged, rounds = node.bound, [], False, 0
    duals = start
    while rounds < 5 * node_rounds:
        allowed = tree.allowed(node)
        tree.restrict(allowed)
        x, y = tree.lp.solve()
        tree.lps += 1
        rounds += 1
        mu, _pi, lam, sig, pi_full = _duals(team, y)
        priced = tree.price(node, lam, sig, pi_full, mu + _PRICE_TOL, per_round, max_labels)
        lr = node_bound(team, y, priced)
        duals = (lam, sig, pi_full)
        trace.append(lr)
        bound = min(bound, lr)
        if prune(bound):
            break
        if (rounds >= node_rounds or _stalled(trace, tailing)) and not _integral(tree, x, allowed):
            break
        added = sum(tree.add(k, pr) for k, pr in enumerate(priced))
        ell, u = x[:m], x[m:2 * m]
        excess = team.w2 * team.z * (u + np.expm1(ell))
        over = np.flatnonzero(excess > tangent_tol)
        tree.lp.add_tangents(over, ell[over])
        if not added and not over.size:
            converged = all(p.complete for p in priced)
            break
    weights = _weights(tree, x)
    return _Solved(bound, weights, tree.allowed(node), priced, converged, duals)


def _weights(tree: _Tree, x: np.ndarray) -> list[np.ndarray]:
    """Each robot's LP weights on its pool columns (0 on columns added after the LP)."""
    w = x[tree.lp.first:]
    out = []
    for idx in tree.lp_index:
        rel = idx - tree.lp.first
        have = rel < len(w)
        wk = np.zeros(len(idx))
        wk[have] = w[rel[have]]
        out.append(wk)
    return out


def _integral(tree: _Tree, x: np.ndarray, allowed: list[np.ndarray]) -> bool:
    return all(float(np.max(np.where(a, w, 0.0), initial=0.0)) >= 1.0 - _INTEGRAL
               for w, a in zip(_weights(tree, x), allowed))


def _branch_cell(tree: _Tree, node: Node, sol: _Solved) -> tuple[int, int] | None:
    """(robot, window id) to branch on, or None (see the module docstring)."""
    team = tree.team
    best, pick = _INTEGRAL, None
    for k in range(team.size):
        w = np.where(sol.allowed[k], sol.weights[k], 0.0)
        frac = np.flatnonzero(w > _INTEGRAL)
        if len(frac) < 2:
            continue
        cover = (tree.scans[k][frac] * w[frac, None]).sum(axis=0) / w.sum()
        score = np.minimum(cover, 1.0 - cover) * tree.worth[k] * _undecided(team, node, k)
        c = int(np.argmax(score))
        if score[c] > best:
            best, pick = float(score[c]), (k, c)
    if pick is not None:
        return pick
    chosen = _choice(sol)
    top = [float(pr.value[0]) if len(pr) else -np.inf for pr in sol.priced]
    for k in np.argsort(-np.array(top), kind="stable"):
        pr = sol.priced[k]
        if not len(pr):
            continue
        fr = team.frames[k]
        mine = tree.scans[k][chosen[k]]
        theirs = np.zeros(fr.size, dtype=bool)
        c = pr.cells[0, 1:]
        theirs[c[c >= 0]] = True
        cand = np.flatnonzero((mine ^ theirs) & _undecided(team, node, k))
        if cand.size:
            return int(k), int(cand[0])
    for k, fr in enumerate(team.frames):  # last resort: any cell a robot may still scan
        cand = np.flatnonzero(fr.free & (fr.box_bit >= 0) & _undecided(team, node, k))
        if cand.size:
            return k, int(cand[0])
    return None


def _undecided(team: Team, node: Node, k: int) -> np.ndarray:
    fr = team.frames[k]
    out = np.ones(fr.size, dtype=bool)
    out[list(node.forbid[k]) + list(node.force[k])] = False
    out[fr.start] = False
    return out


def _choice(sol: _Solved) -> list[int]:
    return [int(np.argmax(np.where(a, w, -1.0))) for w, a in zip(sol.weights, sol.allowed)]


@dataclass(frozen=True)
class BranchPriceBudget:
    """``max_nodes`` nodes; per node at most ``node_rounds`` LPs and ``per_round`` columns
    per robot and round; ``tailing`` the relative bound change over two rounds below which
    a node branches; ``max_labels`` labels per pricing search."""

    max_nodes: int
    node_rounds: int
    per_round: int
    tailing: float
    max_labels: int | None
    seed: int = 0
    threads: int = 1


def branch_and_price(team: Team, pool: ColumnPool,
                     value_of: Callable[[list[np.ndarray]], float | None],
                     known: float, tolerance: Callable[[float], float], root_bound: float,
                     start, tangents: list[np.ndarray], budget: BranchPriceBudget,
                     on_node: Callable[[int, float, float], None] | None = None
                     ) -> BranchPriceOutcome:
    """Best-bound branch-and-price from the pool's columns (see the module docstring).

    ``value_of(paths)`` is the exact value of a choice of paths (global cells, one per
    robot; None when infeasible); ``known`` the incumbent's value and ``tolerance(v)`` the
    absolute gap accepted at incumbent value v; ``root_bound`` a bound on the group's
    optimum; ``start`` multipliers ``(lam, sig, pi)`` (pi over the rule's victims) at which
    columns are priced for robots a node leaves without one; ``tangents`` log-sum points of
    the first tangents.  ``on_node(nodes, value, bound)`` is called after every node."""
    elastic = 10.0 * (1.0 + abs(root_bound) + abs(known))
    tree = _Tree(team, pool, tangents, elastic, budget.seed, budget.threads)
    best_v, best = known, None
    heap = [(-root_bound, 0, 0, Node.root(team.size), start)]
    pruned = -np.inf
    nodes = counter = 0

    def prune(b: float) -> bool:
        return b <= best_v + tolerance(best_v)

    while heap and nodes < budget.max_nodes:
        key, _, _, node, start = heapq.heappop(heap)
        if prune(-key):
            pruned = max(pruned, -key)
            continue
        node = Node(node.forbid, node.force, -key, node.depth)
        tangent_tol = min(_TANGENT_TOL * (1.0 + abs(best_v)), 0.01 * tolerance(best_v))
        sol = _solve_node(tree, node, start, prune, budget.per_round, budget.node_rounds,
                          budget.tailing, budget.max_labels, tangent_tol)
        nodes += 1
        if sol is None:
            continue
        choice = _choice(sol)
        if all(a[c] for a, c in zip(sol.allowed, choice)):
            paths = [tree.pool.cols[k].path(c) for k, c in enumerate(choice)]
            v = value_of(paths)
            if v is not None and v > sol.bound + 1e-9 * (1.0 + abs(v)):
                raise InternalError(f"branch-and-price: a node's bound {sol.bound!r} is below "
                                  f"the value {v!r} of a choice it allows")
            if v is not None and v > best_v:
                best_v, best = v, paths
        if prune(sol.bound):
            pruned = max(pruned, sol.bound)
        else:
            cut = _branch_cell(tree, node, sol)
            if cut is None:  # nothing left to branch on: the node stays open at its bound
                counter += 1
                heapq.heappush(heap, (-sol.bound, -node.depth, counter, node, start))
                break
            k, cell = cut
            for force in (False, True):
                counter += 1
                child = node.child(k, cell, force, sol.bound)
                heapq.heappush(heap, (-sol.bound, -child.depth, counter, child, sol.duals))
        if on_node is not None:
            on_node(nodes, best_v, _tree_bound(heap, pruned, best_v))
    finished = all(prune(-h[0]) for h in heap)
    if finished:
        pruned = max([pruned] + [-h[0] for h in heap])
        heap = []
    return BranchPriceOutcome(best, best_v, _tree_bound(heap, pruned, best_v), nodes, tree.lps,
                              tree.labels, finished, tree.lp.work)


def _tree_bound(heap, pruned: float, best_v: float) -> float:
    return max(max((-h[0] for h in heap), default=-np.inf), pruned, best_v)
