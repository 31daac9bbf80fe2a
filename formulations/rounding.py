"""Rounding a fractional solution of the time-expanded program to feasible paths.

``y`` holds the (relaxed) binaries of a
:class:`~saropt.formulations.time_expanded.TimeExpandedModel`; ``x[i, j, p]``
is the mass of robot i at cell p after j moves.  Every rounding
walks from ``p_0`` over free, unvisited 8-neighbours, so its paths are legal by
construction; victim conflicts are then cut by
:func:`~saropt.formulations.repair.resolve_exclusivity`, and each robot's path
is shortened to its best prefix (the others fixed).  The roundings:

- ``argmax``: at each step the neighbour with the largest ``x[i, j, .]``;
- ``visits``: the neighbour with the largest visit mass ``n[i, p] = sum_j x[i, j, p]``
  (ignores *when* the relaxation visits a cell);
- ``random``: ``samples`` walks drawing each step's neighbour with probability
  proportional to ``x[i, j, .] + floor`` (seeded);
- ``greedy``: greedy descent on the fractional values: the robots grow together,
  each round extending the path (robot and neighbour) with the largest
  ``x[i, j, p]`` over all robots that can still move, so the robot the
  relaxation is surest about claims a shared victim's cell first.

A walk stops when no allowed neighbour has mass above ``stop_below``.  The best
candidate by the exact evaluator wins.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from saropt.errors import InputError, InternalError
from saropt.formulations.evaluator import evaluate
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import FastObjective, repair, victim_distributions
from saropt.formulations.time_expanded import TimeExpandedModel
from saropt.formulations.victim_spread import NEIGHBOURS

__all__ = ["ROUNDINGS", "best_prefixes", "round_solution", "step_masses"]

ROUNDINGS = ("argmax", "visits", "random", "greedy")


def step_masses(model: TimeExpandedModel, y: np.ndarray) -> np.ndarray:
    """``X[i, j, cell]`` (N, H + 1, Lx * Ly): the x part of ``y`` on a dense array (j = 0 empty)."""
    lx, ly = model.shape
    out = np.zeros((model.n_robots, model.horizon + 1, lx * ly))
    y = np.clip(np.asarray(y, dtype=float)[: model.n_x], 0.0, 1.0)
    out[model.x_robot, model.x_step, model.x_cell] = y
    return out


def _neighbours(problem: SupervisorProblem, cell: int, seen: set[int]) -> np.ndarray:
    lx, ly = problem.shape
    x, y = divmod(cell, ly)
    out = []
    for dx, dy in NEIGHBOURS:
        nx, ny = x + int(dx), y + int(dy)
        q = nx * ly + ny
        if 0 <= nx < lx and 0 <= ny < ly and not problem.obstacles[nx, ny] and q not in seen:
            out.append(q)
    return np.array(out, dtype=int)


def _walk(problem: SupervisorProblem, score: np.ndarray, robot: int, stop_below: float,
          rng: np.random.Generator | None = None, floor: float = 0.0) -> list[int]:
    """A walk of robot ``robot`` guided by ``score[j, cell]`` (argmax, or sampled with ``rng``)."""
    ly = problem.shape[1]
    start = int(problem.starts[robot, 0]) * ly + int(problem.starts[robot, 1])
    path, seen = [start], {start}
    for j in range(1, problem.horizon + 1):
        cand = _neighbours(problem, path[-1], seen)
        if cand.size == 0:
            break
        s = score[j, cand]
        if s.max() <= stop_below:
            break
        if rng is None:
            k = int(np.argmax(s))
        else:
            w = s + floor
            k = int(rng.choice(cand.size, p=w / w.sum()))
        path.append(int(cand[k]))
        seen.add(int(cand[k]))
    return path


def _greedy_together(problem: SupervisorProblem, X: np.ndarray,
                     stop_below: float) -> list[list[int]]:
    ly = problem.shape[1]
    paths = [[int(s[0]) * ly + int(s[1])] for s in problem.starts]
    seen = [set(p) for p in paths]
    victims = {int(v[0]) * ly + int(v[1]) for v in problem.victim_pos} \
        if problem.chance_epsilon is None else set()
    claimed: dict[int, int] = {}
    active = set(range(problem.n_robots))
    while active:
        best, choice = stop_below, None
        for i in list(active):
            j = len(paths[i])
            cand = _neighbours(problem, paths[i][-1], seen[i]) if j <= problem.horizon else \
                np.zeros(0, dtype=int)
            cand = np.array([c for c in cand if claimed.get(int(c), i) == i], dtype=int)
            if cand.size == 0 or X[i, j, cand].max() <= stop_below:
                active.discard(i)
                continue
            k = int(np.argmax(X[i, j, cand]))
            if X[i, j, cand[k]] > best:
                best, choice = X[i, j, cand[k]], (i, int(cand[k]))
        if choice is None:
            break
        i, c = choice
        paths[i].append(c)
        seen[i].add(c)
        if c in victims:
            claimed[c] = i
    return paths


def _arrays(problem: SupervisorProblem, flat: Sequence[Sequence[int]]) -> list[np.ndarray]:
    ly = problem.shape[1]
    return [np.stack(np.divmod(np.asarray(p, dtype=int), ly), axis=1) for p in flat]


def best_prefixes(problem: SupervisorProblem, paths: Sequence[np.ndarray],
                  fast: FastObjective | None = None) -> list[np.ndarray]:
    """Each robot's path cut to its best prefix by J (the others fixed), robot by robot."""
    fast = fast if fast is not None else FastObjective(problem)
    paths = [np.asarray(p, dtype=int).reshape(-1, 2) for p in paths]
    for i in range(len(paths)):
        full = paths[i]
        best_len, best_j = len(full), -np.inf
        for n in range(1, len(full) + 1):
            paths[i] = full[:n]
            j = fast(paths)
            if j > best_j + 1e-12:
                best_len, best_j = n, j
        paths[i] = full[:best_len]
    return paths


