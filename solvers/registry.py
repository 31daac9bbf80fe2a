"""Solver backends by name, imported lazily so a missing library costs nothing until used."""

from __future__ import annotations

import importlib

from saropt.solvers.base import Solver, SolverUnavailable

__all__ = ["SOLVERS", "available_solvers", "get_solver_class", "make_solver", "solver_names"]

# name -> "module:Class" (relative to saropt.solvers)
SOLVERS: dict[str, str] = {
    "milp": "milp_highs:HighsMilpSolver",
    "scip": "milp_scip:ScipMilpSolver",
    "relax": "relax_cvxpy:ConvexRelaxationSolver",
    "nlp": "nlp_casadi:CasadiNlpSolver",
    "pattern": "pattern:PatternSearchSolver",
    "search": "local_search:IteratedLocalSearchSolver",
    "local": "warm:WarmStartSolver",
    "paths": "paths:PathsSolver",
}


def solver_names() -> list[str]:
    return list(SOLVERS)


def get_solver_class(name: str) -> type[Solver]:
    """The backend class registered under ``name``; ValueError listing the known names."""
    try:
        target = SOLVERS[name]
    except KeyError:
        raise ValueError(
            f"unknown solver {name!r}; known solvers: {', '.join(SOLVERS)}"
        ) from None
    module, cls = target.split(":")
    return getattr(importlib.import_module(f"saropt.solvers.{module}"), cls)


def make_solver(name: str, **options) -> Solver:
    """An instance of backend ``name``; SolverUnavailable if its library is missing."""
    cls = get_solver_class(name)
    if not cls.is_available():
        raise SolverUnavailable(
            f"solver {name!r} needs {', '.join(cls.requires)}, which is not installed"
        )
    return cls(**options)


def available_solvers() -> list[str]:
    """The names of the backends whose libraries are installed."""
    out = []
    for name in SOLVERS:
        try:
            if get_solver_class(name).is_available():
                out.append(name)
        except ImportError:
            continue
    return out
