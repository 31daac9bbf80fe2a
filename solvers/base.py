"""The interface every supervisory solver backend implements."""

from __future__ import annotations

import enum
import importlib.util
import time
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from saropt.errors import InputError
from saropt.formulations.problem import SupervisorProblem

__all__ = ["InjectedFault", "InvalidBound", "SolveResult", "SolveStatus", "Solver", "SolverError",
           "SolverUnavailable"]


class SolveStatus(enum.Enum):
    """How a solve ended."""

    OPTIMAL = "optimal"          # proven optimal (within the backend's gap tolerance)
    FEASIBLE = "feasible"        # a feasible incumbent, optimality not proven
    TIME_LIMIT = "time_limit"    # stopped by the time limit with an incumbent
    INFEASIBLE = "infeasible"    # the program has no feasible point
    FAILED = "failed"            # no usable result (error, no incumbent)

    @property
    def has_solution(self) -> bool:
        return self in (SolveStatus.OPTIMAL, SolveStatus.FEASIBLE, SolveStatus.TIME_LIMIT)


class SolverUnavailable(InputError):
    """The backend's library is not installed (or not usable here)."""


class SolverError(RuntimeError):
    """A failure a backend declares: the local paths stay in force and the call counts as failed."""


class InjectedFault(SolverError):
    """A solver error injected by ``faults.solver_error_rate``."""


class InvalidBound(SolverError):
    """A backend reported an upper bound below the exact J of paths it returned."""


@dataclass(frozen=True)
class SolveResult:
    """The outcome of one solve.

    ``objective`` is the evaluator's exact J of ``paths`` (never the backend's own
    model value); ``bound`` an upper bound on the optimum where the method gives
    one; ``gap = (bound - objective) / max(|bound|, 1e-9)`` as a fraction.
    """

    status: SolveStatus
    paths: tuple[np.ndarray, ...]
    objective: float
    bound: float | None = None
    wall_time_s: float = 0.0
    iterations: int = 0
    solver: str = ""
    message: str = ""
    info: dict = field(default_factory=dict)
    work: int = 0

    @property
    def gap(self) -> float | None:
        if self.bound is None or not np.isfinite(self.objective):
            return None
        return max(0.0, (self.bound - self.objective) / max(abs(self.bound), 1e-9))


class Solver(ABC):
    """A supervisory solver backend.

    Subclasses set ``name``, the capability flags and ``requires`` (import names
    checked with :func:`importlib.util.find_spec`, without importing them).
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""
    requires: ClassVar[tuple[str, ...]] = ()
    gives_bound: ClassVar[bool] = False
    exact: ClassVar[bool] = False          # proves optimality of the program it solves
    supports_chance: ClassVar[bool] = True
    anytime: ClassVar[bool] = False

    def __init__(self, **options) -> None:
        self.options = dict(options)

    @classmethod
    def is_available(cls) -> bool:
        return all(importlib.util.find_spec(m) is not None for m in cls.requires)

    def solve(
        self,
        problem: SupervisorProblem,
        warm_start: Sequence[np.ndarray] | None = None,
        time_limit_s: float = 1.0,
        fault: Exception | None = None,
    ) -> SolveResult:
        """Solve ``problem``; ``warm_start`` are feasible paths (one per robot) if given.

        Never raises for a solver failure: an exception inside the backend becomes a
        result with status FAILED and the exception in its message.
        """
        t0 = time.perf_counter()
        if fault is not None:
            return self._failed(problem, warm_start, t0, fault)
        try:
            return self._solve(problem, warm_start, float(time_limit_s), t0)
        except Exception as exc:  # noqa: BLE001 -- a backend never raises for a solver failure
            return self._failed(problem, warm_start, t0, exc)

    @abstractmethod
    def _solve(self, problem: SupervisorProblem, warm_start: Sequence[np.ndarray] | None,
               time_limit_s: float, t0: float) -> SolveResult:
        """The backend's solve; ``t0`` is ``time.perf_counter()`` when :meth:`solve` started."""

    def _failed(self, problem: SupervisorProblem, warm_start: Sequence[np.ndarray] | None,
                t0: float, exc: Exception) -> SolveResult:
        """The FAILED result of a backend that raised ``exc``."""
        return SolveResult(SolveStatus.FAILED, (), float("-inf"), None, time.perf_counter() - t0,
                           0, self.name, f"{type(exc).__name__}: {exc}")
