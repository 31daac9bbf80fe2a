"""Calibrate the ``paper`` profile's pattern-search evaluation budget (docs/profiles.md).

    python benchmarks/calibrate_paper_budget.py                       # seeds 21-23, 300 steps
    python benchmarks/calibrate_paper_budget.py --seeds 21 --steps 100 --budgets 500,2000

The paper reports a mean decision time per step of 4.5 s for the cooperative
controller and 8.6 s for pure MPC (Table 5): pure MPC spends 1.9 times the
cooperative controller's compute.  This script runs both controllers on the
built-in general case under ``profile: paper`` for each candidate budget
``max_evaluations`` (black-box calls of the pattern search per supervisor call)
and prints, per budget, the evaluations per step (deterministic) and the mean
CPU time of a decision per step of each controller (``time.process_time`` around
every ``decide`` call: unlike the wall-clock decision time of metrics.json it
does not count the time the process waits for a core on a shared machine),
measured in this one process with the runs interleaved seed by seed.
The seeds default to 21-23, outside the 20 seeds of the studies, so that the
budget is not tuned on the runs it is judged by.
"""

from __future__ import annotations

import argparse
import re
import time

import numpy as np

from saropt.registry import build_controller
from saropt.metrics import run_metrics
from saropt.world.merge import deep_merge
from saropt.world.scenario import DEFAULT_SCENARIO_PATH, parse_scenario, read_yaml
from saropt.simulation import seed_streams, simulate

_EVALS = re.compile(r"(\d+) evaluations")


def _run(controller: str, seed: int, steps: int, budget: int | None) -> dict:
    over = {"profile": "paper", "controller": controller, "seed": seed, "steps": steps,
            # None: no cap (the search stops at its mesh tolerance)
            "supervisor": {"solver_options": {"max_evaluations": budget or 10**9}}}
    scn = parse_scenario(deep_merge(dict(read_yaml(DEFAULT_SCENARIO_PATH)), over))
    ctrl = build_controller(scn, seed_streams(seed)["controller"], controller)
    decide, cpu = ctrl.decide, [0.0]

    def timed(view):
        t0 = time.process_time()
        try:
            return decide(view)
        finally:
            cpu[0] += time.process_time() - t0

    ctrl.decide = timed
    m = run_metrics(simulate(scn, controller=ctrl))
    evals = sum(int(_EVALS.match(c["message"]).group(1)) for c in m["solver_stats"]
                if _EVALS.match(c["message"] or ""))
    return {"dt": cpu[0] / steps, "evals": evals / steps,
            "cert": m["final_certainty_percent"], "calls": m["supervisor_calls"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="21,22,23")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--budgets", default="250,500,1000,1500,2000,3000,none")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    budgets = [None if b == "none" else int(b) for b in args.budgets.split(",")]
    print(f"general case, profile paper, seeds {seeds}, {args.steps} steps")
    print(f"{'budget':>7s} {'pure evals/step':>16s} {'coop evals/step':>16s} {'pure cpu ms':>13s} "
          f"{'coop cpu ms':>13s} {'ratio':>6s} {'pure cert %':>12s} {'coop cert %':>12s}")
    for b in budgets:
        pure, coop = [], []
        for s in seeds:  # interleaved, so that a change of the machine's load hits both
            pure.append(_run("pure_mpc", s, args.steps, b))
            coop.append(_run("cooperative", s, args.steps, b))
        pm = {k: float(np.mean([r[k] for r in pure])) for k in pure[0]}
        cm = {k: float(np.mean([r[k] for r in coop])) for k in coop[0]}
        print(f"{'none' if b is None else b:>7} {pm['evals']:16.0f} {cm['evals']:16.1f} "
              f"{1000 * pm['dt']:13.1f} {1000 * cm['dt']:13.1f} {pm['dt'] / cm['dt']:6.2f} "
              f"{pm['cert']:12.1f} {cm['cert']:12.1f}")


if __name__ == "__main__":
    main()
