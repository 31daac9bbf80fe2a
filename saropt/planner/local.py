"""A robot's local path planner (section 3.1.2): the best-graded path in its perception field."""

from __future__ import annotations

import numpy as np

from saropt.planner.bnb import bnb_best_path
from saropt.planner.params import PathResult, PlannerParams
from saropt.planner.yen import yen_best_path

__all__ = ["PathResult", "PlannerParams", "best_path"]

_METHODS = {"bnb": bnb_best_path, "yen": yen_best_path}


def best_path(
    rho: np.ndarray,
    free: np.ndarray,
    region: np.ndarray,
    start: tuple[int, int],
    params: PlannerParams | None = None,
) -> PathResult:
    """Best path from ``start`` through free cells of ``region`` by grade (eq. 10).

    ``params.method`` selects the exact branch-and-bound (``"bnb"``, default) or the
    paper's Yen k-shortest-paths reference (``"yen"``).  Returns a
    :class:`~saropt.planner.params.PathResult`, unpackable as ``(path, grade)``.
    """
    params = PlannerParams() if params is None else params
    return _METHODS[params.method](rho, free, region, start, params)
