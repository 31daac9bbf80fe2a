"""Supervisor backends at their work budgets on problems dumped from the default scenario.

    python benchmarks/bench_supervisor.py                                 # all backends, 3 budgets
    python benchmarks/bench_supervisor.py --horizons 6 --budgets default \
        --solvers search,hybrid,milp,scip,relax,nlp,pattern,local --problems 11
    python benchmarks/bench_supervisor.py --time-limits 1            # the opt-in wall clock

For each horizon: runs the default scenario with the cooperative controller and
solver ``--dump-solver`` (default "local", so that the robots stay in conflict
and there are many calls), dumps its first ``--problems`` supervisor problems
(with their warm starts) to ``benchmarks/out/problems_H{h}/``, then solves each
with each backend at each budget (and each ``--time-limits`` wall clock, if
given) and prints, per backend and budget: the median and largest wall time per
call, the median CPU time per call (this process's; another process's load does
not inflate it), the median work in the backend's unit, J as a fraction of the
best J found, the gap to the best bound, and the statuses.  The full table goes
to ``compare.csv`` beside the problems.  Everything is measured in this one run;
docs/solvers.md records the numbers behind the chosen presets.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from saropt.api import run_scenario, with_overrides
from saropt.compare import COMPARE_COLUMNS, compare_problems, summarise, write_csv
from saropt.world.scenario import default_scenario

OUT = Path(__file__).parent / "out"


def dump(h: int, n: int, steps: int, solver: str) -> list[Path]:
    d = OUT / f"problems_H{h}"
    files = sorted(d.glob("*.npz"))
    if len(files) >= n:
        return files[:n]
    base = default_scenario()
    sup = base.supervisor.model_dump()
    sup.update(horizon=h)
    scn = with_overrides(base, controller="cooperative", solver=solver, steps=steps,
                         supervisor=sup)
    run_scenario(scn, None, dump_problems=d, plots=False)
    return sorted(d.glob("*.npz"))[:n]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizons", default="6")
    ap.add_argument("--budgets", default="small,default,large")
    ap.add_argument("--time-limits", default=None, help="opt-in wall clocks, comma-separated")
    ap.add_argument("--solvers", default="local,search,pattern,hybrid,milp,scip,relax,nlp")
    ap.add_argument("--problems", type=int, default=11)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--dump-solver", default="local")
    args = ap.parse_args()
    budgets = args.budgets.split(",")
    limits = [None] if args.time_limits is None else [float(x) for x in args.time_limits.split(",")]
    solvers = args.solvers.split(",")
    f = lambda v, fmt: "-" if v is None else format(v, fmt)
    for h in (int(x) for x in args.horizons.split(",")):
        files = dump(h, args.problems, args.steps, args.dump_solver)
        rows = compare_problems(files, solvers, budgets, limits)
        write_csv(OUT / f"problems_H{h}" / "compare.csv", rows, COMPARE_COLUMNS)
        print(f"\nhorizon {h}: {len(files)} problems from the default scenario")
        print(f"{'solver':8s} {'budget':8s} {'limit':>5s} {'med t':>7s} {'max t':>7s} "
              f"{'med cpu':>7s} {'work':>8s} {'J/best J':>9s} {'mean gap':>9s} "
              f"{'max gap':>8s}  statuses")
        for s in summarise(rows):
            print(f"{s['solver']:8s} {s['budget']:8s} {f(s['time_limit_s'], '5.2f'):>5s} "
                  f"{f(s['median_time_s'], '7.2f')} {f(s['max_time_s'], '7.2f')} "
                  f"{f(s['median_cpu_time_s'], '7.2f')} {f(s['median_work'], '8.0f')} "
                  f"{f(s['mean_fraction_of_best_J'], '9.4f')} "
                  f"{f(s['mean_gap_to_best_bound'], '9.2%')} {f(s['max_gap_to_best_bound'], '8.2%')}"
                  f"  {s['statuses']}", flush=True)


if __name__ == "__main__":
    main()
