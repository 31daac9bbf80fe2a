"""The "local" backend: the warm start unchanged, scored by the evaluator.

It is the reference every other backend must match or beat, and what the
cooperative controller falls back on: the robots' own (local) paths.  A warm
start longer than the horizon is truncated; an infeasible one is repaired
(:func:`saropt.formulations.repair.repair`); no warm start means the stay paths.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from saropt.formulations.evaluator import evaluate
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import repair
from saropt.solvers.base import Solver, SolveResult, SolveStatus

__all__ = ["WarmStartSolver"]


class WarmStartSolver(Solver):
    """Return the (repaired) warm start; status FEASIBLE."""

    name: ClassVar[str] = "local"
    description: ClassVar[str] = "the warm start (local paths) unchanged, repaired if infeasible"
    requires: ClassVar[tuple[str, ...]] = ()
    gives_bound: ClassVar[bool] = False
    exact: ClassVar[bool] = False
    supports_chance: ClassVar[bool] = True
    anytime: ClassVar[bool] = False

    def __init__(self, **options) -> None:
        if options:
            raise ValueError(
                f"the 'local' solver takes no options, got {', '.join(sorted(options))}")
        super().__init__()

    def _solve(self, problem: SupervisorProblem, warm_start: Sequence[np.ndarray] | None,
               time_limit_s: float, t0: float) -> SolveResult:
        """The repaired warm start and its exact J."""
        given = [np.asarray(p, dtype=int).reshape(-1, 2) for p in warm_start] \
            if warm_start is not None else None
        paths = repair(problem, given)
        changed = given is None or len(given) != len(paths) or any(
            a.shape != b.shape or (a != b).any() for a, b in zip(given, paths))
        ev = evaluate(problem, paths)
        if ev.violations:
            raise RuntimeError(f"repair left violations: {'; '.join(ev.violations)}")
        msg = "warm start repaired" if changed and given is not None else (
            "no warm start: stay paths" if given is None else "warm start unchanged")
        return SolveResult(SolveStatus.FEASIBLE, tuple(paths), ev.objective, None,
                           time.perf_counter() - t0, 0, self.name, msg,
                           {"repaired": bool(changed and given is not None)})
