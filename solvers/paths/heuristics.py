"""Primal heuristics of the ``paths`` search: they improve a group's incumbent, never its bound.

- :func:`coordinate_ascent`: best responses over given columns, one robot at a time;
- :func:`best_response_ascent`: best responses over *all* paths of one robot at a
  time (an enumeration on the map the others leave);
- :func:`feasible_choice`: whether a choice of columns satisfies victim exclusivity.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from saropt.formulations.evaluator import predicted_uncertainty
from saropt.formulations.path_claims import ClaimRule, masks_disjoint
from saropt.formulations.path_columns import RobotPaths, columns_of
from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.paths.enumerate import enumerate_paths
from saropt.solvers.paths.frame import RobotFrame, robot_frame
from saropt.solvers.paths.work import Clock

__all__ = ["best_response_ascent", "coordinate_ascent", "feasible_choice"]


def coordinate_ascent(problem: SupervisorProblem, columns: Sequence[RobotPaths],
                      start: Sequence[int], sweeps: int = 20) -> list[int]:
    """Best responses, one robot at a time, from the feasible choice ``start`` until none improves.

    Robot k's best response maximises ``w1/G g(P) + w2 sum_q z_q g_P(q) prod_{j != k}
    (1 - g_j(q))`` over its columns whose claims are disjoint from the others'.
    """
    lx, ly = problem.shape
    z = problem.z.ravel()
    choice = [int(c) for c in start]
    n = len(columns)
    foot = [c.footprints(np.arange(len(c))) for c in columns]
    on = [c.frame.cell_of >= 0 for c in columns]
    miss = np.ones((n, lx * ly))
    for k in range(n):
        miss[k, columns[k].frame.cell_of[on[k]]] = 1.0 - foot[k][choice[k]][on[k]]
    for _ in range(sweeps):
        changed = False
        for k in range(n):
            fr = columns[k].frame
            ids = fr.cell_of[on[k]]
            others = np.prod(np.delete(miss[:, ids], k, axis=0), axis=0) if n > 1 else 1.0
            gain = foot[k][:, on[k]] @ (z[ids] * others)
            marginal = fr.grade_weight * columns[k].grade + fr.w2 * gain
            ok = np.ones(len(marginal), dtype=bool)
            for j in range(n):
                if j != k:
                    ok &= masks_disjoint(columns[k].claims, columns[j].claims[choice[j]][None, :])
            marginal = np.where(ok, marginal, -np.inf)
            best = int(np.argmax(marginal))
            if marginal[best] > marginal[choice[k]] + 1e-12 * (1.0 + abs(marginal[best])):
                choice[k] = best
                miss[k, ids] = 1.0 - foot[k][best][on[k]]
                changed = True
        if not changed:
            break
    return choice


def _frame_given(problem: SupervisorProblem, group: Sequence[int], paths: list[np.ndarray],
                 k: int, rule: ClaimRule) -> tuple[SupervisorProblem, RobotFrame]:
    """Robot k's problem and frame on the map the others' ``paths`` leave (the victims the
    group's other robots claim blocked)."""
    rest = [p if j != k else p[:1] for j, p in enumerate(paths)]
    z_left = predicted_uncertainty(problem, rest)
    blocked = np.array(problem.obstacles)
    if rule.n and not rule.chance:
        for cell in rule.cells:
            if any(j != k and (paths[j][1:] == cell).all(axis=1).any() for j in group):
                blocked[cell[0], cell[1]] = True
    sub = dataclasses.replace(problem, z=z_left, obstacles=blocked)
    return sub, robot_frame(sub, k, rule)


def best_response_ascent(problem: SupervisorProblem, group: Sequence[int], paths: list[np.ndarray],
                         rule: ClaimRule, frames: Sequence[RobotFrame], sweeps: int = 3,
                         keep: int = 8, clock: Clock | None = None,
                         memo: dict | None = None) -> tuple[list[np.ndarray], int]:
    """Best responses over *all* paths of one robot at a time, the others fixed.

    Robot k's best response maximises its stand-alone value on the map the others
    leave, ``z prod_{j != k} F_j`` (that value is J up to a constant), found by the
    enumeration with ``keep_top=keep`` on that map, with the hard-exclusivity
    victims the others claim blocked, and above robot k's current value on that map
    (only a path above it can improve); the best of those paths compatible with the
    others' claims is taken when it improves.  Returns the paths and the prefixes
    generated (it stops early once ``clock.out_of_time()``).  ``memo`` (a dict the
    caller keeps across calls on one problem and group) holds the frames and enumerations
    done, keyed by the robot and the others' paths, with the value they start at: one is
    done again only when a later call needs the paths below that value and it found fewer
    than ``keep`` (with ``keep`` found, the ``keep`` best are the same at any lower value).
    """
    paths = [np.asarray(p, dtype=int).reshape(-1, 2) for p in paths]
    nodes = 0
    memo = {} if memo is None else memo
    cols = {k: columns_of(frames[k], [paths[k]]) for k in group}
    for _ in range(sweeps):
        changed = False
        for k in group:
            if clock is not None and clock.out_of_time():
                return paths, nodes
            key = (k, keep, tuple(p.tobytes() for j, p in enumerate(paths) if j != k))
            if key not in memo:
                memo[key] = (*_frame_given(problem, group, paths, k, rule), None, np.inf)
            sub, fr, found, floor = memo[key]
            now = float(columns_of(fr, [paths[k]]).value[0])
            need = now - 1e-12 * (1.0 + abs(now))  # only paths above ``now`` are looked at
            if need < floor and not (found is not None and found.complete and len(found) >= keep):
                # (``keep`` paths above ``floor``: a lower threshold finds the same best ones)
                found = enumerate_paths(sub, k, threshold=need, keep_top=keep, frame=fr)
                memo[key] = (sub, fr, found, need)
                nodes += found.nodes
            for c in range(len(found)):
                if found.value[c] <= now + 1e-12 * (1.0 + abs(now)):
                    break
                cand = found.path(c)
                ck = columns_of(frames[k], [cand])
                if all(bool(masks_disjoint(ck.claims[0], cols[j].claims[0]))
                       for j in group if j != k):
                    paths[k], cols[k] = cand, ck
                    changed = True
                    break
        if not changed:
            break
    return paths, nodes


def feasible_choice(columns: Sequence[RobotPaths], choice: Sequence[int]) -> bool:
    """Whether the chosen columns (one per robot) claim no victim twice (12c)."""
    masks = [c.claims[int(k)] for c, k in zip(columns, choice)]
    return all(bool(masks_disjoint(masks[i], masks[j]))
               for i in range(len(masks)) for j in range(i + 1, len(masks)))
