"""The ``paths`` backend: the supervisor's program solved exactly over path columns, with a proof.

:class:`PathsSolver` fills the solver template's ``_search`` with a
:class:`~saropt.solvers.paths.search.PathsSearch` from the repaired warm start; the
template scores the paths, checks the bound and sets the status.  The instance keeps
the last call's paths and multipliers for the branch-and-price groups of the next call
(:class:`~saropt.solvers.paths.team_group.TeamMemory`; ``advanced.team_memory``).
"""

from __future__ import annotations

from typing import ClassVar

from saropt.formulations.evaluator import evaluate
from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.base import (
    OptionalPart,
    SearchContext,
    SearchOutcome,
    Solver,
    SolverOptions,
    relative_gap,
)
from saropt.solvers.blas_threads import blas_threads
from saropt.solvers.highs_engine import HIGHS_FAILURES
from saropt.solvers.paths.failures import HighsFailure
from saropt.solvers.paths.options import PRESETS, PathsOptions
from saropt.solvers.paths.search import PathsSearch
from saropt.solvers.paths.team_group import TeamMemory

__all__ = ["PathsSolver"]


class PathsSolver(Solver):
    """Exact path-column formulation with a proven bound (see :mod:`saropt.solvers.paths`)."""

    name: ClassVar[str] = "paths"
    description: ClassVar[str] = ("path columns: pair search (2 robots), HiGHS master with "
                                  "tangent cuts (3), priced column generation and branch and "
                                  "bound (4+); proves its bound")
    requires: ClassVar[tuple[str, ...]] = ("highspy",)
    gives_bound: ClassVar[bool] = True
    exact: ClassVar[bool] = True
    supports_chance: ClassVar[bool] = True
    anytime: ClassVar[bool] = True
    Options: ClassVar[type[SolverOptions]] = PathsOptions
    work_unit: ClassVar[str] = ("prefixes + pairs + response bounds + master nodes + cut rounds"
                                " + column-generation LPs + pricing labels + branch-and-price "
                                "LPs, their simplex work (iterations x nonzeros / 1000) and "
                                "nodes + neighbourhood-search work")
    budgets: ClassVar[dict[str, dict]] = PRESETS
    optional_parts: ClassVar[tuple[OptionalPart, ...]] = (
        OptionalPart("advanced.master", "scip", ("pyscipopt",)),)
    failures: ClassVar[tuple] = (HighsFailure, *HIGHS_FAILURES)

    def _search(self, problem: SupervisorProblem, ctx: SearchContext) -> SearchOutcome:
        """The search from the repaired warm start, within the options' budgets."""
        memory = self.__dict__.setdefault("_team_memory", TeamMemory())
        with blas_threads(ctx.options.threads):
            search = PathsSearch(problem, ctx, memory)
            groups = search.run()
        if ctx.options.advanced.team_memory:
            search.remember(memory)
        paths = search.best_paths()
        gap = relative_gap(search.bound, evaluate(problem, paths).objective)
        proved = gap <= ctx.options.gap_tol
        if not proved:
            ctx.note(f"gap {gap:.3g} above gap_tol {ctx.options.gap_tol:g}")
        work = search.work
        return SearchOutcome(
            candidates=[paths], bound=search.bound, work=work.total(),
            budget_exhausted=not proved and not work.timed_out, timed_out=work.timed_out,
            iterations=int(work["master_rounds"]),
            info={"work": dict(work.count), "groups": groups})
