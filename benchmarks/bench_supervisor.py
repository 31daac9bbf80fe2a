"""Supervisor backends on problems dumped from the default scenario (issue 3's benchmark).

    python benchmarks/bench_supervisor.py --horizons 6,8 --limits 0.25,1,5 \
        --solvers milp,scip,relax,nlp,pattern,search,local --problems 8

For each horizon: runs the default scenario with the cooperative controller (solver
``search``, so the states visited do not depend on the backend under test), dumps its
first ``--problems`` supervisor problems (with their warm starts) to
``benchmarks/out/problems_H{h}/``, then solves each with each backend at each time
limit and prints, per backend and limit, the median time and J as a fraction of the
best bound found (and the gap to it).  The full table goes to ``compare.csv`` beside the
problems.  Everything is measured in this one run.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from saropt.api import run_scenario, with_overrides
from saropt.compare import COMPARE_COLUMNS, compare_problems, summarise, write_csv
from saropt.world.scenario import default_scenario

OUT = Path(__file__).parent / "out"


def dump(h: int, n: int, steps: int) -> list[Path]:
    d = OUT / f"problems_H{h}"
    files = sorted(d.glob("*.npz"))
    if len(files) >= n:
        return files[:n]
    base = default_scenario()
    sup = base.supervisor.model_dump()
    sup.update(horizon=h, time_limit_s=0.25)
    scn = with_overrides(base, controller="cooperative", solver="search", steps=steps,
                         supervisor=sup)
    run_scenario(scn, None, dump_problems=d)
    return sorted(d.glob("*.npz"))[:n]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--horizons", default="6,8")
    ap.add_argument("--limits", default="0.25,1,5")
    ap.add_argument("--solvers", default="milp,scip,relax,nlp,pattern,search,local")
    ap.add_argument("--problems", type=int, default=8)
    ap.add_argument("--steps", type=int, default=150)
    args = ap.parse_args()
    limits = [float(x) for x in args.limits.split(",")]
    solvers = args.solvers.split(",")
    for h in (int(x) for x in args.horizons.split(",")):
        files = dump(h, args.problems, args.steps)
        rows = compare_problems(files, solvers, limits)
        write_csv(OUT / f"problems_H{h}" / "compare.csv", rows, COMPARE_COLUMNS)
        print(f"\nhorizon {h}: {len(files)} problems from the default scenario")
        print(f"{'solver':8s} {'limit':>6s} {'median t':>9s} {'J/best bound':>13s} "
              f"{'mean gap':>9s} {'max gap':>8s} {'J/best J':>9s}")
        for s in summarise(rows):
            rs = [r for r in rows if r["solver"] == s["solver"] and r["time_limit_s"] == s["time_limit_s"]]
            fr = [r["fraction_of_best_bound"] for r in rs if r["fraction_of_best_bound"] is not None]
            f = lambda v, fmt: "-" if v is None else format(v, fmt)
            print(f"{s['solver']:8s} {s['time_limit_s']:6.2f} {f(s['median_time_s'], '9.3f')} "
                  f"{f(sum(fr) / len(fr) if fr else None, '13.4f')} "
                  f"{f(s['mean_gap_to_best_bound'], '9.2%')} {f(s['max_gap_to_best_bound'], '8.2%')} "
                  f"{f(s['mean_fraction_of_best_J'], '9.4f')}")


if __name__ == "__main__":
    main()
