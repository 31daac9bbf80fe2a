"""The time-expanded MILP as the peer: ``milp`` and ``scip`` with the ``large`` budget on
ten-robot supervisor problems, beside ``paths`` (the bound each proves and when).

    python benchmarks/bench_teams_peer.py PROBLEM.npz [PROBLEM.npz ...]

Prints one line per problem and backend: J, bound, gap, status, CPU and wall seconds.
Slow (minutes per call); run it under ``nice`` on a few problems.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from saropt.formulations.problem import SupervisorProblem  # noqa: E402
from saropt.registry import make_solver  # noqa: E402


def main(files: list[str]) -> None:
    backends = os.environ.get("PEER_SOLVERS", "paths,milp,scip").split(",")
    for f in files:
        p = SupervisorProblem.load(f)
        warm = SupervisorProblem.load_warm_start(f)
        for name in backends:
            budget = "default" if name == "paths" else "large"
            solver = make_solver(name, {"gap_tol": 0.01}, budget=budget)
            c0, w0 = time.process_time(), time.perf_counter()
            res = solver.solve(p, warm)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            row = {"problem": f, "solver": name, "budget": budget, "J": res.objective,
                   "bound": res.bound, "gap": res.gap, "status": res.status.value,
                   "cpu_s": round(cpu, 2), "wall_s": round(wall, 2)}
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
