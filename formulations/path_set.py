"""The path-set formulation: J, feasibility and bounds of a choice of one column per robot.

With each robot's paths as columns (:mod:`path_columns`) the supervisor's program is
to choose one path per robot.  In terms of the pieces of the chosen paths
``P_1..P_N``, with ``g_i(q) = 1 - F_i(P_i)(q)`` the detection probabilities,

    J = C + sum_i a_i(P_i) - w2 * sum_q z_q [ sum_i g_i(q) - (1 - prod_i (1 - g_i(q))) ]

where ``C`` is J's constant (0 in the normalised form, ``w2 * (cells - sum z)``
for objective (11) verbatim).  The bracket -- the certainty that more than one
robot would add to the same cell, counted once too often -- is never negative,
so ``C + sum_i max a_i`` bounds J from above; for two robots it is
``g_1(q) g_2(q)``.  The paths are feasible for victim exclusivity (12c) when
their claim masks are pairwise disjoint (:mod:`path_claims`).

*Fixing test*: a path P of robot i with
``a_i(P) < J_inc - C - sum_{k != i} max a_k`` is in no solution better than a
known ``J_inc`` (the penalty only lowers J), so it can be dropped.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from saropt.formulations.path_columns import RobotPaths, RobotWindow
from saropt.formulations.problem import SupervisorProblem

__all__ = [
    "FIX_TOL",
    "constant_term",
    "fixing_threshold",
    "joint_value",
    "separable_overlap_bounds",
    "shared_cells",
]

FIX_TOL = 1e-9  # relative slack of the fixing test: rounding never drops a path


def constant_term(problem: SupervisorProblem) -> float:
    """C: the part of J no path changes (0 when normalised)."""
    if problem.normalise:
        return 0.0
    return float(problem.w2 * (problem.z.size - problem.z.sum()))


def fixing_threshold(value_bounds: Sequence[float], robot: int, incumbent: float,
                     constant: float) -> float:
    """The least a_i(P) robot ``robot``'s path needs to be in a solution better than ``incumbent``."""
    others = sum(b for k, b in enumerate(value_bounds) if k != robot)
    thr = incumbent - constant - others
    return thr - FIX_TOL * (1.0 + abs(thr))


def shared_cells(a: RobotWindow, b: RobotWindow) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid cells with z > 0 in both windows: their window ids in ``a``, in ``b``, and z."""
    ca = np.flatnonzero((a.cell_of >= 0) & (a.z > 0))
    cb = np.flatnonzero((b.cell_of >= 0) & (b.z > 0))
    common, ia, ib = np.intersect1d(a.cell_of[ca], b.cell_of[cb], assume_unique=True,
                                    return_indices=True)
    return ca[ia], cb[ib], a.z[ca[ia]]


def joint_value(problem: SupervisorProblem, columns: Sequence[RobotPaths],
                choice: Sequence[int]) -> float:
    """``sum_i a_i(P_i)`` minus the overlap penalty for one chosen column per entry of
    ``columns`` (robots of one group; J without C when the group is every robot)."""
    lx, ly = problem.shape
    det_sum = np.zeros(lx * ly)
    miss = np.ones(lx * ly)
    total = 0.0
    for r, k in zip(columns, choice):
        k = int(k)
        fr = r.frame
        on = fr.cell_of >= 0
        g = r.footprints([k])[0][on]
        det_sum[fr.cell_of[on]] += g
        miss[fr.cell_of[on]] *= 1.0 - g
        total += float(r.value[k])
    z = problem.z.ravel()
    return total - problem.w2 * float(z @ (det_sum - (1.0 - miss)))


def separable_overlap_bounds(g1: np.ndarray, g2: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Lower bounds on the overlap penalty of two robots' paths that separate into a term per path.

    ``g1`` ``(n1, k)``: the detection probabilities of robot 1's paths on the k cells
    both robots sense; ``g2`` ``(n2, k)``: robot 2's, each cell's column times
    ``w2 z_q``.  The penalty of a pair is ``pen(P, Q) = g1[P] . g2[Q]`` (the overlap
    term of J, :func:`joint_value`).  With ``m1``, ``m2`` the column minima over the
    paths, ``(g1 - m1)(g2 - m2) >= 0`` cell by cell, so

        pen(P, Q) >= c1[P] + c2[Q] - c0,  c1 = g1 m2,  c2 = g2 m1,  c0 = m1 . m2,

    and ``v(P, Q) <= (a_1(P) - c1[P]) + (a_2(Q) - c2[Q]) + c0``: a bound of the same
    form as ``a_1 + a_2``, tighter by what every pair of the two sets must share.
    Returns ``(c1, c2, c0)``.
    """
    m1, m2 = g1.min(axis=0), g2.min(axis=0)
    return g1 @ m2, g2 @ m1, float(m1 @ m2)
