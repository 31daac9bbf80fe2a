"""Supervisory solver backends behind one interface (imported as ``saropt.solvers``).

Backends are found by name through :mod:`saropt.registry`.
"""

from saropt.solvers.base import Solver, SolveResult, SolverUnavailable, SolveStatus

__all__ = ["SolveResult", "SolveStatus", "Solver", "SolverUnavailable"]
