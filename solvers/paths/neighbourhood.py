"""The primal side of a group: coordinate ascent over the column pool and large-neighbourhood
search that re-optimises two or three robots at a time exactly while the others stay fixed.

A *move* takes a set M of ``size`` robots and solves their problem on the map the others
leave (``z prod_{k not in M} F_k``, eq. 1-3; J up to a constant) with the ``paths``
backend at gap 1e-6 (the pair search for two robots, the master for three), the victims
the others claim blocked (hard exclusivity) or the result checked against their claims
(chance version); a better choice is adopted, so the search never returns worse than the
paths it starts from.  The sub-solves skip the best-response heuristic
(``advanced.best_responses``): they start from the current paths, which already are
good, and their exact stage does the rest.

*Order*: the sets whose current paths overlap most (the certainty counted twice,
``w2 sum_q z_q g_i(q) g_j(q)``, summed over the set's pairs) first, then those that could
interact most whatever their paths (the uncertainty on the shared cells both can sense,
the victims both can claim); a triple is a pair and the robot interacting with both most.  The search repeats from the most overlapping set
after every improvement and stops when every set was re-optimised at the current paths
without gain, after ``moves`` sub-solves, or when the work counted reaches ``total``.
Everything is deterministic.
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


def _potential(team) -> np.ndarray:
    """``(k, k)`` how much each pair of robots could interact whatever their paths: the
    uncertainty on the shared cells both can sense, plus one per victim both can claim."""
    k = team.size
    on = np.zeros((k, team.n_cells))
    for r in range(k):
        on[r, team.pos[r]] = 1.0
    out = (on * team.z) @ on.T
    if len(team.victims):
        claim = team.rule.claimable[team.victims][:, list(team.robots)].astype(float)
        out += claim.T @ claim
    return out


def move_sets(over: np.ndarray, size: int, potential: np.ndarray | None = None
              ) -> list[tuple[int, ...]]:
    """The sets of ``size`` (2 or 3) group positions a move may re-optimise, most
    interacting first: every pair with a positive overlap ``over`` of its current paths or
    a positive ``potential`` (ordered by overlap, then potential), and for ``size`` 3 each
    such pair with the robot interacting most with both (ties to the lower position;
    duplicates dropped)."""
    k = len(over)
    pot = np.zeros_like(over) if potential is None else potential
    pairs = sorted(((-over[a, b], -pot[a, b], a, b) for a in range(k) for b in range(a + 1, k)
                    if over[a, b] > 0 or pot[a, b] > 0))
    if size == 2 or k < 3:
        return [(a, b) for *_, a, b in pairs]
    seen, out = set(), []
    for *_, a, b in pairs:
        link, link_pot = over[a] + over[b], pot[a] + pot[b]
        link[[a, b]] = link_pot[[a, b]] = -np.inf
        c = int(np.lexsort((np.arange(k), -link_pot, -link))[0])
        trio = tuple(sorted((a, b, c)))
        if trio not in seen:
            seen.add(trio)
            out.append((-(over[a, b] + over[a, c] + over[b, c]),
                        -(pot[a, b] + pot[a, c] + pot[b, c]), trio))
    return [t for *_, t in sorted(out)]


def _sub_problem(st, sel: tuple[int, ...]):
    """The problem of the group positions ``sel`` with the group's other robots fixed."""
    pb, team = st.problem, st.team
    robots = team.robots
    rest = [st.problem.starts[r][None, :] for r in range(pb.n_robots)]
    for k, r in enumerate(robots):
        if k not in sel:
            rest[r] = st.paths[k]
    z_left = predicted_uncertainty(pb, rest)
    blocked = np.array(pb.obstacles)
    rule = team.rule
    if rule.n and not rule.chance:
        others = [st.paths[k][1:] for k in range(team.size) if k not in sel]
        for cell in rule.cells:
            if any((o == cell).all(axis=1).any() for o in others if len(o)):
                blocked[cell[0], cell[1]] = True
    idx = [robots[k] for k in sel]
    return dataclasses.replace(pb, starts=pb.starts[idx], radius=pb.radius[idx], eta=pb.eta[idx],
                               priority=pb.priority[idx], z=z_left, obstacles=blocked)


def neighbourhood_search(st, moves: int, work: int = 20_000_000, size: int = 2,
                         total: int | None = None) -> int:
    """Up to ``moves`` exact re-optimisations of ``size`` robots (see the module docstring),
    each a ``paths`` solve with work budget ``work``, until the work counted reaches
    ``total`` (None: no limit); returns the work they counted."""
    from saropt.solvers.paths.solver import PathsSolver  # (the backend imports this module)

    solver = PathsSolver(gap_tol=1e-6, work=work,
                         advanced={"best_responses": False, "team_memory": False})
    used, done, tried = 0, 0, set()
    potential = _potential(st.team)
    while done < moves and (total is None or used < total):
        state = b"".join(np.ascontiguousarray(p).tobytes() for p in st.paths)
        sel = next((m for m in move_sets(_overlaps(st), size, potential) if (m, state) not in tried), None)
        if sel is None:
            break
        tried.add((sel, state))
        done += 1
        out = solver.solve(_sub_problem(st, sel), [st.paths[k] for k in sel])
        used += int(out.work)
        if not out.status.has_solution:
            continue
        trial = list(st.paths)
        for k, p in zip(sel, out.paths):
            trial[k] = p
        if feasible(st.team, trial):
            st.offer(trial)
    return used