def round_solution(problem: SupervisorProblem, model: TimeExpandedModel, y: np.ndarray,
                   methods: Sequence[str] = ROUNDINGS, samples: int = 16, seed: int = 0,
                   stop_below: float = 1e-6, floor: float = 1e-3,
                   extra: Sequence[Sequence[np.ndarray]] = ()
                   ) -> tuple[list[np.ndarray], float, dict]:
    """The best feasible paths (by the evaluator) among the roundings of ``y`` and ``extra``.

    Returns ``(paths, J, info)``; ``info`` maps each rounding to its best J.
    """
    unknown = sorted(set(methods) - set(ROUNDINGS))
    if unknown:
        raise InputError(f"unknown rounding(s) {', '.join(unknown)}; known: {', '.join(ROUNDINGS)}")
    X = step_masses(model, y)
    fast = FastObjective(problem)
    pi = victim_distributions(problem)
    rng = np.random.default_rng(seed)
    candidates: list[tuple[str, list[list[int]]]] = []
    for method in methods:
        if method == "argmax":
            candidates.append((method, [_walk(problem, X[i], i, stop_below)
                                        for i in range(problem.n_robots)]))
        elif method == "visits":
            n = X.sum(axis=1)
            score = [np.broadcast_to(n[i], X[i].shape) for i in range(problem.n_robots)]
            candidates.append((method, [_walk(problem, score[i], i, stop_below)
                                        for i in range(problem.n_robots)]))
        elif method == "random":
            for _ in range(samples):
                candidates.append((method, [_walk(problem, X[i], i, stop_below, rng, floor)
                                            for i in range(problem.n_robots)]))
        else:
            candidates.append((method, _greedy_together(problem, X, stop_below)))
    best, best_j, info = None, -np.inf, {}
    scored = [(m, _arrays(problem, c)) for m, c in candidates] + [("extra", list(e)) for e in extra]
    for method, paths in scored:
        paths = repair(problem, paths, score=fast, pi=pi)
        paths = best_prefixes(problem, paths, fast)
        j = fast(paths)
        info[method] = max(info.get(method, -np.inf), j)
        if j > best_j:
            best, best_j = paths, j
    ev = evaluate(problem, best)
    if ev.violations:
        raise InternalError(f"rounding produced infeasible paths: {'; '.join(ev.violations)}")
    return best, ev.objective, info
