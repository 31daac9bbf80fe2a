"""Speed and gap of the supervisory MILP ("milp" = HiGHS, "scip") on default-like problems.

Run on demand (never collected by pytest)::

    python benchmarks/bench_milp.py                       # generated problems, H = 6 and 8
    python benchmarks/bench_milp.py --problems DIR        # every DIR/*.npz (SupervisorProblem.save)
    python benchmarks/bench_milp.py --budgets small default large --solvers milp scip --seeds 3
    python benchmarks/bench_milp.py --limits 0.25 1 5         # the opt-in wall clock instead

Generated problems follow the default scenario: 2 robots on a 40 x 25 grid, ~10 %
random obstacles, radii 6 and 4, etas 0.1 and 0.3, smooth priority maps in [0, 100]
with noise, the region around the robots partially explored (z in [0.05, 0.5]).
Saved problems keep their own horizon unless ``--horizons`` is given.

Every solve is warm-started, as the supervisor is with the local planners' paths:
``--warm beam`` (default) re-plans each robot in turn by a beam search on the exact
J starting from ``--warm greedy`` (each robot in turn takes the move that raises
the exact J most, until no move does); ``--warm none`` switches it off.  The warm
starts are computed outside the timed solve.
Printed per (solver, H, budget or limit): median wall time, median J (exact), median bound,
median gap, how often the MILP improved on the warm start, and the model size.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from saropt.formulations.evaluator import evaluate
from saropt.formulations.milp import MilpFormulation
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.time_expanded import TimeExpandedModel
from saropt.formulations.victim_spread import NEIGHBOURS
from saropt.registry import make_solver


def default_like_problem(seed: int, horizon: int) -> SupervisorProblem:
    """A problem shaped like the default scenario's supervisor calls."""
    rng = np.random.default_rng(seed)
    lx, ly = 40, 25
    obstacles = rng.random((lx, ly)) < 0.1
    starts = np.array([[rng.integers(6, 14), rng.integers(5, 12)]])
    starts = np.vstack([starts, starts[0] + rng.integers(2, 5, size=2)])
    for s in starts:
        obstacles[s[0] - 1:s[0] + 2, s[1] - 1:s[1] + 2] = False
    xs, ys = np.meshgrid(np.arange(lx), np.arange(ly), indexing="ij")
    phase = rng.uniform(0, 2 * np.pi, size=2)
    base = 50 + 40 * np.sin(xs / 5.0 + phase[0]) * np.cos(ys / 4.0 + phase[1])
    priority = np.clip(np.stack([base + rng.normal(0, 10, (lx, ly)) for _ in range(2)]), 0, 100)
    priority[:, obstacles] = 0.0
    z = np.ones((lx, ly))
    z[:18, :14] = rng.uniform(0.05, 0.5, (18, 14))
    return SupervisorProblem(starts=starts, radius=np.array([6.0, 4.0]), eta=np.array([0.1, 0.3]),
                             priority=priority, z=z, obstacles=obstacles, horizon=horizon)


def greedy_paths(problem: SupervisorProblem) -> list[np.ndarray]:
    """Each robot in turn takes the move that raises the exact J most; stops when none does."""
    paths = [[tuple(int(v) for v in s)] for s in problem.starts]
    best = evaluate(problem, [np.array(p) for p in paths]).objective
    active = [True] * problem.n_robots
    lx, ly = problem.shape
    for _ in range(problem.horizon):
        for i in range(problem.n_robots):
            if not active[i]:
                continue
            x, y = paths[i][-1]
            choice = None
            for dx, dy in NEIGHBOURS:
                q = (x + dx, y + dy)
                if not (0 <= q[0] < lx and 0 <= q[1] < ly) or problem.obstacles[q] or q in paths[i]:
                    continue
                trial = [np.array(p) for p in paths]
                trial[i] = np.array(paths[i] + [q])
                ev = evaluate(problem, trial)
                if ev.feasible and ev.objective > best:
                    best, choice = ev.objective, q
            if choice is None:
                active[i] = False
            else:
                paths[i].append(choice)
    return [np.array(p) for p in paths]


def beam_paths(problem: SupervisorProblem, width: int = 40, sweeps: int = 2) -> list[np.ndarray]:
    """Coordinate ascent from the greedy pair: each robot's path re-planned by a beam search
    (width ``width``) on the exact J with the other paths fixed; the best feasible pair wins."""
    paths = greedy_paths(problem)
    best = evaluate(problem, paths).objective
    lx, ly = problem.shape
    for _ in range(sweeps):
        for i in range(problem.n_robots):
            start = tuple(int(v) for v in problem.starts[i])
            beam = [[start]]
            for _step in range(problem.horizon):
                cand = []
                for prefix in beam:
                    x, y = prefix[-1]
                    for dx, dy in NEIGHBOURS:
                        q = (x + dx, y + dy)
                        if (0 <= q[0] < lx and 0 <= q[1] < ly and not problem.obstacles[q]
                                and q not in prefix):
                            trial = list(paths)
                            trial[i] = np.array(prefix + [q])
                            cand.append((evaluate(problem, trial, check=False).objective,
                                         prefix + [q], trial))
                if not cand:
                    break
                cand.sort(key=lambda c: -c[0])
                for value, _prefix, trial in cand[:width]:
                    if value > best + 1e-12 and evaluate(problem, trial).feasible:
                        best, paths = value, trial
                        break
                beam = [c[1] for c in cand[:width]]
    return [np.asarray(p) for p in paths]


