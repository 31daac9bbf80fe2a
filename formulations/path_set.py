"""The path-set formulation: per-robot path sets and J, feasibility and bounds from their pieces.

With each robot's paths enumerated (:mod:`path_enum`) the supervisor's program is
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
from dataclasses import dataclass

import numpy as np
from saropt.formulations.path_claims import ClaimRule, claim_rule, masks_disjoint
from saropt.formulations.path_enum import RobotFrame, RobotPaths, enumerate_paths, robot_frame
from saropt.formulations.problem import SupervisorProblem

__all__ = [
    "FIX_TOL",
    "PathSet",
    "build_path_set",
    "constant_term",
    "fixing_threshold",
    "joint_value",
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


def shared_cells(a: RobotFrame, b: RobotFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid cells with z > 0 in both windows: their window ids in ``a``, in ``b``, and z."""
    ca = np.flatnonzero((a.cell_of >= 0) & (a.z > 0))
    cb = np.flatnonzero((b.cell_of >= 0) & (b.z > 0))
    common, ia, ib = np.intersect1d(a.cell_of[ca], b.cell_of[cb], assume_unique=True,
                                    return_indices=True)
    return ca[ia], cb[ib], a.z[ca[ia]]


@dataclass(frozen=True, eq=False)
class PathSet:
    """Every robot's paths for one problem (``robots[i]`` is robot i's :class:`RobotPaths`)."""

    problem: SupervisorProblem
    rule: ClaimRule
    robots: tuple[RobotPaths, ...]
    constant: float

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    def value_bounds(self) -> list[float]:
        """An upper bound on a_i over every path of robot i (the exact max when complete)."""
        return [r.value_bound for r in self.robots]

    def upper_bound(self) -> float:
        """C + sum_i max a_i: an upper bound on J."""
        return self.constant + sum(self.value_bounds())

    def fixing_keep(self, incumbent: float) -> list[np.ndarray]:
        """Per robot, the indices of the paths the fixing test keeps for ``incumbent``."""
        vb = self.value_bounds()
        return [np.flatnonzero(r.value >= fixing_threshold(vb, i, incumbent, self.constant))
                for i, r in enumerate(self.robots)]

    def paths(self, choice: Sequence[int]) -> list[np.ndarray]:
        """The chosen paths (one index per robot) as global ``(l, 2)`` cells."""
        return [r.path(int(k)) for r, k in zip(self.robots, choice)]

    def feasible(self, choice: Sequence[int]) -> bool:
        """Whether the chosen paths claim no relevant victim twice (12c)."""
        masks = [r.claims[int(k)] for r, k in zip(self.robots, choice)]
        return all(bool(masks_disjoint(masks[i], masks[j]))
                   for i in range(len(masks)) for j in range(i + 1, len(masks)))

    def objective(self, choice: Sequence[int]) -> float:
        """J of the chosen paths from their grades and sensing products (objective (11))."""
        lx, ly = self.problem.shape
        fac = np.ones(lx * ly)
        grade = 0.0
        for r, k in zip(self.robots, choice):
            k = int(k)
            fr = r.frame
            on = fr.cell_of >= 0
            fac[fr.cell_of[on]] *= r.factors([k])[0][on]
            grade += float(r.grade[k])
        z = self.problem.z.ravel()
        gain = float(z.sum() - (z * fac).sum())
        return self.constant + self.robots[0].frame.grade_weight * grade + self.problem.w2 * gain

    def objective_from_values(self, choice: Sequence[int]) -> float:
        """The same J as C + sum a_i minus the overlap penalty (the form the searches use)."""
        return self.constant + joint_value(self.problem, self.robots, choice)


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


def build_path_set(problem: SupervisorProblem, thresholds: Sequence[float] | None = None,
                   max_nodes: int | None = None, dominance: bool = True) -> PathSet:
    """Every robot's paths with stand-alone value >= its threshold (default: all paths)."""
    rule = claim_rule(problem)
    robots = []
    for i in range(problem.n_robots):
        thr = -np.inf if thresholds is None else float(thresholds[i])
        fr = robot_frame(problem, i, rule)
        robots.append(enumerate_paths(problem, i, threshold=thr, max_nodes=max_nodes, frame=fr,
                                      dominance=dominance))
    return PathSet(problem, rule, tuple(robots), constant_term(problem))
