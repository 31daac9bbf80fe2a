"""The "search" backend: iterated local search on the exact objective J.

The search itself is :class:`saropt.solvers.ils.IteratedLocalSearch` (starts,
descent over the neighbourhoods of :mod:`saropt.solvers.neighbourhoods`, kicks);
its budget is ``max_iterations`` kicks.  No bound.
"""

from __future__ import annotations

from typing import ClassVar

from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.base import SearchContext, SearchOutcome, Solver, SolverOptions
from saropt.solvers.ils import IlsParameters, IteratedLocalSearch

__all__ = ["IteratedLocalSearchSolver", "SearchOptions"]


class SearchOptions(SolverOptions, IlsParameters):
    """Options of "search": the shared ones and :class:`~saropt.solvers.ils.IlsParameters`."""


class IteratedLocalSearchSolver(Solver):
    """Iterated local search with exact incremental J (see :mod:`saropt.solvers.ils`)."""

    name: ClassVar[str] = "search"
    description: ClassVar[str] = "iterated local search on the exact J (multi-start, anytime)"
    anytime: ClassVar[bool] = True
    Options: ClassVar[type[SolverOptions]] = SearchOptions
    budgets: ClassVar[dict] = {"small": {"max_iterations": 10},
                               "default": {"max_iterations": 100},
                               "large": {"max_iterations": 1000}}
    work_unit: ClassVar[str] = "kicks"

    def _search(self, problem: SupervisorProblem, ctx: SearchContext) -> SearchOutcome:
        opt = ctx.options
        run = IteratedLocalSearch(problem, opt, opt.seed, ctx.out_of_time).run(ctx.warm)
        ctx.note(f"{run.starts} starts, {run.kicks} kicks, {run.evaluations} candidate evaluations")
        return SearchOutcome(
            candidates=[run.paths], work=run.kicks, iterations=run.kicks,
            budget_exhausted=run.budget_exhausted, timed_out=run.timed_out,
            info={"starts": run.starts, "candidate_evaluations": run.evaluations,
                  "model_objective": run.value})