WARM = {"beam": beam_paths, "greedy": greedy_paths}


def load_problems(directory: Path) -> list[tuple[str, SupervisorProblem]]:
    files = sorted(directory.glob("*.npz"))
    if not files:
        raise SystemExit(f"no *.npz problems in {directory}")
    return [(f.stem, SupervisorProblem.load(f)) for f in files]


def _median(values: list[float]) -> float:
    vals = [v for v in values if v is not None and np.isfinite(v)]
    return statistics.median(vals) if vals else float("nan")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=Path, help="directory of saved problems (*.npz)")
    ap.add_argument("--horizons", type=int, nargs="*", default=None,
                    help="horizons (default 6 8; saved problems keep theirs unless given)")
    ap.add_argument("--budgets", nargs="*", default=["small", "default", "large"])
    ap.add_argument("--limits", type=float, nargs="*", default=None,
                    help="opt-in wall-clock limits (with the large budget) instead of --budgets")
    ap.add_argument("--solvers", nargs="*", default=["milp"])
    ap.add_argument("--seeds", type=int, default=3, help="generated problems per horizon")
    ap.add_argument("--warm", choices=["beam", "greedy", "none"], default="beam",
                    help="warm start: beam search on the exact J (default), greedy, none")
    ap.add_argument("--verbose", action="store_true", help="one line per solve")
    args = ap.parse_args(argv)

    cases: list[tuple[str, SupervisorProblem]] = []
    if args.problems:
        for name, prob in load_problems(args.problems):
            for h in args.horizons or [prob.horizon]:
                cases.append((f"{name}/H{h}", replace_horizon(prob, h)))
    else:
        for h in args.horizons or [6, 8]:
            cases += [(f"gen{s}/H{h}", default_like_problem(s, h)) for s in range(args.seeds)]

    print(f"{'solver':6} {'H':>2} {'budget':>7} {'n':>2} {'time_s':>7} {'J':>8} {'bound':>8} "
          f"{'gap%':>6} {'improved':>8}  model (x/visit/cells/rows) milp (cols/rows/nnz)")
    warms = [None if args.warm == "none" else WARM[args.warm](prob) for _, prob in cases]
    settings = [("large", t) for t in args.limits] if args.limits else \
        [(b, None) for b in args.budgets]
    for solver_name in args.solvers:
        for budget, limit in settings:
            by_h: dict[int, list[dict]] = {}
            for (name, prob), warm in zip(cases, warms):
                solver = make_solver(solver_name, {} if limit is None else {"time_limit_s": limit},
                                     budget=budget)
                t0 = time.perf_counter()
                res = solver.solve(prob, warm_start=warm)
                wall = time.perf_counter() - t0
                j_warm = evaluate(prob, warm).objective if warm is not None else -np.inf
                row = {
                    "time": wall, "J": res.objective, "bound": res.bound,
                    "gap": res.gap, "improved": res.objective > j_warm + 1e-9,
                    "model": res.info.get("model_size", {}), "milp": res.info.get("milp_size", {}),
                }
                by_h.setdefault(prob.horizon, []).append(row)
                if args.verbose:
                    print(f"  {name:14} {solver_name} {budget} {limit}: {res.status.name:10} "
                          f"t={wall:.2f} J={res.objective:.4f} bound={res.bound} "
                          f"gap={res.gap} {res.message[:60]}", file=sys.stderr)
            for h, rows in sorted(by_h.items()):
                m, mi = rows[0]["model"], rows[0]["milp"]
                gap = _median([r["gap"] for r in rows])
                label = budget if limit is None else f"{limit:.2f}s"
                print(f"{solver_name:6} {h:2d} {label:>7} {len(rows):2d} "
                      f"{_median([r['time'] for r in rows]):7.2f} "
                      f"{_median([r['J'] for r in rows]):8.4f} "
                      f"{_median([r['bound'] for r in rows]):8.4f} {100 * gap:6.2f} "
                      f"{sum(r['improved'] for r in rows):4d}/{len(rows):<3d}  "
                      f"{m.get('x')}/{m.get('visit')}/{m.get('sensed_cells')}/{m.get('rows')} "
                      f"{mi.get('cols')}/{mi.get('rows')}/{mi.get('nnz')}", flush=True)
    return 0


def replace_horizon(problem: SupervisorProblem, horizon: int) -> SupervisorProblem:
    """The same problem with another horizon."""
    return problem if horizon == problem.horizon else replace(problem, horizon=horizon)


def model_size(problem: SupervisorProblem) -> dict[str, int]:
    """Sizes of the time-expanded model and the MILP (for quick looks from a REPL)."""
    model = TimeExpandedModel(problem)
    return {**model.size(), **{f"milp_{k}": v for k, v in MilpFormulation(model).size().items()}}


if __name__ == "__main__":
    sys.exit(main())
