"""Where the LP relaxation of a large group's master loses, on dumped problems.

    python benchmarks/bench_team_relaxation.py benchmarks/out/teams/dumps/ten_robots_100x100/problem_00001_000.npz

For each problem (dumped by ``bench_teams.py``):

1. solves it with ``paths`` at gap 1 % (its incumbent J and bound);
2. for every group of ``advanced.teams_from`` robots or more, runs the group's column
   generation (:mod:`saropt.solvers.paths.team_colgen`) from the solution's paths and each
   robot's best stand-alone paths until the LP is optimal over every path (no stall
   stop), and prints its Lagrangian bound;
3. splits the LP's value into the columns' costs and the certainty on the shared cells,
   and compares the LP's certainty on every shared cell, ``w2 z_q min(1, sum g, 1 -
   exp L_q)``, with the certainty the LP's own weights give when each robot draws its path
   independently from them, ``w2 z_q (1 - prod_i E_i[F_i(q)])``; the excess is printed by
   the number of robots whose LP columns (weight > 1e-9) sense the cell, and by the number
   of robots that can sense it at all.

The excess is the LP's mixing of a robot's paths inside the concave certainty; where it
sits (cells that two robots sense, or four and more) tells which stronger relaxation can
remove it (pair columns couple two robots exactly; cells sensed by many robots' LP
columns need more).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import saropt  # noqa: E402
from saropt.formulations.path_claims import claim_rule  # noqa: E402
from saropt.formulations.path_columns import columns_of  # noqa: E402
from saropt.formulations.problem import SupervisorProblem  # noqa: E402
from saropt.solvers.paths.frame import robot_frame  # noqa: E402
from saropt.solvers.paths.options import PathsOptions  # noqa: E402
from saropt.solvers.paths.search import interaction_groups  # noqa: E402
from saropt.solvers.paths.team import columns_from_cells, make_team  # noqa: E402
from saropt.solvers.paths.team_colgen import ColumnPool, column_generation, price_all  # noqa: E402


def _generate(team, paths: list[np.ndarray], pool_size: int):
    """Column generation to LP optimality from ``paths`` and each robot's best paths."""
    pool = ColumnPool(team)
    _, priced, _ = price_all(team, np.zeros(team.n_cells), team.w2 * team.z,
                             np.zeros(team.rule.n), np.full(team.size, -np.inf), pool_size,
                             None)
    for k, fr in enumerate(team.frames):
        pool.add(k, columns_of(fr, [paths[k]]))
        pool.add(k, columns_from_cells(fr, priced[k].cells, priced[k].length))
    start = np.zeros(team.n_cells)
    for k, fr in enumerate(team.frames):
        _, log_coef, _, _ = team.coefficients(k, columns_of(fr, [paths[k]]))
        start += np.asarray(log_coef.sum(axis=1)).ravel()
    gen = column_generation(team, pool, start, -np.inf, 500, 20, None, stall=0.0)
    return pool, gen


def _excess(team, pool, gen) -> None:
    """Print the LP's value split and its excess over the independent draw, per cell count."""
    m = team.n_cells
    ell, det, keep = np.zeros(m), np.zeros(m), np.ones(m)
    sensing, cost = np.zeros(m, dtype=int), 0.0
    can = np.zeros(m, dtype=int)
    for k in range(team.size):
        w = gen.weights[k]
        c, log_coef, det_coef, _ = team.coefficients(k, pool.cols[k])
        cost += float(w @ c)
        ell += log_coef @ w
        det += det_coef @ w
        keep *= 1.0 - det_coef @ w
        support = np.flatnonzero(w > 1e-9)
        sensing += np.asarray(abs(log_coef[:, support]).sum(axis=1)).ravel() > 0
        can[team.pos[k]] += 1
    wz = team.w2 * team.z
    lp_cells = wz * np.minimum(np.minimum(1.0, det), -np.expm1(ell))
    drawn = wz * (1.0 - keep)
    over = lp_cells - drawn
    print(f"  LP value {cost + lp_cells.sum():.5f} = costs {cost:.5f} + certainty on the "
          f"shared cells {lp_cells.sum():.5f}; independent draw {drawn.sum():.5f}; "
          f"excess {over.sum():.5f}")
    for label, count in (("robots whose LP columns sense it", sensing),
                         ("robots that can sense it", can)):
        print(f"  excess by {label}:")
        for n in np.unique(count):
            sel = count == n
            print(f"    {n:3d}: {sel.sum():5d} cells, excess {over[sel].sum():.5f}")


def converged_groups(path: Path):
    """For every group of ``advanced.teams_from`` robots or more of the problem at ``path``:
    ``(team, pool, gen)``, its column generation run to LP optimality from the paths of the
    problem's ``paths`` solution at gap 1 % (printed first)."""
    problem = SupervisorProblem.load(path)
    warm = SupervisorProblem.load_warm_start(path)
    res = saropt.solve(problem, "paths", warm, gap_tol=0.01)
    print(f"{path.name}: J={res.objective:.5f} bound={res.bound:.5f} gap={res.gap:.4f}",
          flush=True)
    rule = claim_rule(problem)
    frames = [robot_frame(problem, i, rule) for i in range(problem.n_robots)]
    opts = PathsOptions()
    for robots in interaction_groups(frames, rule):
        if len(robots) < opts.advanced.teams_from:
            continue
        team = make_team(robots, [frames[i] for i in robots], problem.z.ravel(), problem.w2)
        paths = [np.asarray(res.paths[i]) for i in robots]
        pool, gen = _generate(team, paths, opts.advanced.pool)
        yield team, pool, gen


def diagnose(path: Path) -> None:
    for team, pool, gen in converged_groups(path):
        print(f" group of {team.size} robots, {team.n_cells} shared cells: LR {gen.best.bound:.5f}"
              f" after {gen.rounds} LPs (optimal over every path: {gen.converged})")
        _excess(team, pool, gen)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problems", nargs="+", type=Path)
    args = ap.parse_args()
    for p in args.problems:
        if not p.is_file():
            print(f"bench_team_relaxation: no such problem file: {p}", file=sys.stderr)
            sys.exit(2)
    for p in args.problems:
        diagnose(p)


if __name__ == "__main__":
    main()
