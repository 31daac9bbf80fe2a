"""The "local" backend: the warm start unchanged, scored by the evaluator.

It is the reference every other backend must match or beat, and what the
cooperative controller falls back on: the robots' own (local) paths.  A warm
start longer than the horizon is truncated; an infeasible one is repaired
(:func:`saropt.formulations.repair.repair`, done by :meth:`Solver.solve`); no
warm start means the stay paths.  It does no work, so its budgets are empty.
"""

from __future__ import annotations

from typing import ClassVar

from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.base import SearchContext, SearchOutcome, Solver

__all__ = ["WarmStartSolver"]


class WarmStartSolver(Solver):
    """Return the (repaired) warm start; status FEASIBLE."""

    name: ClassVar[str] = "local"
    description: ClassVar[str] = "the warm start (local paths) unchanged, repaired if infeasible"

    def _search(self, problem: SupervisorProblem, ctx: SearchContext) -> SearchOutcome:
        """The repaired warm start as the one candidate."""
        if not ctx.warm_given:
            ctx.note("no warm start: stay paths")
        else:
            ctx.note("warm start repaired" if ctx.warm_repaired else "warm start unchanged")
        return SearchOutcome(candidates=[ctx.warm], info={"repaired": ctx.warm_repaired})
