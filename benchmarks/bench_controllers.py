"""Mean decision time per step of controllers on the built-in default scenario.

    python benchmarks/bench_controllers.py                      # selfish, 100 steps
    python benchmarks/bench_controllers.py --controllers selfish,cooperative --steps 100
    python benchmarks/bench_controllers.py --controllers cooperative --solver search

Prints, per controller: mean / median / max decision time per step, supervisor calls,
and the final certainty, all from one run each (seed 0 unless --seed).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from saropt.api import with_overrides
from saropt.metrics import run_metrics
from saropt.world.scenario import default_scenario
from saropt.simulation import simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default="selfish")
    ap.add_argument("--solver", default=None)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--budget", default=None, help="supervisor.budget: small, default, large")
    ap.add_argument("--time-limit", type=float, default=None, help="opt-in wall clock per call")
    args = ap.parse_args()
    base = default_scenario()
    if args.time_limit is not None or args.budget is not None:
        sup = base.supervisor.model_dump()
        if args.time_limit is not None:
            sup["time_limit_s"] = args.time_limit
        if args.budget is not None:
            sup["budget"] = args.budget
        base = with_overrides(base, supervisor=sup)
    print(f"default scenario, {args.steps} steps, seed {args.seed}")
    print(f"{'controller':12s} {'solver':7s} {'mean ms':>8s} {'median':>8s} {'max':>8s} "
          f"{'calls':>6s} {'fail':>5s} {'cert %':>7s} {'wall s':>7s}")
    for name in args.controllers.split(","):
        scn = with_overrides(base, controller=name, solver=args.solver, steps=args.steps,
                             seed=args.seed)
        t0 = time.perf_counter()
        rec = simulate(scn)
        wall = time.perf_counter() - t0
        m = run_metrics(rec)
        d = rec.decision_time[1:] * 1000
        print(f"{name:12s} {scn.solver:7s} {d.mean():8.2f} {np.median(d):8.2f} {d.max():8.1f} "
              f"{m['supervisor_calls']:6d} {m['supervisor_failures']:5d} "
              f"{m['final_certainty_percent']:7.2f} {wall:7.1f}")


if __name__ == "__main__":
    main()
