"""The "milp" backend: the time-expanded MILP with tangent cuts of exp, in HiGHS, alone.

The program is :class:`~saropt.formulations.milp.MilpFormulation`; the rounds of
cut refinement are :func:`saropt.solvers.tangent_milp.solve_tangent_milp` and the
library handle :class:`saropt.solvers.highs_engine.HighsEngine`.  The warm start
is the MIP start; nothing else searches for paths (the heuristic-then-MILP
combination is the "hybrid" backend).  The bound is the MILP dual bound plus the
model's truncation error.  Budget: ``node_limit`` nodes per round and
``refine_rounds`` re-solves; work is counted in nodes.
"""

from __future__ import annotations

from typing import ClassVar

from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.base import SearchContext, SearchOutcome, Solver, SolverOptions
from saropt.solvers.highs_engine import HIGHS_FAILURES, HighsEngine, HighsParameters
from saropt.solvers.tangent_milp import solve_tangent_milp

__all__ = ["HighsMilpSolver", "MilpOptions"]


class MilpOptions(SolverOptions, HighsParameters):
    """Options of the "milp" backend: the shared ones and :class:`HighsParameters`."""


class HighsMilpSolver(Solver):
    """The supervisory MILP in HiGHS (see the module docstring)."""

    name: ClassVar[str] = "milp"
    description: ClassVar[str] = "time-expanded MILP with tangent cuts of exp, HiGHS"
    requires: ClassVar[tuple[str, ...]] = ("highspy",)
    gives_bound: ClassVar[bool] = True
    exact: ClassVar[bool] = True
    anytime: ClassVar[bool] = True
    Options: ClassVar[type[SolverOptions]] = MilpOptions
    budgets: ClassVar[dict] = {
        "small": {"node_limit": 1, "refine_rounds": 0, "sub_mips": False},
        "default": {"node_limit": 1, "refine_rounds": 1, "sub_mips": False},
        "large": {"node_limit": 100, "refine_rounds": 3, "sub_mips": True},
    }
    work_unit: ClassVar[str] = "nodes"
    failures: ClassVar[tuple] = HIGHS_FAILURES

    def _search(self, problem: SupervisorProblem, ctx: SearchContext) -> SearchOutcome:
        return solve_tangent_milp(problem, ctx, HighsEngine, ctx.warm)
