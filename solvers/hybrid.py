"""The "hybrid" backend: iterated local search first, then the HiGHS MILP from its paths.

The search (:class:`saropt.solvers.ils.IteratedLocalSearch`, ``max_iterations``
kicks) finds paths; they are the MIP start of the tangent-cut MILP
(:func:`saropt.solvers.tangent_milp.solve_tangent_milp` with
:class:`saropt.solvers.highs_engine.HighsEngine`, ``node_limit`` nodes per round),
which tries to improve them and proves a bound.  Both the search's paths and the
MILP's incumbents are candidates; ``info["found_by"]`` says which part found the
returned paths.  Work is counted in MILP nodes; ``info["kicks"]`` has the search's.
"""

from __future__ import annotations

from typing import ClassVar

from saropt.formulations.evaluator import evaluate
from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.base import SearchContext, SearchOutcome, Solver, SolverOptions
from saropt.solvers.highs_engine import HIGHS_FAILURES, HighsEngine, HighsParameters
from saropt.solvers.ils import IlsParameters, IteratedLocalSearch
from saropt.solvers.tangent_milp import solve_tangent_milp

__all__ = ["HybridOptions", "SearchThenMilpSolver"]


class HybridOptions(SolverOptions, IlsParameters, HighsParameters):
    """Options of "hybrid": the shared ones, the search's (:class:`IlsParameters`) and the
    MILP's (:class:`HighsParameters`)."""


class SearchThenMilpSolver(Solver):
    """Iterated local search, then the MILP warm-started by its paths (see the module docstring)."""

    name: ClassVar[str] = "hybrid"
    description: ClassVar[str] = "iterated local search, then the HiGHS MILP from its paths"
    requires: ClassVar[tuple[str, ...]] = ("highspy",)
    gives_bound: ClassVar[bool] = True
    exact: ClassVar[bool] = True
    anytime: ClassVar[bool] = True
    Options: ClassVar[type[SolverOptions]] = HybridOptions
    budgets: ClassVar[dict] = {
        "small": {"max_iterations": 10, "node_limit": 1, "refine_rounds": 0, "sub_mips": False},
        "default": {"max_iterations": 50, "node_limit": 1, "refine_rounds": 0, "sub_mips": False},
        "large": {"max_iterations": 500, "node_limit": 100, "refine_rounds": 3, "sub_mips": True},
    }
    work_unit: ClassVar[str] = "nodes"
    failures: ClassVar[tuple] = HIGHS_FAILURES

    def _search(self, problem: SupervisorProblem, ctx: SearchContext) -> SearchOutcome:
        opt = ctx.options
        run = IteratedLocalSearch(problem, opt, opt.seed, ctx.out_of_time).run(ctx.warm)
        ctx.note(f"search: {run.starts} starts, {run.kicks} kicks")
        found = evaluate(problem, run.paths).objective
        start = run.paths if found >= ctx.warm_objective else ctx.warm
        out = solve_tangent_milp(problem, ctx, HighsEngine, start)
        milp_best = max((evaluate(problem, c).objective for c in out.candidates), default=-1e300)
        out.candidates.append(run.paths)
        out.info.update(kicks=run.kicks, search_objective=found,
                        found_by="milp" if milp_best > found else "search")
        out.timed_out = out.timed_out or run.timed_out
        return out
