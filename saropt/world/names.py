"""The built-in controller and solver names, and the default backends: plain data.

Importing this module loads nothing else, so the command line can name the built-ins
in its help without importing a controller, a backend or its library.
"""

from __future__ import annotations

__all__ = ["COMPARE_SOLVERS", "CONTROLLER_TARGETS", "DEFAULT_SOLVER", "SOLVER_TARGETS"]

CONTROLLER_TARGETS: dict[str, str] = {
    "cooperative": "saropt.controllers.cooperative:CooperativeController",
    "selfish": "saropt.controllers.selfish:SelfishController",
    "pure_mpc": "saropt.controllers.pure_mpc:PureMpcController",
    "acs": "saropt.controllers.acs:AntColonyController",
    "exhaustive": "saropt.controllers.exhaustive:ExhaustiveController",
}
"""Built-in controller name -> ``"module:Class"`` (resolved by :mod:`saropt.registry`)."""

SOLVER_TARGETS: dict[str, str] = {
    "paths": "saropt.solvers.paths:PathsSolver",
    "milp": "saropt.solvers.milp_highs:HighsMilpSolver",
    "scip": "saropt.solvers.milp_scip:ScipMilpSolver",
    "relax": "saropt.solvers.relax_cvxpy:ConvexRelaxationSolver",
    "nlp": "saropt.solvers.nlp_casadi:CasadiNlpSolver",
    "pattern": "saropt.solvers.pattern:PatternSearchSolver",
    "hybrid": "saropt.solvers.hybrid:SearchThenMilpSolver",
    "search": "saropt.solvers.local_search:IteratedLocalSearchSolver",
    "local": "saropt.solvers.warm:WarmStartSolver",
}
"""Built-in solver backend name -> ``"module:Class"`` (resolved by :mod:`saropt.registry`)."""

DEFAULT_SOLVER = "paths"
"""The supervisor's backend when a scenario names none (and of :func:`saropt.solve`)."""

COMPARE_SOLVERS: tuple[str, ...] = ("paths", "search", "pattern", "relax", "milp", "local")
"""The backends ``saropt compare`` runs unless told: the exact default, the anytime
heuristics, a relaxation, the time-expanded MILP and the warm start itself (the slow
cross-check ``scip`` and the combinations ``hybrid`` and ``nlp`` are asked for by name)."""
