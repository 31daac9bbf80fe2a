"""saropt: mission planning for search-and-rescue robots with imperfect, non-identical sensors.

The public API::

    import saropt
    scn = saropt.load_scenario("scenario.yaml")        # or a dict, or None: the built-in default
    result = saropt.run(scn, controller="cooperative", steps=100, seed=1)  # solver: paths
    result.final_certainty_percent, result.certainty   # metrics as attributes, series as arrays
    result.save("out/")                                # the output contract of `saropt solve`
    saropt.register_solver("mine", "mypkg.module:MySolver")
    saropt.solve(saropt.SupervisorProblem.load("problem.npz"), solver="mine")

Names are imported on first use, so ``import saropt`` stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "load_scenario": "saropt.api",
    "run": "saropt.api",
    "solve": "saropt.api",
    "RunResult": "saropt.api",
    "Scenario": "saropt.world.scenario",
    "register_solver": "saropt.registry",
    "register_controller": "saropt.registry",
    "SupervisorProblem": "saropt.formulations.problem",
    "Solver": "saropt.solvers.base",
    "SolveResult": "saropt.solvers.base",
    "SolveStatus": "saropt.solvers.base",
    "SolverError": "saropt.errors",
    "Controller": "saropt.controllers.base",
    "InputError": "saropt.errors",
}

__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'saropt' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
