"""Supervisory solver backends behind one interface (imported as ``saropt.solvers``)."""

from saropt.solvers.base import Solver, SolveResult, SolverUnavailable, SolveStatus
from saropt.solvers.registry import available_solvers, get_solver_class, make_solver, solver_names

__all__ = [
           "SolveResult",
           "SolveStatus",
           "Solver",
           "SolverUnavailable",
           "available_solvers",
           "get_solver_class",
           "make_solver",
           "solver_names",
]
