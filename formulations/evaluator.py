"""The exact objective J of the supervisory MPC (eq. 11) and its constraints (eq. 12).

Every solver backend is scored by :func:`evaluate`, and every formulation is tested
against it.

J, maximised::

    J = w1 * sum_i g(P_i) / G  +  w2 * (sum_cells c_pred - sum_cells c_now)

with ``g`` the grade of eq. 10 on robot i's priority map and ``c_pred`` the global
certainty after every robot has scanned (eq. 1-4) from each cell of its path after
``p_0``.  Normalisation (Remark 2 of the paper), on by default:

- the grade term is divided by ``G = c2 * rho_max``, the grade one cell of top
  priority adds, so it counts "cells of top priority";
- the certainty term counts the certainty the paths *add* (the constant
  ``sum c_now`` is subtracted), in units of cells.

With the paper's ``w1 = 1, w2 = 0.05`` both terms are then of order one per robot
and neither swamps the other.  ``normalise=False`` gives eq. 11 verbatim:
``w1 * sum g + w2 * sum c_pred``.  Both forms have the same maximisers only when
``w1`` is rescaled; the gap fractions of the solvers refer to the form in use.

Constraints: each path starts at its robot's cell, moves to an 8-neighbour each
step, stays in the grid and off known obstacles, is simple (no cell twice), has at
most ``horizon`` moves; victim exclusivity: no known victim's last-seen cell is on
the paths (after ``p_0``) of two robots.  With ``chance_epsilon`` set, exclusivity
is probabilistic: the meeting bound ``m_iv = sum_j pi_v(j, p_j)`` may exceed
epsilon for at most one robot per victim.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.victim_spread import position_distributions

from saropt.world.sensor import Sensor, apply_scan

__all__ = [
    "Evaluation",
    "check_feasible",
    "evaluate",
    "grade_scale",
    "meeting_probabilities",
    "objective",
    "predicted_uncertainty",
]

Paths = Sequence[np.ndarray]


@dataclass(frozen=True)
class Evaluation:
    """J and its parts for one set of paths; ``violations`` lists broken constraints."""

    objective: float
    grades: tuple[float, ...]
    certainty_sum: float
    certainty_gain: float
    violations: tuple[str, ...]

    @property
    def feasible(self) -> bool:
        return not self.violations


def grade_scale(problem: SupervisorProblem) -> float:
    """G of the normalisation: the grade one top-priority cell adds (1 if normalisation is off)."""
    return problem.c2 * problem.rho_max if problem.normalise else 1.0


def _as_paths(paths: Paths) -> list[np.ndarray]:
    return [np.asarray(p, dtype=int).reshape(-1, 2) for p in paths]


def predicted_uncertainty(problem: SupervisorProblem, paths: Paths) -> np.ndarray:
    """z after every robot scans from each cell of its path after p_0 (eq. 1-2)."""
    z = np.array(problem.z, dtype=float)
    for i, path in enumerate(_as_paths(paths)):
        sensor = Sensor(float(problem.radius[i]), float(problem.eta[i]))
        for cell in path[1:]:
            apply_scan(z, (int(cell[0]), int(cell[1])), sensor)
    return z


def _grades(problem: SupervisorProblem, paths: list[np.ndarray]) -> tuple[float, ...]:
    out = []
    for i, path in enumerate(paths):
        rho = problem.priority[i][path[:, 0], path[:, 1]]
        eps = float(np.sum(problem.lam ** np.arange(len(path)) * rho))  # eq. 8
        out.append(-problem.c1 * len(path) + problem.c2 * eps)  # eq. 10
    return tuple(out)


def meeting_probabilities(problem: SupervisorProblem, paths: Paths,
                          pi: np.ndarray | None = None) -> np.ndarray:
    """m[i, v] = sum_{j >= 1} pi_v(j, p_ij): the chance-constraint bound per robot and victim."""
    paths = _as_paths(paths)
    if pi is None:
        pi = position_distributions(problem.victim_pos, problem.victim_age, problem.obstacles,
                                    problem.stay_probability, problem.horizon)
    m = np.zeros((len(paths), problem.n_victims))
    for i, path in enumerate(paths):
        for j, cell in enumerate(path[1:], start=1):
            if j < pi.shape[1]:
                m[i] += pi[:, j, cell[0], cell[1]]
    return m


def check_feasible(problem: SupervisorProblem, paths: Paths) -> tuple[str, ...]:
    """The constraints ``paths`` break, as readable strings (empty when feasible)."""
    paths = _as_paths(paths)
    lx, ly = problem.shape
    bad: list[str] = []
    if len(paths) != problem.n_robots:
        return (f"expected {problem.n_robots} paths, got {len(paths)}",)
    for i, path in enumerate(paths):
        if len(path) == 0:
            bad.append(f"robot {i}: empty path")
            continue
        if tuple(path[0]) != tuple(problem.starts[i]):
            bad.append(f"robot {i}: starts at {tuple(path[0])}, not {tuple(problem.starts[i])}")
        if len(path) - 1 > problem.horizon:
            bad.append(f"robot {i}: {len(path) - 1} moves exceed the horizon {problem.horizon}")
        inside = (path[:, 0] >= 0) & (path[:, 0] < lx) & (path[:, 1] >= 0) & (path[:, 1] < ly)
        if not inside.all():
            bad.append(f"robot {i}: leaves the grid")
            continue
        if problem.obstacles[path[1:, 0], path[1:, 1]].any():
            bad.append(f"robot {i}: enters a known obstacle")
        steps = np.abs(np.diff(path, axis=0))
        if len(steps) and (steps.max(axis=1) != 1).any():
            bad.append(f"robot {i}: a move is not to an 8-neighbour")
        if len({tuple(c) for c in path}) != len(path):
            bad.append(f"robot {i}: path is not simple")
    if bad or problem.n_victims == 0:
        return tuple(bad)
    if problem.chance_epsilon is None:
        for v, pos in enumerate(problem.victim_pos):
            on = [i for i, p in enumerate(paths) if (p[1:] == pos).all(axis=1).any()]
            if len(on) > 1:
                bad.append(f"victim {v}: on the paths of robots {on}")
    else:
        m = meeting_probabilities(problem, paths)
        over = m > problem.chance_epsilon + 1e-9
        for v in np.flatnonzero(over.sum(axis=0) > 1):
            bad.append(f"victim {v}: meeting probability above epsilon for robots "
                       f"{list(np.flatnonzero(over[:, v]))}")
    return tuple(bad)


def evaluate(problem: SupervisorProblem, paths: Paths, check: bool = True) -> Evaluation:
    """The exact J (normalised as the module says) and its parts for ``paths``."""
    paths = _as_paths(paths)
    violations = check_feasible(problem, paths) if check else ()
    if any("leaves the grid" in v or "empty path" in v or "expected" in v for v in violations):
        return Evaluation(float("-inf"), (), float("nan"), float("nan"), violations)
    grades = _grades(problem, paths)
    z_pred = predicted_uncertainty(problem, paths)
    c_sum = float(z_pred.size - z_pred.sum())
    gain = float(problem.z.sum() - z_pred.sum())
    if problem.normalise:
        j = problem.w1 * sum(grades) / grade_scale(problem) + problem.w2 * gain
    else:
        j = problem.w1 * sum(grades) + problem.w2 * c_sum  # eq. 11 verbatim
    return Evaluation(float(j), grades, c_sum, gain, violations)


def objective(problem: SupervisorProblem, paths: Paths) -> float:
    """J of ``paths`` without the feasibility check."""
    return evaluate(problem, paths, check=False).objective
