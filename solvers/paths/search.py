"""The ``paths`` search over a whole problem: pools, groups, and the bound they prove.

:class:`PathsSearch` builds every robot's frame and pool (its ``pool`` best paths by
stand-alone value, by branch and bound: this gives max a_i, exactly unless the
work budget stops it), splits the robots into groups that cannot interact
(:func:`interaction_groups`: J is C plus a sum over groups) and solves each
:class:`~saropt.solvers.paths.group.Group` on its own.  Its value is C plus the
groups' values and its bound C plus the groups' bounds; both reach the solver
template after every stage through ``ctx.progress``.

Gap tolerance: a group is done when its bound is within ``tau`` of its value,
``tau = 0.99 * gap_tol * |J_warm|`` shared equally by the groups with two or more
robots, so the final gap is within ``gap_tol`` when every group finishes.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from saropt.formulations.path_claims import ClaimRule, claim_rule
from saropt.formulations.path_columns import columns_of
from saropt.formulations.path_set import constant_term, shared_cells
from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.base import SearchContext
from saropt.solvers.paths.enumerate import enumerate_paths
from saropt.solvers.paths.frame import RobotFrame, robot_frame
from saropt.solvers.paths.group import Group
from saropt.solvers.paths.team_group import TeamGroup, TeamMemory
from saropt.solvers.paths.options import PathsOptions
from saropt.solvers.paths.work import Work

__all__ = ["PathsSearch", "interaction_groups"]


def interaction_groups(frames: Sequence[RobotFrame], rule: ClaimRule) -> list[list[int]]:
    """Robots joined when they can sense a common cell with z > 0 or claim a common victim."""
    n = len(frames)
    parent = list(range(n))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(n):
        for j in range(i + 1, n):
            linked = len(shared_cells(frames[i], frames[j])[0]) > 0
            if not linked and rule.n:
                linked = bool((rule.claimable[:, i] & rule.claimable[:, j]).any())
            if linked:
                parent[root(j)] = root(i)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(root(i), []).append(i)
    return sorted(groups.values())


class PathsSearch:
    """The search state of one solve: frames, pools, the current paths, the groups, the work."""

    def __init__(self, problem: SupervisorProblem, ctx: SearchContext,
                 memory: TeamMemory | None = None) -> None:
        opts: PathsOptions = ctx.options
        self.problem, self.ctx, self.options = problem, ctx, opts
        self.clock = ctx  # the opt-in wall clock the stages read
        self.budgets = opts.stage_budgets()
        self.work = Work(ctx)
        n = problem.n_robots
        rule = claim_rule(problem)
        self.frames = [robot_frame(problem, i, rule) for i in range(n)]
        self.const = constant_term(problem)
        self.paths = list(ctx.warm)
        self.inc_cols = [columns_of(self.frames[i], [self.paths[i]]) for i in range(n)]
        self.pools = []
        for i in range(n):
            self.pools.append(enumerate_paths(problem, i, keep_top=opts.advanced.pool,
                                              max_nodes=self.budgets.prefixes,
                                              frame=self.frames[i], clock=ctx))
            self.work["prefixes"] += self.pools[-1].nodes
        self.top = [p.value_bound for p in self.pools]
        robots = interaction_groups(self.frames, rule)
        multi = sum(1 for g in robots if len(g) > 1)
        self.tau = 0.99 * opts.gap_tol * max(abs(ctx.warm_objective), 1e-9) / max(multi, 1)
        self.memory = memory if opts.advanced.team_memory else None
        self.team_duals: list = []  # the branch-and-price groups' multipliers (for memory)
        big = opts.advanced.teams_from
        self.groups = [(TeamGroup if len(g) >= big else Group)(self, g) for g in robots]

    @property
    def value(self) -> float:
        """C plus the groups' values: the model's J of ``paths``."""
        return self.const + sum(g.value for g in self.groups)

    @property
    def bound(self) -> float:
        """C plus the groups' bounds: an upper bound on J."""
        return self.const + sum(g.bound for g in self.groups)

    def report(self, stage: str) -> None:
        self.ctx.progress(stage, self.value, self.bound, self.work.total())

    def run(self) -> list[dict]:
        """Solve every group; returns the groups' ``info``."""
        self.report("pools")
        infos = [g.solve() for g in self.groups]
        self.report("done")
        return infos

    def remember(self, memory: TeamMemory) -> None:
        """Keep this call's step, paths and multipliers in ``memory`` (for the next call)."""
        memory.step, memory.shape = int(self.problem.step), tuple(self.problem.shape)
        memory.paths = [np.asarray(p).copy() for p in self.paths]
        memory.duals = list(self.team_duals)

    def best_paths(self) -> list[np.ndarray]:
        """The current paths, one per robot (each group's best)."""
        return list(self.paths)
