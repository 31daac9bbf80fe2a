"""The primal side of a group: coordinate ascent over the column pool and large-neighbourhood
search that re-optimises two robots at a time exactly while the others stay fixed.

A *move* picks the pair of robots whose current paths overlap most (the certainty counted
twice, ``w2 sum_q z_q g_i(q) g_j(q)``), and solves their two-robot problem on the map the
others leave (``z prod_{k != i, j} F_k``, eq. 1-3) with the pair search of the ``paths``
backend (a ``paths`` solve of that two-robot problem), the victims the others claim blocked (hard exclusivity) or the result checked
against their claims (chance version); a better pair is adopted.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from saropt.formulations.evaluator import predicted_uncertainty
from saropt.formulations.path_claims import masks_disjoint
from saropt.formulations.path_columns import columns_of
from saropt.solvers.paths.heuristics import coordinate_ascent

__all__ = ["ascend", "feasible", "neighbourhood_search"]


def feasible(team, paths) -> bool:
    """Whether the paths (one per robot of the group) claim no relevant victim twice (12c)."""
    masks = [columns_of(fr, [p]).claims[0] for fr, p in zip(team.frames, paths)]
    return all(bool(masks_disjoint(masks[i], masks[j]))
               for i in range(len(masks)) for j in range(i + 1, len(masks)))


def ascend(st, pool, starts) -> None:
    """Coordinate ascent over the pool's columns from each start (per robot a pool index);
    the result is offered to the state ``st``."""
    for start in starts:
        choice = coordinate_ascent(st.problem, pool.cols, start)
        trial = [c.path(k) for c, k in zip(pool.cols, choice)]
        if feasible(st.team, trial):
            st.offer(trial)


def _overlaps(st) -> np.ndarray:
    """``(k, k)`` the certainty counted twice by each pair of the current paths."""
    team, lx_ly = st.team, st.problem.z.size
    z = st.problem.z.ravel()
    det = np.zeros((team.size, lx_ly))
    for k, (fr, p) in enumerate(zip(team.frames, st.paths)):
        on = fr.cell_of >= 0
        det[k, fr.cell_of[on]] = columns_of(fr, [p]).footprints([0])[0][on]
    return team.w2 * (det * z) @ det.T


def _pair_problem(st, i: int, j: int):
    """The two-robot problem of group positions i, j with the other robots fixed."""
    pb, team = st.problem, st.team
    robots = team.robots
    rest = [st.problem.starts[r][None, :] for r in range(pb.n_robots)]
    for k, r in enumerate(robots):
        if k not in (i, j):
            rest[r] = st.paths[k]
    z_left = predicted_uncertainty(pb, rest)
    blocked = np.array(pb.obstacles)
    rule = team.rule
    if rule.n and not rule.chance:
        others = [st.paths[k][1:] for k in range(team.size) if k not in (i, j)]
        for cell in rule.cells:
            if any((o == cell).all(axis=1).any() for o in others if len(o)):
                blocked[cell[0], cell[1]] = True
    sel = [robots[i], robots[j]]
    return dataclasses.replace(pb, starts=pb.starts[sel], radius=pb.radius[sel], eta=pb.eta[sel],
                               priority=pb.priority[sel], z=z_left, obstacles=blocked)


def neighbourhood_search(st, moves: int, work: int = 20_000_000) -> int:
    """Up to ``moves`` pair re-optimisations (most-overlapping pairs first, each pair once),
    each a ``paths`` solve of the two-robot problem with work budget ``work``; returns the
    work they counted."""
    from saropt.solvers.paths.solver import PathsSolver  # (the backend imports this module)

    solver = PathsSolver(gap_tol=1e-6, work=work)
    over = _overlaps(st)
    k = st.team.size
    order = sorted(((over[a, b], a, b) for a in range(k) for b in range(a + 1, k)), reverse=True)
    used = 0
    for _, i, j in order[:moves]:
        sub = _pair_problem(st, i, j)
        out = solver.solve(sub, [st.paths[i], st.paths[j]])
        if not out.status.has_solution:
            continue
        used += int(out.work)
        trial = list(st.paths)
        trial[i], trial[j] = out.paths
        if feasible(st.team, trial):
            st.offer(trial)
    return used
