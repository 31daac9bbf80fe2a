"""One group of interacting robots solved by price-and-branch with exact bounds.

Stages (each reports value and bound through ``note``):

1. *pool*: the incumbent's columns and each robot's ``pool`` best paths by stand-alone
   value (pricing at zero multipliers; their best is ``max a_i``, so ``sum_i max a_i``
   is the first bound); coordinate ascent over them;
2. *column generation* (:mod:`~saropt.solvers.paths.team_colgen`): the LP relaxation of the
   master over every path, priced on the dual-adjusted maps; its Lagrangian bound;
3. *primal*: coordinate ascent from the last LP's heaviest columns and large-neighbourhood
   search (:mod:`~saropt.solvers.paths.neighbourhood`) improve the incumbent;
4. *reduced-cost enumeration*: at the best multipliers every path of robot i whose
   reduced value is within ``LR - T`` of its largest (``T`` = incumbent + tolerance) is
   enumerated by the labelling search -- no other path is in a solution worth ``T``;
5. *branch and bound* over those columns (:mod:`~saropt.solvers.paths.branching`,
   robot-cell branching, exact Lagrangian bounds at every node) closes the gap, within
   ``max_nodes`` nodes and ``max_lp_work`` units of LP work: the group's bound is
   ``min(LR, max(tree bound, T))``;
6. when the enumeration would exceed ``max_columns``: *branch-and-price*
   (:mod:`~saropt.solvers.paths.branch_price`, ``price_nodes`` nodes) from the generated
   columns, column generation at every node priced under its robot-cell decisions; the
   group's bound is the least of its Lagrangian bound and the tree's bound.

When a budget stops a stage the group keeps its best bound and is reported unfinished.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from saropt.formulations.path_columns import columns_of, concat_columns
from saropt.formulations.path_set import FIX_TOL, joint_value
from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.paths.branch_price import BranchPriceBudget, branch_and_price
from saropt.solvers.paths.branching import branch_and_bound
from saropt.solvers.paths.team_colgen import ColumnPool, DualBound, column_generation, price_all
from saropt.solvers.paths.neighbourhood import ascend, feasible, neighbourhood_search
from saropt.solvers.paths.team import Team, columns_from_cells

__all__ = ["TeamBudget", "TeamResult", "solve_team"]


@dataclass(frozen=True)
class TeamBudget:
    """Work budgets of one group: ``pool`` paths per robot to start from; ``max_rounds``
    LPs and ``per_round`` columns per robot and round of the column generation;
    ``max_labels`` labels per pricing search; ``max_columns`` columns the reduced-cost
    enumeration may leave for the branch and bound, which gets ``max_nodes`` nodes and
    ``max_lp_work`` units of simplex work (:func:`~saropt.solvers.paths.work.lp_work`;
    None: no limit);
    ``lns_moves`` re-optimisations of ``lns_size`` robots of ``lns_work`` work units each,
    ``lns_total`` work units in all (None: no limit);
    ``stall`` the relative bound change below which the generation stops early;
    ``price_nodes`` nodes of the branch-and-price tree, ``node_rounds`` LPs per node and
    ``tailing`` the relative bound change over two rounds below which a node branches."""

    pool: int = 16
    max_rounds: int = 30
    per_round: int = 20
    max_labels: int = 2_000_000
    max_columns: int = 20_000
    max_nodes: int = 2_000
    max_lp_work: int | None = None
    lns_moves: int = 0
    lns_work: int = 20_000_000
    lns_size: int = 2
    lns_total: int | None = None
    stall: float = 1e-5
    price_nodes: int = 0
    node_rounds: int = 10
    tailing: float = 1e-3
    seed: int = 0
    threads: int = 1


@dataclass
class TeamResult:
    """The group's best paths (one per robot of the group), their value (J without C,
    over the group), the bound, whether the gap is closed, the work and statistics, and
    the multipliers of its best Lagrangian bound as ``(shared cells' global ids, lam,
    sig)`` (None if no column generation ran)."""

    paths: list[np.ndarray]
    value: float
    bound: float
    finished: bool
    work: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    duals: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None


class _State:
    """The incumbent of one group and its bound as the stages improve them."""

    def __init__(self, problem, team: Team, paths, note, work: dict | None) -> None:
        self.problem, self.team = problem, team
        self.paths = [np.asarray(p, dtype=int).reshape(-1, 2) for p in paths]
        self.value = self._value(self.paths)
        self.bound = np.inf
        self.duals = None
        self.work = {} if work is None else work
        for key in ("labels", "lp_rounds", "lp_work", "nodes", "lns_work"):
            self.work.setdefault(key, 0)
        self._note = note

    def _value(self, paths) -> float:
        cols = [columns_of(fr, [p]) for fr, p in zip(self.team.frames, paths)]
        return joint_value(self.problem, cols, [0] * len(cols))

    def offer(self, paths) -> bool:
        """Adopt ``paths`` when they are feasible and better."""
        if not feasible(self.team, paths):
            return False
        v = self._value(paths)
        if v > self.value + 1e-12 * (1.0 + abs(v)):
            self.paths, self.value = [np.asarray(p) for p in paths], v
            return True
        return False

    def cap(self, bound: float, stage: str) -> None:
        self.bound = min(self.bound, bound)
        if self._note is not None:
            self._note(stage, self.value, self.bound, sum(self.work.values()))


def _start_pool(st: _State, budget: TeamBudget, pools=None) -> tuple[ColumnPool, float]:
    """The incumbent's columns and each robot's best paths by stand-alone value (``pools``
    when given, complete or with their bounds), and the bound ``sum_i max a_i``."""
    team = st.team
    pool = ColumnPool(team)
    if pools is not None:
        for k, fr in enumerate(team.frames):
            pool.add(k, columns_of(fr, [st.paths[k]]))
            pool.add(k, pools[k])
        return pool, float(sum(p.value_bound for p in pools))
    # lam = 0, sig = w2 z, pi = 0: the reduced value is the stand-alone value a_i and
    # every cell term is 0, so the bound is sum_i max a_i
    _, priced, labels = price_all(team, np.zeros(team.n_cells), team.w2 * team.z,
                                  np.zeros(team.rule.n), np.full(team.size, -np.inf),
                                  budget.pool, budget.max_labels)
    st.work["labels"] += labels
    for k, fr in enumerate(team.frames):
        pool.add(k, columns_of(fr, [st.paths[k]]))
        pool.add(k, columns_from_cells(fr, priced[k].cells, priced[k].length))
    return pool, float(sum(p.upper_bound for p in priced))


def _seed_pool(st: _State, pool: ColumnPool, duals, budget: TeamBudget) -> None:
    """Columns priced at earlier multipliers ``(cells, lam, sig)`` (a previous call's),
    carried over to this group's shared cells (0 on the cells new to it)."""
    team = st.team
    cells, lam_old, sig_old = duals
    at = np.searchsorted(cells, team.cells)
    at = np.minimum(at, max(len(cells) - 1, 0))
    hit = (cells[at] == team.cells) if len(cells) else np.zeros(team.n_cells, dtype=bool)
    lam, sig = np.zeros(team.n_cells), np.zeros(team.n_cells)
    lam[hit], sig[hit] = lam_old[at[hit]], sig_old[at[hit]]
    _, priced, labels = price_all(team, lam, sig, np.zeros(team.rule.n),
                                  np.full(team.size, -np.inf), budget.per_round, budget.max_labels)
    st.work["labels"] += labels
    for k, fr in enumerate(team.frames):
        pool.add(k, columns_from_cells(fr, priced[k].cells, priced[k].length))


def _rc_columns(st: _State, best: DualBound, target: float, budget: TeamBudget):
    """Every robot's paths that can be in a choice worth ``target`` (None when the
    enumeration is cut by a budget)."""
    team = st.team
    slack = best.bound - target + FIX_TOL * (1.0 + abs(best.bound))
    maps, priced, labels = price_all(team, best.lam, best.sig, best.pi, best.ub - slack, None,
                                     budget.max_labels)
    st.work["labels"] += labels
    if not all(p.complete for p in priced) or sum(len(p) for p in priced) > budget.max_columns:
        return None
    return [columns_from_cells(fr, p.cells, p.length) for fr, p in zip(team.frames, priced)]


def _master(st: _State, cols, target: float, tau: float, budget: TeamBudget, info: dict
            ) -> bool:
    """Branch and bound over ``cols`` (plus the incumbent's columns); True when it closes
    the gap.  ``info`` gets its nodes, LP work and, when a budget stopped it, which."""
    team = st.team
    mcols = [concat_columns([c, columns_of(fr, [p])]) for c, fr, p in
             zip(cols, team.frames, st.paths)]

    def value_of(choice):
        trial = [c.path(k) for c, k in zip(mcols, choice)]
        return st._value(trial) if feasible(team, trial) else None

    def on_node(nodes: int, bound: float) -> None:
        st.cap(max(bound, target), "branch")

    res = branch_and_bound(team, mcols, value_of, st.value, tau, budget.max_nodes,
                           budget.seed, budget.threads, on_node, budget.max_lp_work)
    st.work["nodes"] += res.nodes
    st.work["lp_rounds"] += res.lps
    st.work["lp_work"] += res.lp_work
    info.update(bb_nodes=res.nodes, bb_lp_work=res.lp_work)
    if not res.finished:
        info["stopped"] = "team_nodes" if res.nodes >= budget.max_nodes else "team_lp_work"
    if res.choice is not None:
        st.offer([c.path(k) for c, k in zip(mcols, res.choice)])
    st.cap(max(res.bound, target), "branch")
    return bool(res.finished)


def solve_team(problem: SupervisorProblem, team: Team, paths: Sequence[np.ndarray],
               tolerance: float | Callable[[float], float], budget: TeamBudget,
               note: Callable[[str, float, float, int], None] | None = None,
               starts: Sequence[Sequence[np.ndarray]] = (), duals=None,
               work: dict | None = None, pools=None,
               polish: Callable[[list[np.ndarray], float], list[np.ndarray]] | None = None
               ) -> TeamResult:
    """Solve the group ``team`` from the incumbent ``paths`` (one per robot of the group)
    to within ``tolerance`` (absolute; or a function of the group's incumbent value giving
    it, evaluated as the incumbent improves) of its optimum, within ``budget``; see the
    module docstring.

    Warm start (a closed loop's previous call): ``starts`` are more feasible choices of
    paths (one per robot of the group) to start from, ``duals`` earlier multipliers
    ``(cells, lam, sig)`` at which the first columns are priced.  ``work``: a counter
    dict the stages add to (keys ``labels``, ``lp_rounds``, ``lp_work``, ``nodes``,
    ``lns_work``);
    ``pools``: each robot's best paths by stand-alone value, if already known;
    ``polish(paths, value)``: a further heuristic run on the incumbent when the gap is still open
    after the neighbourhood search (its result is adopted when better)."""
    tol = tolerance if callable(tolerance) else (lambda _v, t=float(tolerance): t)
    st = _State(problem, team, paths, note, work)
    for start in starts:
        st.offer(start)
    pool, top = _start_pool(st, budget, pools)
    for start in starts:
        for k, fr in enumerate(team.frames):
            pool.add(k, columns_of(fr, [start[k]]))
    if duals is not None:
        _seed_pool(st, pool, duals, budget)
    st.cap(top, "pool")
    ascend(st, pool, [[0] * team.size])
    st.cap(top, "ascent")
    info: dict = {"robots": list(team.robots), "shared_cells": team.n_cells}
    if st.bound <= st.value + tol(st.value):
        return _result(st, info, True)
    return _priced_stages(st, pool, tol, budget, info, polish)


def _priced_stages(st: _State, pool: ColumnPool, tol, budget: TeamBudget, info: dict,
                   polish) -> TeamResult:
    """Column generation, the incumbent heuristics, reduced-cost enumeration and branching."""
    team = st.team
    start_l = _log_sums(team, st.paths)

    def on_round(_r: int, bound: float) -> None:
        st.work["lp_rounds"] += 1
        st.cap(bound, "dual")

    gen = column_generation(team, pool, start_l, st.value + tol(st.value), budget.max_rounds,
                            budget.per_round, budget.max_labels, budget.seed, budget.threads,
                            on_round=on_round, stall=budget.stall)
    st.work["labels"] += gen.labels
    st.work["lp_work"] += gen.lp_work
    if gen.best is not None:
        st.duals = (team.cells, gen.best.lam, gen.best.sig)
    info.update(dual_rounds=gen.rounds, dual_converged=gen.converged, generated=len(pool))
    heavy = [int(np.argmax(w)) for w in gen.weights]
    ascend(st, pool, [heavy, [0] * team.size])
    st.cap(st.bound, "restricted")
    if budget.lns_moves and st.bound > st.value + tol(st.value):
        st.work["lns_work"] += neighbourhood_search(st, budget.lns_moves, budget.lns_work,
                                                    budget.lns_size, budget.lns_total)
        st.cap(st.bound, "lns")
    if polish is not None and st.bound > st.value + tol(st.value):
        st.offer(polish(list(st.paths), st.value))
        st.cap(st.bound, "polish")
    tau = tol(st.value)
    if st.bound <= st.value + tau or gen.best is None:
        return _result(st, info, st.bound <= st.value + tau)
    target = st.value + tau
    cols = _rc_columns(st, gen.best, target, budget)
    if cols is None:
        info["stopped"] = "max_columns"
        if not budget.price_nodes:
            return _result(st, info, False)
        done = _branch_price(st, pool, gen.best, tol, budget, info)
        return _result(st, info, done or st.bound <= st.value + tol(st.value))
    info["columns"] = [len(c) for c in cols]
    if any(len(c) == 0 for c in cols):
        st.cap(target, "fixing")
        return _result(st, info, True)
    done = _master(st, cols, target, tau, budget, info)
    return _result(st, info, done or st.bound <= st.value + tau)


def _branch_price(st: _State, pool: ColumnPool, best: DualBound, tol, budget: TeamBudget,
                  info: dict) -> bool:
    """Branch-and-price from the generated columns; True when it closes the gap."""
    team = st.team

    def value_of(paths):
        return st._value(paths) if feasible(team, paths) else None

    def on_node(_nodes: int, value: float, bound: float) -> None:
        st.cap(bound, "branch-price")

    bb = BranchPriceBudget(budget.price_nodes, budget.node_rounds, budget.per_round,
                           budget.tailing, budget.max_labels, budget.seed, budget.threads)
    res = branch_and_price(team, pool, value_of, st.value, tol, st.bound,
                           (best.lam, best.sig, best.pi), [_log_sums(team, st.paths)], bb,
                           on_node)
    st.work["nodes"] += res.nodes
    st.work["lp_rounds"] += res.lps
    st.work["labels"] += res.labels
    st.work["lp_work"] += res.lp_work
    if res.paths is not None:
        st.offer(res.paths)
    st.cap(res.bound, "branch-price")
    info.update(bp_nodes=res.nodes, bp_lps=res.lps, generated=len(pool))
    return bool(res.finished)


def _log_sums(team: Team, paths) -> np.ndarray:
    out = np.zeros(team.n_cells)
    for k, (fr, p) in enumerate(zip(team.frames, paths)):
        _, log_coef, _, _ = team.coefficients(k, columns_of(fr, [p]))
        out += np.asarray(log_coef.sum(axis=1)).ravel()
    return out


def _result(st: _State, info: dict, finished: bool) -> TeamResult:
    info["finished"] = bool(finished)
    return TeamResult(st.paths, st.value, st.bound, bool(finished), dict(st.work), info, st.duals)
