"""The ``paths`` backend: the supervisor's program solved exactly over path columns, with a proof.

The column model (columns, values, claims, the master program, the Lagrangian
bound) is in ``saropt.formulations`` (``path_columns``, ``path_set``,
``path_claims``, ``path_master``, ``path_lagrange``); the search is here:

- :mod:`.solver`: :class:`PathsSolver`, the backend (fills the template's ``_search``);
- :mod:`.options`: :class:`PathsOptions`, the work budget and its share rule, the presets;
- :mod:`.search`: the whole-problem search (frames, pools, interaction groups, the trace);
- :mod:`.group`: one group of interacting robots and its stages, as methods;
- :mod:`.frame`: a robot's window plus the enumeration's tables;
- :mod:`.enumerate`: the per-robot branch and bound over prefixes;
- :mod:`.heuristics`: coordinate ascent and best responses (the incumbent);
- :mod:`.fixing`: response bounds and the star relaxation's best responses;
- :mod:`.pairs`: best-first pair search (two robots);
- :mod:`.master`: the master program in HiGHS or SCIP with tangent cuts;
- :mod:`.colgen`: column generation for the Lagrangian bound of large groups;
- :mod:`.work`: work counters and the opt-in clock; :mod:`.failures`: declared failures.
"""

from saropt.solvers.paths.failures import HighsFailure
from saropt.solvers.paths.options import PathsAdvanced, PathsOptions
from saropt.solvers.paths.solver import PathsSolver

__all__ = ["HighsFailure", "PathsAdvanced", "PathsOptions", "PathsSolver"]
