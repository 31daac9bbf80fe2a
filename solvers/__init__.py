"""Supervisory solver backends behind one template (imported as ``saropt.solvers``).

A backend subclasses :class:`Solver` and implements ``_search`` (see
:mod:`saropt.solvers.base`); backends are found by name through :mod:`saropt.registry`.
"""

from saropt.solvers.base import (
    BUDGETS,
    InjectedFault,
    InvalidBound,
    NothingFound,
    SearchContext,
    SearchOutcome,
    Solver,
    SolveResult,
    SolverError,
    SolverOptionError,
    SolverOptions,
    SolverUnavailable,
    SolveStatus,
)

__all__ = ["BUDGETS", "InjectedFault", "InvalidBound", "NothingFound", "SearchContext",
           "SearchOutcome", "SolveResult", "SolveStatus", "Solver", "SolverError",
           "SolverOptionError", "SolverOptions", "SolverUnavailable"]
