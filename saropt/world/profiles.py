"""Named profiles of a scenario: sets of defaults that explicit keys of the file override.

A scenario file may say ``profile: paper`` or ``profile: saropt`` (the default).  A
profile is a partial scenario mapping merged *under* the file: every key the file
writes wins, every key it leaves out takes the profile's value, and keys neither
sets take the schema's defaults.  docs/profiles.md gives the two side by side.

- ``saropt``: the schema's own defaults, i.e. this toolkit's choices (exact
  branch-and-bound local planner, e_v terms on the compressed scale of
  ``(1 - eta) exp(-r)``, the certified ``paths`` supervisor backend on its default
  work budget);
- ``paper``: as close to the paper's text as it allows -- the A* + Yen local
  planner (section 3.1.2), e_v terms spread linearly over [0, 1] like those of the
  other inputs (Fig. 4), pattern search without restarts as the supervisor and
  pure-MPC solver (section 4) with a deterministic evaluation budget
  (:data:`PAPER_MAX_EVALUATIONS`, calibrated as docs/profiles.md describes).

The profile's ``supervisor.solver_options`` belong to its solver: a file that
names another ``solver`` does not inherit them.
"""

from __future__ import annotations

import copy
from typing import Any

from saropt.world.merge import deep_merge

__all__ = [
    "DEFAULT_PROFILE",
    "PAPER_E_V",
    "PAPER_MAX_EVALUATIONS",
    "PAPER_PATTERN_OPTIONS",
    "PROFILES",
    "apply_profile",
    "deep_merge",
]

DEFAULT_PROFILE = "saropt"

PAPER_MAX_EVALUATIONS = 600
"""Black-box evaluations per pattern-search call in the ``paper`` profile (see docs/profiles.md)."""

PAPER_PATTERN_OPTIONS: dict[str, Any] = {
    "restarts": False,
    "initial_step": 1.0,
    "min_step": 1e-6,
    "max_step": 1000.0,
    "expand": 2.0,
    "contract": 0.5,
}
"""Pattern search as MATLAB's ``patternsearch`` runs it by default (the paper's solver,
"manual tuning with respect to the default settings"): no restarts, initial mesh 1,
mesh tolerance 1e-6, expansion 2, contraction 0.5, no maximum mesh size (the box
bounds clip it)."""

PAPER_E_V: dict[str, list[float]] = {
    "low": [0.0, 0.0, 0.2, 0.45],
    "medium": [0.2, 0.45, 0.55, 0.8],
    "high": [0.55, 0.8, 1.0, 1.0],
}
"""e_v terms on the linear scale of [0, 1], the same trapezoids as the scan certainty's."""

PROFILES: dict[str, dict[str, Any]] = {
    "saropt": {},
    "paper": {
        "planner": {"method": "yen"},
        "fuzzy": {"e_v": PAPER_E_V},
        "solver": "pattern",
        "supervisor": {
            "solver_options": dict(PAPER_PATTERN_OPTIONS, max_evaluations=PAPER_MAX_EVALUATIONS),
        },
    },
}
"""profile name -> the partial scenario mapping it sets (YAML key names)."""


def apply_profile(data: dict) -> dict:
    """The scenario mapping ``data`` with its profile's defaults filled in.

    An unknown profile name is returned unchanged (the schema reports it).
    """
    name = data.get("profile", DEFAULT_PROFILE)
    if not isinstance(name, str) or name not in PROFILES:
        return data
    prof = PROFILES[name]
    if not prof:
        return data
    prof = copy.deepcopy(prof)
    if "solver" in data and data["solver"] != prof.get("solver", data["solver"]):
        prof.get("supervisor", {}).pop("solver_options", None)
    return deep_merge(prof, data)
