"""Every robot's paths of a (tiny) problem as columns, and J of a choice computed two ways.

A reference for the tests of the ``paths`` backend and its column model: the
enumeration without threshold gives every path of every robot (up to cell-set
de-duplication), and :class:`PathSet` scores a choice of one column per robot from
the sensing products directly and from the stand-alone values minus the overlap
penalty (:func:`~saropt.formulations.path_set.joint_value`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from saropt.formulations.path_claims import ClaimRule, claim_rule, masks_disjoint
from saropt.formulations.path_columns import RobotPaths
from saropt.formulations.path_set import constant_term, fixing_threshold, joint_value
from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.paths.enumerate import enumerate_paths
from saropt.solvers.paths.frame import robot_frame


@dataclass(frozen=True, eq=False)
class PathSet:
    """Every robot's paths for one problem (``robots[i]`` is robot i's :class:`RobotPaths`)."""

    problem: SupervisorProblem
    rule: ClaimRule
    robots: tuple[RobotPaths, ...]
    constant: float

    def value_bounds(self) -> list[float]:
        """An upper bound on a_i over every path of robot i (the exact max when complete)."""
        return [r.value_bound for r in self.robots]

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


def build_path_set(problem: SupervisorProblem) -> PathSet:
    """Every robot's paths (de-duplicated by cell set), enumerated without threshold."""
    rule = claim_rule(problem)
    robots = tuple(enumerate_paths(problem, i, frame=robot_frame(problem, i, rule))
                   for i in range(problem.n_robots))
    return PathSet(problem, rule, robots, constant_term(problem))
