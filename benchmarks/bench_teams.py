"""Teams of 5, 10 and 20 robots: time to a certified 1 % gap, branch-and-price against the
column-enumeration path of ``paths``, on problems dumped with ``--solver local``.

    python benchmarks/bench_teams.py                              # every setting, sampled
    python benchmarks/bench_teams.py --settings 10r,10r-unseen --sample 6 --old
    python benchmarks/bench_teams.py --sample 4 --baseline OTHER_CHECKOUT/.venv/bin/python
    python benchmarks/bench_teams.py --closed-loop benchmarks/scenarios/ten_robots_closed_loop.yaml --steps 30

1. Dumps the supervisor problems of the scenarios (``saropt solve SCENARIO --solver local
   --dump-problems DIR``; kept in ``benchmarks/out/teams/dumps/`` and reused).  The
   scenarios under ``benchmarks/scenarios/unseen/`` are held out: nothing was tuned on
   them, and their settings are reported apart (``-unseen``).
2. Solves an evenly spaced sample of each setting's problems with ``saropt.solve(...,
   "paths", gap_tol=0.01)`` at its defaults (branch-and-price for groups of
   ``advanced.teams_from`` robots or more) and, with ``--old``, right after it on the same
   problem with ``advanced.teams_from`` set past the group size (the column-enumeration
   stages), so that the ratio of the two comes from one run; with ``--baseline PYTHON``,
   right after it by another installation of saropt (another checkout's interpreter;
   method ``base``), both then in a child process each that times its own CPU, and a
   per-problem table of both.
3. Prints per setting and method: problems, proven within 1 %, median and max CPU
   seconds per call (a call stops at the proof, so that is the time to 1 %), median
   gap, median work to a certified 1 %; the gap-versus-work curve (median gap over the problems after each amount of
   counted work) and checks that no bound is below the best J any run found.
4. ``--closed-loop``: runs the scenario in this process (cooperative controller, one
   ``paths`` instance at the scenario's options, updated by ``--options``) and prints every
   call's status, gap, CPU time, work and the work after which it was within 1 %, then the
   steps, calls, mean decision CPU per step, mean and max CPU per call, calls within 1 %,
   the worst gap, the peak memory and the gap-versus-work curve over the calls;
   ``--repeat`` runs it again and checks the trajectories are byte-identical.

BLAS runs on one thread; CPU times are the process's (another process's load does not
inflate them much, the wall clock it does).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import yaml  # noqa: E402

import saropt  # noqa: E402
from saropt.formulations.problem import SupervisorProblem  # noqa: E402

HERE = Path(__file__).parent
OUT = HERE / "out" / "teams"
SCN = HERE / "scenarios"
SAROPT = [sys.executable, "-m", "saropt.cli"]
GAP = 0.01
#: setting: (scenario, label, target median CPU s)
SETTINGS = {
    "5r": (SCN / "five_robots_100x100.yaml", "5 robots, 100 x 100, clustered", 1.0),
    "5r-unseen": (SCN / "unseen/five_robots_spread_unseen.yaml", "5 robots (held out)", 1.0),
    "10r": (SCN / "ten_robots_100x100.yaml", "10 robots, 100 x 100, clustered", 2.0),
    "10r-unseen": (SCN / "unseen/ten_robots_unseen.yaml", "10 robots (held out)", 2.0),
    "20r": (SCN / "twenty_robots_150x150.yaml", "20 robots, 150 x 150, 2 clusters", 10.0),
    "20r-unseen": (SCN / "unseen/twenty_robots_unseen.yaml", "20 robots (held out)", 10.0),
}
WORK_POINTS = (10**4, 10**5, 3 * 10**5, 10**6, 3 * 10**6, 10**7)


def dumps(setting: str) -> list[Path]:
    """The setting's dumped problems (dumped first when missing)."""
    scenario = SETTINGS[setting][0]
    folder = OUT / "dumps" / scenario.stem
    if not any(folder.glob("problem_*.npz")):
        tmp = folder.with_name(folder.name + ".tmp")
        subprocess.run(SAROPT + ["solve", str(scenario), "--solver", "local", "--quiet",
                                 "--no-plots", "--dump-problems", str(tmp),
                                 "--out", str(OUT / "runs" / scenario.stem), "--force"],
                       check=True)
        tmp.rename(folder)
    return sorted(folder.glob("problem_*.npz"))


