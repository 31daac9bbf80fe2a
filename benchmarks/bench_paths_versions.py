"""Two versions of the ``paths`` backend on the same supervisor problems, in one run.

    python benchmarks/bench_paths_versions.py --old /path/to/other/tree/.venv/bin/python
    python benchmarks/bench_paths_versions.py --old OLD_PY --settings 2r-H8,2r-H10 --rounds 3

Runs one worker process per interpreter (this one and ``--old``, each importing its own
``saropt``) and hands them the problems of ``benchmarks/bench_certified.py``'s dumps
(``benchmarks/out/certified/``; made by that script) alternately, so that both versions
meet the same machine load.  Each problem is solved ``--rounds`` times per version
(the CPU time kept is the fastest); the first solve is the one compared.  Prints, per
setting, the problems, how many reached the setting's gap, the median and max CPU seconds
of each version and their ratio, and checks that both versions return the same
objective, bound (to 1e-9), certified flag and plan (every robot's path, cell by cell).
Exit status 1 when a plan, objective, bound or flag differs.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from bench_certified import OUT, SETTINGS, problems  # noqa: E402

WORKER = r"""
import json, sys, time
import numpy as np
import saropt
from saropt.formulations.problem import SupervisorProblem
for line in sys.stdin:
    job = json.loads(line)
    p = SupervisorProblem.load(job["file"])
    warm = SupervisorProblem.load_warm_start(job["file"])
    best = None
    for _ in range(job["rounds"]):
        t0 = time.process_time()
        out = saropt.solve(p, "paths", warm, gap_tol=job["gap"])
        cpu = time.process_time() - t0
        if best is None:
            first = out
        best = cpu if best is None else min(best, cpu)
    print(json.dumps({"cpu": best, "objective": first.objective, "bound": first.bound,
                      "certified": first.status is saropt.SolveStatus.OPTIMAL,
                      "plan": [np.asarray(x).tolist() for x in first.paths]}), flush=True)
"""


class Worker:
    """One interpreter solving the problems it is handed (one JSON line each way)."""

    def __init__(self, python: str) -> None:
        self.proc = subprocess.Popen([python, "-c", WORKER], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True)

    def solve(self, f: Path, gap: float, rounds: int) -> dict:
        self.proc.stdin.write(json.dumps({"file": str(f), "gap": gap, "rounds": rounds}) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"worker {self.proc.args[0]} stopped on {f}")
        return json.loads(line)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def same(a: dict, b: dict) -> bool:
    """Same objective and bound (to 1e-9), certified flag and plan."""
    return (abs(a["objective"] - b["objective"]) <= 1e-9
            and abs(a["bound"] - b["bound"]) <= 1e-9
            and a["certified"] == b["certified"] and a["plan"] == b["plan"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", required=True, help="the other version's Python interpreter")
    ap.add_argument("--settings", default="2r-H6,2r-H8,2r-H10,3r-H6,3r-H8")
    ap.add_argument("--sample", type=int, default=0, help="problems per setting (0: every one)")
    ap.add_argument("--rounds", type=int, default=1, help="solves per problem and version")
    args = ap.parse_args()
    settings = [s for s in args.settings.split(",") if s]
    unknown = [s for s in settings if s not in SETTINGS]
    if unknown:
        ap.error(f"unknown setting(s) {', '.join(unknown)}; known: {', '.join(SETTINGS)}")
    new, old = Worker(sys.executable), Worker(args.old)
    table, differ = [], []
    try:
        for s in settings:
            gap = SETTINGS[s][1]
            files = problems(s, args.sample or None)
            if not files:
                ap.error(f"{s}: no problems in {OUT}; run benchmarks/bench_certified.py first")
            res = {"new": [], "old": []}
            for k, f in enumerate(files):  # alternate which version goes first
                order = (("new", new), ("old", old)) if k % 2 == 0 else (("old", old), ("new", new))
                for name, w in order:
                    res[name].append(w.solve(f, gap, args.rounds))
                n_r, o_r = res["new"][-1], res["old"][-1]
                if not same(n_r, o_r):
                    differ.append((s, str(f.relative_to(OUT))))
                print(f"  {s:7s} {f.relative_to(OUT)}  old {o_r['cpu']:7.3f}s  new "
                      f"{n_r['cpu']:7.3f}s  certified {n_r['certified']}  "
                      f"{'same' if same(n_r, o_r) else 'DIFFERENT'}", flush=True)
            table.append((s, len(files), res))
            print(f"{s}: {len(files)} problems done", flush=True)
    finally:
        new.close()
        old.close()
    print(f"\n{'setting':8s} {'probs':>5s} {'proven new/old':>14s} {'median old':>10s} "
          f"{'median new':>10s} {'ratio':>6s} {'max old':>8s} {'max new':>8s} {'ratio':>6s}")
    for s, n, res in table:
        cpu = {k: np.array([r["cpu"] for r in v]) for k, v in res.items()}
        ok = {k: sum(r["certified"] for r in v) for k, v in res.items()}
        mo, mn = np.median(cpu["old"]), np.median(cpu["new"])
        xo, xn = cpu["old"].max(), cpu["new"].max()
        print(f"{s:8s} {n:5d} {ok['new']:>6d}/{ok['old']:<7d} {mo:10.3f} {mn:10.3f} "
              f"{mn / mo:6.2f} {xo:8.3f} {xn:8.3f} {xn / xo:6.2f}")
    print(f"\nproblems whose objective, bound, certified flag or plan differ: {len(differ)}")
    for d in differ:
        print("   ", *d)
    if differ:
        sys.exit(1)


if __name__ == "__main__":
    main()
