"""Groups of ``advanced.teams_from`` robots or more, solved by branch-and-price.

:class:`TeamGroup` is a :class:`~saropt.solvers.paths.group.Group` whose stages are
those of :func:`~saropt.solvers.paths.team_search.solve_team`: the pool and coordinate
ascent, column generation priced on the dual-adjusted maps (its Lagrangian bound, over
every path), coordinate ascent and large-neighbourhood search for the incumbent,
reduced-cost enumeration and branch and bound over the columns it leaves.  No column
set of the group is enumerated up front (the fixing test, the response bounds and the
master over ~10^5 columns of :class:`Group` are not needed).

*Tolerance*: the groups are solved in order; a group may leave ``0.99 * gap_tol * |J|``
(J the current incumbent) minus the gaps the groups before it left, minus an equal share
``0.99 * gap_tol * |J| / m`` (m the groups of two or more robots) for each such group
after it (a group of two or three robots: the larger of that and its own ``tau``), and never
less than that share; so the last group gets whatever the others
did not use, and the call's gap is within ``gap_tol`` when every group meets its own.

Budgets scale with the group (:func:`team_budget`): per pricing search ``W / 50``
labels, at most ``team_columns_per_robot`` columns per robot left for the branch and
bound, ``team_nodes`` nodes and ``team_lp_work`` (``W / 10``) units of LP work for it
(:func:`~saropt.solvers.paths.work.lp_work`: a unit grows with the LP, so the budget
buys a larger group fewer simplex iterations, at about the same CPU), and as many pair
moves of the neighbourhood search as the group has robots.

*Memory*: a solver instance keeps the paths and the multipliers of its last call
(:class:`TeamMemory`).  A later call (a later ``step``) starts from those paths shifted
by the steps in between, when they are still feasible, and prices its first columns at
those multipliers.  Both only add starting points; the bound is computed as on a cold
call, and a call depends only on the calls made before it (deterministic).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from saropt.formulations.evaluator import evaluate
from saropt.solvers.paths.group import Group
from saropt.solvers.paths.team import make_team
from saropt.solvers.paths.team_search import TeamBudget, solve_team

__all__ = ["TeamGroup", "TeamMemory", "team_budget"]


@dataclass
class TeamMemory:
    """What a solver instance keeps between calls: the ``step`` and shape of the last
    problem, its final ``paths`` and, per group solved by branch-and-price, the shared
    cells and multipliers of its best Lagrangian bound."""

    step: int | None = None
    shape: tuple[int, int] | None = None
    paths: list[np.ndarray] = field(default_factory=list)
    duals: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)

    def starts(self, problem, current: list[np.ndarray]) -> list[np.ndarray] | None:
        """The last call's paths shifted to ``problem``'s step (the current paths where a
        robot's shifted path does not start at its cell), or None when they do not apply
        (no earlier step, another grid or fleet, or infeasible now)."""
        if (self.step is None or problem.step <= self.step or self.shape != problem.shape
                or len(self.paths) != problem.n_robots):
            return None
        d = int(problem.step - self.step)
        out = []
        for i, p in enumerate(self.paths):
            ok = len(p) > d and bool((p[d] == problem.starts[i]).all())
            out.append(p[d:] if ok else current[i])
        return out if evaluate(problem, out).feasible else None

    def duals_on(self, cells: np.ndarray):
        """The remembered multipliers of the groups that shared any of ``cells``, joined
        (groups are disjoint in their cells), or None."""
        parts = [d for d in self.duals if np.isin(d[0], cells).any()]
        if not parts:
            return None
        c = np.concatenate([p[0] for p in parts])
        order = np.argsort(c, kind="stable")
        return (c[order], np.concatenate([p[1] for p in parts])[order],
                np.concatenate([p[2] for p in parts])[order])


def team_budget(search, size: int) -> TeamBudget:
    """The budget of a group of ``size`` robots (see the module docstring)."""
    opts = search.options
    adv = opts.advanced
    return TeamBudget(pool=adv.pool, max_rounds=adv.team_rounds, per_round=adv.team_columns,
                      max_labels=max(opts.work // 50, 1),
                      max_columns=adv.team_columns_per_robot * size, max_nodes=adv.team_nodes,
                      max_lp_work=(max(opts.work // 10, 1) if adv.team_lp_work is None
                                   else adv.team_lp_work),
                      price_nodes=adv.team_price_nodes, node_rounds=adv.team_node_rounds,
                      tailing=adv.team_tailing,
                      lns_moves=size if adv.team_lns is None else adv.team_lns,
                      lns_work=max(opts.work // 20, 1), lns_size=adv.team_lns_size,
                      lns_total=(max(opts.work // 20, 1) * size if adv.team_lns_work is None
                                 else adv.team_lns_work),
                      seed=opts.seed, threads=opts.threads)


class TeamGroup(Group):
    """A group solved by branch-and-price (see the module docstring)."""

    def solve(self) -> dict:
        s = self.search
        team = make_team(self.robots, [s.frames[i] for i in self.robots],
                         s.problem.z.ravel(), s.problem.w2)
        multi = max(1, sum(1 for g in s.groups if len(g.robots) > 1))
        at = next(k for k, g in enumerate(s.groups) if g is self)
        before, after = s.groups[:at], s.groups[at + 1:]
        later = sum(1 for g in after if len(g.robots) > 1)

        def tolerance(v: float) -> float:
            others = sum(g.value for g in s.groups if g is not self)
            total = 0.99 * s.options.gap_tol * abs(s.const + others + v)
            share = total / multi
            left = total - sum(g.bound - g.value for g in before) - later * max(share, s.tau)
            return max(share, left)

        def note(stage: str, value: float, bound: float, _work: int) -> None:
            self.value = max(self.value, value)
            self.bound = min(self.bound, bound)
            self.report(stage)

        memory: TeamMemory | None = s.memory
        starts, duals = [], None
        if memory is not None:
            shifted = memory.starts(s.problem, s.paths)
            if shifted is not None:
                starts.append([shifted[i] for i in self.robots])
            duals = memory.duals_on(team.cells)
        def polish(paths: list[np.ndarray], value: float) -> list[np.ndarray]:
            """The heuristics of :class:`Group` from ``paths`` (worth ``value``)."""
            for k, i in enumerate(self.robots):
                s.paths[i] = paths[k]
            self.value = value
            self.improve_incumbent()
            return [s.paths[i] for i in self.robots]

        res = solve_team(s.problem, team, [s.paths[i] for i in self.robots], tolerance,
                         team_budget(s, len(self.robots)), note, starts=starts, duals=duals,
                         work=s.work.count, pools=[s.pools[i] for i in self.robots],
                         polish=polish)
        for k, i in enumerate(self.robots):
            s.paths[i] = res.paths[k]
        self.value = res.value
        self.bound = min(self.bound, res.bound)
        if res.duals is not None:
            s.team_duals.append(res.duals)
        self.info.update(res.info, method="branch-and-price")
        self.report("team")
        return self.info