def sample(files: list[Path], n: int) -> list[Path]:
    if len(files) <= n:
        return files
    return [files[int(k)] for k in np.linspace(0, len(files) - 1, n).round()]


def solve(f: Path, method: str, also: dict | None = None) -> dict:
    """One call of ``paths`` at gap 1 %: ``new`` (its defaults), ``old`` (no branch-and-price)
    or ``also`` (the ``advanced`` options ``also``)."""
    p = SupervisorProblem.load(f)
    warm = SupervisorProblem.load_warm_start(f)
    opts: dict = {"gap_tol": GAP}
    if method == "old":
        opts["advanced"] = {"teams_from": 10**6}
    elif method == "also":
        opts["advanced"] = dict(also or {})
    c0 = time.process_time()
    res = saropt.solve(p, "paths", warm, **opts)
    cpu = time.process_time() - c0
    trace = res.info.get("trace", [])
    curve = [(int(t["work"]), (t["bound"] - t["value"]) / max(abs(t["bound"]), 1e-9))
             for t in trace if t["bound"] is not None]
    return {"problem": f.name, "method": method, "J": res.objective, "bound": res.bound,
            "gap": res.gap, "status": res.status.value,
            "proved": res.status is saropt.SolveStatus.OPTIMAL, "cpu_s": cpu,
            "work": res.work, "curve": curve, "counters": res.info.get("work", {}),
            "groups": [{k: g.get(k) for k in ("robots", "method", "finished", "stopped",
                                              "bb_nodes", "bb_lp_work")}
                       for g in res.info.get("groups", [])]}


#: What a ``--baseline`` child runs: one call at gap 1 % (the backend's modules imported
#: before the clock starts), its result as one JSON line.
_CHILD = """
import json, sys, time
import highspy, saropt, saropt.solvers.paths.solver
from saropt.formulations.problem import SupervisorProblem
p = SupervisorProblem.load(sys.argv[1])
warm = SupervisorProblem.load_warm_start(sys.argv[1])
c0 = time.process_time()
res = saropt.solve(p, "paths", warm, gap_tol=float(sys.argv[2]))
cpu = time.process_time() - c0
trace = res.info.get("trace", [])
print(json.dumps({"J": res.objective, "bound": res.bound, "gap": res.gap,
                  "status": res.status.value, "cpu_s": cpu, "work": int(res.work),
                  "counters": res.info.get("work", {}),
                  "curve": [(int(t["work"]), (t["bound"] - t["value"]) / max(abs(t["bound"]), 1e-9))
                            for t in trace if t["bound"] is not None],
                  "groups": [{k: g.get(k) for k in ("robots", "method", "finished", "stopped",
                                                    "bb_nodes", "bb_lp_work")}
                             for g in res.info.get("groups", [])]}))
"""


def solve_child(f: Path, python: str, method: str) -> dict:
    """One call at gap 1 % in a child process of ``python`` (this interpreter for ``new``,
    another checkout's for ``base``), so both pay the same start-up."""
    out = subprocess.run([python, "-c", _CHILD, str(f), str(GAP)], check=True,
                         capture_output=True, text=True, env={**os.environ, "PYTHONPATH": ""})
    r = json.loads(out.stdout.strip().splitlines()[-1])
    r.update(problem=f.name, method=method, proved=r["status"] == "optimal")
    return r


def per_problem(rows: list[dict]) -> None:
    """Per problem: CPU s, gap and status of this code (``new``) and the baseline (``base``)."""
    print(f"\n{'setting':11s} {'problem':22s} {'base s':>8s} {'new s':>8s} {'base gap':>9s} "
          f"{'new gap':>9s} {'base status':>12s} {'new status':>11s}")
    for r in rows:
        if r["method"] != "new":
            continue
        b = next((q for q in rows if q["method"] == "base" and q["setting"] == r["setting"]
                  and q["problem"] == r["problem"]), None)
        if b is None:
            continue
        print(f"{r['setting']:11s} {r['problem']:22s} {b['cpu_s']:8.2f} {r['cpu_s']:8.2f} "
              f"{b['gap']:9.4f} {r['gap']:9.4f} {b['status']:>12s} {r['status']:>11s}")


def _work_to(curve: list[tuple[int, float]], gap: float) -> float:
    """The work after which a certified gap of ``gap`` was first reached (inf: never)."""
    return next((float(w) for w, g in curve if g <= gap), np.inf)


