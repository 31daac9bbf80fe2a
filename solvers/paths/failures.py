"""The declared failures of the ``paths`` backend."""

from __future__ import annotations

from saropt.solvers.base import SolverError

__all__ = ["HighsFailure"]


class HighsFailure(SolverError):
    """HiGHS rejected a program of the ``paths`` backend or could not solve it."""
