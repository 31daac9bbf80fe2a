"""The time-expanded MILP as the peer: ``milp`` (HiGHS) and ``scip`` with the ``large`` budget
on ten-robot supervisor problems, beside ``paths``: the bound each proves and when.

    python benchmarks/bench_teams_peer.py                       # 3 problems, 600 s per MILP call
    python benchmarks/bench_teams_peer.py --time-limit 120 --jobs 1 --solvers paths,milp
    python benchmarks/bench_teams_peer.py --problems A.npz,B.npz

1. Dumps the first supervisor steps of ``ten_robots_100x100.yaml`` and
   ``unseen/ten_robots_unseen.yaml`` (``saropt solve SCENARIO --solver local --steps 7
   --dump-problems DIR``, kept in ``benchmarks/out/teams_peer/dumps/`` and reused) and
   takes step 0 of both and step 6 of the first (or the ``--problems`` given).
2. Solves each with ``paths`` (``gap_tol`` 0.01, its default budget) and with ``milp``
   and ``scip`` (``gap_tol`` 0.01, the ``large`` budget, and the wall-clock cap
   ``time_limit_s`` = ``--time-limit``, since ``large`` alone runs for more than an
   hour on these problems).  Every call's progress entries (``info["trace"]``: the
   incumbent's exact J and the best proven bound) are stamped with the process's CPU
   seconds as they arrive; ``--jobs`` calls run side by side, one thread each.
3. Prints per problem and backend: final J, bound, gap, status, CPU and wall seconds,
   the CPU seconds at which the trace first reached a 10 %, 5 % and 1 % gap ("never"),
   and J minus the J of ``paths``; then checks that no bound of any backend is below
   the best J any backend found on the problem.
4. Writes the trajectories (problem, backend, stage, cpu_s, wall_s, work, value,
   bound, gap) to ``trajectories.csv`` and the table's rows to ``results.json`` in
   ``--out`` (default ``benchmarks/out/teams_peer/``).

The gap is ``(bound - J) / |bound|`` (:func:`saropt.solvers.base.relative_gap`).  The
wall clock is shared with other processes; the CPU seconds are the call's own.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import json  # noqa: E402
import multiprocessing  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

HERE = Path(__file__).parent
OUT = HERE / "out" / "teams_peer"
SCN = HERE / "scenarios"
SAROPT = [sys.executable, "-m", "saropt.cli"]
GAP = 0.01
THRESHOLDS = (0.10, 0.05, 0.01)
#: the default problems: (scenario, dumped file)
DEFAULT = ((SCN / "ten_robots_100x100.yaml", "problem_00001_000.npz"),
           (SCN / "unseen/ten_robots_unseen.yaml", "problem_00001_000.npz"),
           (SCN / "ten_robots_100x100.yaml", "problem_00007_006.npz"))
DUMP_STEPS = 7


def dumped(scenario: Path, name: str) -> Path:
    """The dumped problem ``name`` of ``scenario`` (its first steps dumped first when missing)."""
    folder = OUT / "dumps" / scenario.stem
    if not (folder / name).exists():
        tmp = folder.with_name(folder.name + ".tmp")
        subprocess.run(SAROPT + ["solve", str(scenario), "--solver", "local", "--quiet",
                                 "--no-plots", "--steps", str(DUMP_STEPS), "--dump-problems",
                                 str(tmp), "--out", str(OUT / "runs" / scenario.stem),
                                 "--force"], check=True)
        if folder.exists():
            for f in folder.iterdir():
                f.unlink()
            folder.rmdir()
        tmp.rename(folder)
    return folder / name


def solve(f: str, backend: str, time_limit: float) -> dict:
    """One call; its result and its trace stamped with CPU seconds."""
    from saropt.formulations.problem import SupervisorProblem
    from saropt.registry import make_solver
    from saropt.solvers.base import relative_gap

    p = SupervisorProblem.load(f)
    warm = SupervisorProblem.load_warm_start(f)
    opts: dict = {"gap_tol": GAP}
    budget = "default" if backend == "paths" else "large"
    if backend != "paths":
        opts["time_limit_s"] = time_limit
    solver = make_solver(backend, opts, budget=budget)
    points: list[dict] = []
    c0, w0 = time.process_time(), time.perf_counter()

    def stamp(entry: dict) -> None:
        points.append({**entry, "cpu_s": time.process_time() - c0,
                       "wall_s": time.perf_counter() - w0})

    res = solver.solve(p, warm, progress=stamp)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    # the final state as returned (the trace's last entry can precede the last bound update)
    points.append({"stage": "result", "work": res.work, "value": res.objective,
                   "bound": res.bound, "cpu_s": cpu, "wall_s": wall})
    for pt in points:
        pt["gap"] = (None if pt["bound"] is None
                     else relative_gap(pt["bound"], pt["value"]))
    return {"problem": f"{Path(f).parent.name}/{Path(f).stem}", "backend": backend,
            "budget": budget, "time_limit_s": None if backend == "paths" else time_limit,
            "J": res.objective, "bound": res.bound, "gap": res.gap, "status": res.status.value,
            "work": res.work, "work_unit": res.work_unit, "cpu_s": cpu, "wall_s": wall,
            "trace": points}


def first_cpu_at(points: list[dict], gap: float) -> float | None:
    """CPU seconds of the first trace point at or below ``gap`` (None: never)."""
    return next((pt["cpu_s"] for pt in points if pt["gap"] is not None and pt["gap"] <= gap), None)


def report(rows: list[dict]) -> None:
    head = (f"{'problem':36s} {'backend':7s} {'J':>9s} {'bound':>9s} {'gap':>7s} {'status':10s} "
            f"{'CPU s':>7s} {'wall s':>7s} " + " ".join(f"{'t' + format(g, '.0%'):>6s}"
                                                        for g in THRESHOLDS) + f" {'J-Jpaths':>9s}")
    print("\n" + head)
    for prob in dict.fromkeys(r["problem"] for r in rows):
        rs = [r for r in rows if r["problem"] == prob]
        ref = next((r["J"] for r in rs if r["backend"] == "paths"), None)
        for r in rs:
            ts = [first_cpu_at(r["trace"], g) for g in THRESHOLDS]
            gap = "-" if r["gap"] is None else f"{r['gap']:.4f}"
            bound = "-" if r["bound"] is None else f"{r['bound']:.4f}"
            diff = "" if ref is None else f"{r['J'] - ref:+9.4f}"
            print(f"{prob:36s} {r['backend']:7s} {r['J']:9.4f} {bound:>9s} {gap:>7s} "
                  f"{r['status']:10s} {r['cpu_s']:7.1f} {r['wall_s']:7.1f} "
                  + " ".join(f"{'never' if t is None else format(t, '.1f'):>6s}" for t in ts)
                  + f" {diff}")
    bad = []
    for prob in dict.fromkeys(r["problem"] for r in rows):
        rs = [r for r in rows if r["problem"] == prob]
        best = max(r["J"] for r in rs)
        for r in rs:
            bounds = [pt["bound"] for pt in r["trace"] if pt["bound"] is not None]
            low = min(bounds, default=None)
            if low is not None and low < best - 1e-7 * max(1.0, abs(best)):
                bad.append((prob, r["backend"], low, best))
    print(f"\nbounds (any trace point) below the best J any backend found: {len(bad)}")
    for b in bad:
        print("   ", b)


def write(rows: list[dict], out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    keys = ("stage", "cpu_s", "wall_s", "work", "value", "bound", "gap")
    with open(out / "trajectories.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("problem", "backend", *keys))
        for r in rows:
            for pt in r["trace"]:
                w.writerow((r["problem"], r["backend"], *(pt.get(k) for k in keys)))
    (out / "results.json").write_text(json.dumps(
        [{k: v for k, v in r.items() if k != "trace"} for r in rows], indent=1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", help="comma-separated problem files (default: the three above)")
    ap.add_argument("--solvers", default="paths,milp,scip")
    ap.add_argument("--time-limit", type=float, default=600.0,
                    help="time_limit_s of every milp / scip call (wall-clock seconds)")
    ap.add_argument("--jobs", type=int, default=2, help="calls run side by side")
    ap.add_argument("--out", type=Path, default=OUT,
                    help="folder of trajectories.csv and results.json")
    args = ap.parse_args()
    files = ([Path(f) for f in args.problems.split(",") if f] if args.problems
             else [dumped(s, n) for s, n in DEFAULT])
    backends = [b for b in args.solvers.split(",") if b]
    tasks = [(str(f), b) for f in files for b in backends]
    rows = []
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, args.jobs), mp_context=ctx) as pool:
        futures = [pool.submit(solve, f, b, args.time_limit) for f, b in tasks]
        for fut in futures:
            r = fut.result()
            rows.append(r)
            print(f"{r['problem']} {r['backend']}: J={r['J']:.5f} bound={r['bound']} "
                  f"status={r['status']} cpu={r['cpu_s']:.1f}s wall={r['wall_s']:.1f}s "
                  f"({len(r['trace'])} trace points)", flush=True)
            write(rows, args.out)
    report(rows)


if __name__ == "__main__":
    main()