def _curve_at(rows: list[dict], w: int) -> float:
    gaps = []
    for r in rows:
        seen = [g for wk, g in r["curve"] if wk <= w]
        gaps.append(min(seen) if seen else np.inf)
    return float(np.median(gaps))


def report(rows: list[dict], settings: list[str]) -> None:
    print(f"\n{'setting':34s} {'method':6s} {'probs':>5s} {'<=1%':>6s} {'median s':>9s} "
          f"{'max s':>7s} {'med gap':>8s} {'target':>7s} {'med work to 1%':>15s}")
    for s in settings:
        for method in ("new", "old", "also", "base"):
            rs = [r for r in rows if r["setting"] == s and r["method"] == method]
            if not rs:
                continue
            cpu = [r["cpu_s"] for r in rs]
            ok = sum(r["proved"] for r in rs)
            print(f"{SETTINGS[s][1]:34s} {method:6s} {len(rs):5d} {ok:3d}/{len(rs):<2d} "
                  f"{np.median(cpu):9.2f} {np.max(cpu):7.2f} "
                  f"{np.median([r['gap'] for r in rs]):8.4f} {SETTINGS[s][2]:7.1f} "
                  f"{np.median([_work_to(r['curve'], GAP) for r in rs]):15.3g}")
    print("\ngap versus work (median over the problems of the best certified gap after w units)")
    print(f"{'setting':14s} {'method':6s} " + " ".join(f"{w:>9.0e}" for w in WORK_POINTS))
    for s in settings:
        for method in ("new", "old", "also"):
            rs = [r for r in rows if r["setting"] == s and r["method"] == method]
            if rs:
                print(f"{s:14s} {method:6s} " + " ".join(f"{_curve_at(rs, w):9.4f}"
                                                         for w in WORK_POINTS))
    bad = []
    for prob in {(r["setting"], r["problem"]) for r in rows}:
        rs = [r for r in rows if (r["setting"], r["problem"]) == prob]
        best = max(r["J"] for r in rs)
        bad += [(prob, r["method"], r["bound"], best) for r in rs
                if r["bound"] is not None and r["bound"] < best - 1e-7 * max(1.0, abs(best))]
    print(f"\nbounds below the best J any run found: {len(bad)}")
    for b in bad:
        print("   ", b)


def _timed(solver, calls: list[dict]):
    """``solver`` with its ``solve`` recording each call's CPU time, status, gap, work and trace."""
    inner = solver.solve

    def solve(problem, warm_start=None, **kw):
        c0 = time.process_time()
        res = inner(problem, warm_start, **kw)
        calls.append({"step": int(problem.step), "cpu_s": time.process_time() - c0,
                      "status": res.status.value, "gap": res.gap, "work": int(res.work),
                      "J": res.objective, "bound": res.bound,
                      "trace": [(int(t["work"]), t["value"], t["bound"])
                                for t in res.info.get("trace", [])]})
        print(_call_line(calls[-1]), flush=True)
        return res

    solver.solve = solve
    return solver


def _call_line(c: dict) -> str:
    t1 = _time_to(c, GAP)
    gap = c["gap"] if c["gap"] is not None else float("nan")
    return (f"{c['step']:4d} {c['status']:8s} {gap:8.4f} {c['cpu_s']:7.2f} {c['work']:9d} "
            f"{t1 if t1 is not None else '-':>10}")


def _loop(scenario: Path, steps: int | None, options: dict) -> tuple[object, list[dict], float]:
    from saropt.solvers.paths import PathsSolver

    data = yaml.safe_load(scenario.read_text())
    sup = dict(data.get("supervisor") or {})
    opts = {**sup.pop("solver_options", {}), **options}
    data["supervisor"] = sup
    calls: list[dict] = []
    solver = _timed(PathsSolver(**opts), calls)
    c0 = time.process_time()
    rec = saropt.run(data, solver=solver, steps=steps)
    return rec, calls, time.process_time() - c0


def _time_to(call: dict, gap: float) -> int | None:
    """The work after which the call's certified gap was first within ``gap`` (None: never)."""
    w = _work_to([(w, (b - v) / max(abs(b), 1e-9)) for w, v, b in call["trace"]
                  if b is not None], gap)
    return None if w == np.inf else int(w)


