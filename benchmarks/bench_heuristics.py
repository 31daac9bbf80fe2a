"""Heuristic and relaxation backends against the best known J, at their work budgets.

    python benchmarks/bench_heuristics.py                       # dump from the default scenario
    python benchmarks/bench_heuristics.py --problems DIR        # saved problems (*.npz)
    python benchmarks/bench_heuristics.py --horizons 6,8 --budgets small,default,large \
        --solvers search,pattern,relax,nlp,local --reference milp:large,search:large

Problems: ``--problems DIR`` loads every ``*.npz`` written by
``SupervisorProblem.save`` (with its warm start, if saved), grouped by horizon;
otherwise, per horizon, the default scenario (2 robots, 40 x 25 grid, radii 6/4,
etas 0.1/0.3) runs with the cooperative controller (solver "search", small budget) and
its first ``--n`` supervisor problems are dumped to
``benchmarks/out/heuristics_H{h}/`` (reused on later runs).

Best known J per problem: the largest J of every run below, including the
``--reference`` runs (``solver:budget``, not reported in the table; the MILP's
bound, if any, is shown as well).  The table gives per backend and budget the
median wall time, the mean and largest gap ``(best - J) / |best|`` in percent,
and how many problems reached the best known J (within 1e-9 relative).  One
row per solve goes to ``benchmarks/out/bench_heuristics.csv``.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np
from saropt.formulations.evaluator import evaluate
from saropt.formulations.problem import SupervisorProblem
from saropt.registry import make_solver

OUT = Path(__file__).parent / "out"


def dump_default(h: int, n: int, steps: int) -> list[Path]:
    """The first ``n`` supervisor problems of the default scenario at horizon ``h`` (cached)."""
    d = OUT / f"heuristics_H{h}"
    files = sorted(d.glob("*.npz"))
    if len(files) >= n:
        return files[:n]
    from saropt.api import run_scenario, with_overrides
    from saropt.world.scenario import default_scenario

    base = default_scenario()
    sup = base.supervisor.model_dump()
    sup.update(horizon=h, budget="small")
    scn = with_overrides(base, controller="cooperative", solver="search", steps=steps,
                         supervisor=sup)
    run_scenario(scn, None, dump_problems=d, plots=False)
    return sorted(d.glob("*.npz"))[:n]


def load(path: Path) -> tuple[SupervisorProblem, list[np.ndarray] | None]:
    problem = SupervisorProblem.load(path)
    warm = None
    if hasattr(SupervisorProblem, "load_warm_start"):
        warm = SupervisorProblem.load_warm_start(path)
    return problem, warm


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=Path, default=None,
                    help="directory of saved problems (*.npz)")
    ap.add_argument("--horizons", default="6,8")
    ap.add_argument("--budgets", default="small,default,large")
    ap.add_argument("--solvers", default="search,pattern,relax,nlp,local")
    ap.add_argument("--reference", default="search:large",
                    help="comma list of solver:budget runs that only feed the best known J")
    ap.add_argument("--n", type=int, default=8, help="problems per horizon (default scenario)")
    ap.add_argument("--steps", type=int, default=300, help="simulated steps when dumping")
    args = ap.parse_args(argv)
    limits = [b for b in args.budgets.split(",") if b]
    solvers = [s for s in args.solvers.split(",") if s]
    reference = [(s.split(":")[0], s.split(":")[1]) for s in args.reference.split(",") if s]

    groups: dict[int, list[Path]] = {}
    if args.problems is not None:
        for f in sorted(args.problems.glob("*.npz")):
            groups.setdefault(SupervisorProblem.load(f).horizon, []).append(f)
    else:
        for h in (int(x) for x in args.horizons.split(",")):
            groups[h] = dump_default(h, args.n, args.steps)

    # warm up imports (cvxpy, casadi) outside the timings
    first = load(next(iter(groups.values()))[0])
    for name in set(solvers) | {s for s, _ in reference}:
        make_solver(name, budget="small").solve(first[0], first[1])

    rows = []
    OUT.mkdir(parents=True, exist_ok=True)
    for h, files in sorted(groups.items()):
        best: dict[str, float] = {}
        bounds: dict[str, float] = {}
        runs = []
        for f in files:
            problem, warm = load(f)
            key = f.name
            for name, lim in reference:
                r = make_solver(name, budget=lim).solve(problem, warm)
                best[key] = max(best.get(key, -np.inf), r.objective)
                if r.bound is not None:
                    bounds[key] = min(bounds.get(key, np.inf), r.bound)
            for name in solvers:
                for lim in limits:
                    r = make_solver(name, budget=lim).solve(problem, warm)
                    assert evaluate(problem, r.paths).feasible, (name, key, r.message)
                    best[key] = max(best.get(key, -np.inf), r.objective)
                    runs.append((key, name, lim, r))
        print(f"\nhorizon {h}: {len(files)} problems"
              + ("; best known J / smallest bound: "
                 + ", ".join(f"{best[k]:.4f}/{bounds.get(k, np.nan):.4f}" for k in sorted(best))))
        print(f"{'solver':8s} {'budget':>8s} {'median t':>9s} {'mean gap %':>11s} "
              f"{'max gap %':>10s} {'at best':>8s}")
        for name in solvers:
            for lim in limits:
                rs = [(k, r) for k, n, l, r in runs if n == name and l == lim]
                gaps = [(best[k] - r.objective) / max(abs(best[k]), 1e-12) for k, r in rs]
                times = [r.wall_time_s for _, r in rs]
                at = sum(g <= 1e-9 for g in gaps)
                print(f"{name:8s} {lim:>8s} {np.median(times):9.3f} {100 * np.mean(gaps):11.3f} "
                      f"{100 * np.max(gaps):10.3f} {at:4d}/{len(rs)}")
                for (k, r), g in zip(rs, gaps):
                    rows.append({"horizon": h, "problem": k, "solver": name, "budget": lim,
                                 "wall_time_s": r.wall_time_s, "objective": r.objective,
                                 "bound": r.bound, "best_known": best[k], "gap_to_best": g,
                                 "status": r.status.value, "message": r.message})
    with open(OUT / "bench_heuristics.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["horizon"])
        w.writeheader()
        w.writerows(rows)
    print(f"\nrows written to {OUT / 'bench_heuristics.csv'} ({time.strftime('%H:%M:%S')})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
