"""Supervisory solver backends behind one interface (imported as ``saropt.solvers``)."""

from saropt.solvers.base import SolveResult, SolveStatus, Solver, SolverUnavailable
from saropt.solvers.registry import available_solvers, get_solver_class, make_solver, solver_names

__all__ = ["Solver", "SolveResult", "SolveStatus", "SolverUnavailable", "available_solvers",
           "get_solver_class", "make_solver", "solver_names"]