def closed_loop(scenario: Path, steps: int | None, options: dict, repeat: bool) -> None:
    """Run ``scenario`` in closed loop (``paths`` at its options updated by ``options``), in
    this process; print every call and the summary; with ``repeat`` run it again and compare
    the trajectories byte for byte."""
    import resource

    print(f"{'step':>4s} {'status':8s} {'gap':>8s} {'cpu s':>7s} {'work':>9s} {'work to 1%':>10s}")
    rec, calls, cpu = _loop(scenario, steps, options)
    gaps = [c["gap"] for c in calls if c["gap"] is not None]
    cpus = [c["cpu_s"] for c in calls]
    ok = sum(1 for g in gaps if g <= GAP + 1e-12)
    steps_run = rec.positions.shape[0] - 1
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"{scenario.name}: {steps_run} steps, {len(calls)} supervisor calls; decision CPU per "
          f"step mean {rec.metrics['mean_decision_cpu_s']:.2f} s; supervisor CPU per call mean "
          f"{np.mean(cpus) if cpus else 0:.2f} s, max {max(cpus, default=0):.2f} s; "
          f"{ok}/{len(gaps)} calls within {GAP:.0%}, worst gap {max(gaps, default=float('nan')):.4f}; "
          f"run CPU {cpu:.1f} s; peak RSS {peak:.0f} MB")
    print("gap versus work (median over the calls of the best certified gap after w units)")
    curve_rows = [{"curve": [(w, (b - v) / max(abs(b), 1e-9)) for w, v, b in c["trace"]
                             if b is not None]} for c in calls]
    print(" ".join(f"{w:>9.0e}" for w in WORK_POINTS))
    print(" ".join(f"{_curve_at(curve_rows, w):9.4f}" for w in WORK_POINTS))
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f"closed_{scenario.stem}.json").write_text(json.dumps(calls))
    if repeat:
        print("re-run:")
        again, _, _ = _loop(scenario, steps, options)
        same = rec.positions.tobytes() == again.positions.tobytes()
        print(f"re-run trajectories byte-identical: {same}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settings", default=",".join(SETTINGS))
    ap.add_argument("--sample", type=int, default=6, help="problems per setting")
    ap.add_argument("--old", action="store_true",
                    help="also solve every problem without branch-and-price, right after")
    ap.add_argument("--also", type=json.loads, metavar="JSON",
                    help="also solve every problem with these advanced options (method "
                         "'also'), right after, e.g. '{\"team_price_nodes\": 0}'")
    ap.add_argument("--baseline", metavar="PYTHON",
                    help="also solve every problem with the saropt this interpreter imports "
                         "(another checkout's venv), right after")
    ap.add_argument("--closed-loop", type=Path, help="a scenario to run in closed loop instead")
    ap.add_argument("--steps", type=int, help="steps of the closed loop")
    ap.add_argument("--options", type=json.loads, default={},
                    help="closed loop: JSON of paths options over the scenario's")
    ap.add_argument("--repeat", action="store_true",
                    help="closed loop: run it twice and compare the trajectories")
    args = ap.parse_args()
    if args.closed_loop:
        closed_loop(args.closed_loop, args.steps, args.options, args.repeat)
        return
    settings = [s for s in args.settings.split(",") if s]
    unknown = sorted(set(settings) - set(SETTINGS))
    if unknown:
        ap.error(f"unknown setting(s) {', '.join(unknown)}; known: {', '.join(SETTINGS)}")
    rows = []
    for s in settings:
        for f in sample(dumps(s), args.sample):
            methods = ("new",) + (("old",) if args.old else ()) + (("also",) if args.also else ())
            for method in methods + (("base",) if args.baseline else ()):
                if args.baseline and method in ("new", "base"):
                    r = solve_child(f, sys.executable if method == "new" else args.baseline,
                                    method)
                else:
                    r = solve(f, method, args.also)
                r["setting"] = s
                rows.append(r)
                print(f"{s:11s} {method} {f.name} J={r['J']:.5f} bound={r['bound']:.5f} "
                      f"gap={r['gap']:.4f} {r['status']} cpu={r['cpu_s']:.2f}s", flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "results.json").write_text(json.dumps(rows))
    report(rows, settings)
    if args.baseline:
        per_problem(rows)


if __name__ == "__main__":
    main()
