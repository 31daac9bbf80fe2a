"""Path grading of the local controllers, eq. 8-10.

A path ``P = (p_0, ..., p_{l-1})`` starts at the robot's current cell.  Its
exploration degree (eq. 8) discounts the priority of the cell visited ``j``
steps from now by ``lambda**j`` -- the exponent counts from the current step
(the paper's absolute exponent ``lambda**k`` would vanish after a few dozen
steps).  Its grade (eq. 10) trades travel time ``l`` against exploration.
"""

from __future__ import annotations

import numpy as np

__all__ = ["exploration_degree", "grade", "path_grade"]


def exploration_degree(rho_along: np.ndarray, lam: float) -> float:
    """eps(P) = sum_j lambda**j * rho(p_j) for the priorities met along the path (eq. 8)."""
    rho_along = np.asarray(rho_along, dtype=float)
    return float(np.sum(lam ** np.arange(rho_along.size) * rho_along))  # eq. 8


def grade(length: int, eps: float, c1: float, c2: float) -> float:
    """g(P) = -c1 * l(P) + c2 * eps(P) (eq. 10)."""
    return -c1 * length + c2 * eps  # eq. 10


def path_grade(path: np.ndarray, rho: np.ndarray, lam: float, c1: float, c2: float) -> float:
    """Grade of ``path`` (an ``(l, 2)`` array of cells, ``p_0`` first) on priority map ``rho``."""
    path = np.asarray(path, dtype=int).reshape(-1, 2)
    return grade(len(path), exploration_degree(rho[path[:, 0], path[:, 1]], lam), c1, c2)
