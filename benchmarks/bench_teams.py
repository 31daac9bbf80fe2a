"""Teams of 5, 10 and 20 robots: time to a certified 1 % gap, branch-and-price against the
column-enumeration path of ``paths``, on problems dumped with ``--solver local``.

    python benchmarks/bench_teams.py                              # every setting, sampled
    python benchmarks/bench_teams.py --settings 10r,10r-unseen --sample 6 --old
    python benchmarks/bench_teams.py --closed-loop benchmarks/scenarios/ten_robots_closed_loop.yaml --steps 30

1. Dumps the supervisor problems of the scenarios (``saropt solve SCENARIO --solver local
   --dump-problems DIR``; kept in ``benchmarks/out/teams/dumps/`` and reused).  The
   scenarios under ``benchmarks/scenarios/unseen/`` are held out: nothing was tuned on
   them, and their settings are reported apart (``-unseen``).
2. Solves an evenly spaced sample of each setting's problems with ``saropt.solve(...,
   "paths", gap_tol=0.01)`` at its defaults (branch-and-price for groups of
   ``advanced.teams_from`` robots or more) and, with ``--old``, right after it on the same
   problem with ``advanced.teams_from`` set past the group size (the column-enumeration
   stages), so that the ratio of the two comes from one run.
3. Prints per setting and method: problems, proven within 1 %, median and max CPU
   seconds per call (a call stops at the proof, so that is the time to 1 %), median
   gap; the gap-versus-work curve (median gap over the problems after each amount of
   counted work) and checks that no bound is below the best J any run found.
4. ``--closed-loop``: runs the scenario (cooperative controller, ``paths`` at its
   scenario's options) and reports the supervisor calls, the mean and max decision CPU
   time per step and every call's status and gap.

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
            "work": res.work, "curve": curve}


def _curve_at(rows: list[dict], w: int) -> float:
    gaps = []
    for r in rows:
        seen = [g for wk, g in r["curve"] if wk <= w]
        gaps.append(min(seen) if seen else np.inf)
    return float(np.median(gaps))


def report(rows: list[dict], settings: list[str]) -> None:
    print(f"\n{'setting':34s} {'method':6s} {'probs':>5s} {'<=1%':>6s} {'median s':>9s} "
          f"{'max s':>7s} {'med gap':>8s} {'target':>7s}")
    for s in settings:
        for method in ("new", "old", "also"):
            rs = [r for r in rows if r["setting"] == s and r["method"] == method]
            if not rs:
                continue
            cpu = [r["cpu_s"] for r in rs]
            ok = sum(r["proved"] for r in rs)
            print(f"{SETTINGS[s][1]:34s} {method:6s} {len(rs):5d} {ok:3d}/{len(rs):<2d} "
                  f"{np.median(cpu):9.2f} {np.max(cpu):7.2f} "
                  f"{np.median([r['gap'] for r in rs]):8.4f} {SETTINGS[s][2]:7.1f}")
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


def closed_loop(scenario: Path, steps: int | None) -> None:
    out = OUT / "closed" / scenario.stem
    cmd = SAROPT + ["solve", str(scenario), "--quiet", "--no-plots", "--out", str(out), "--force"]
    if steps:
        cmd += ["--steps", str(steps)]
    w0 = time.perf_counter()
    subprocess.run(cmd, check=True)
    wall = time.perf_counter() - w0
    m = json.loads((out / "metrics.json").read_text())
    calls = [c for c in m["solver_stats"]]
    gaps = [c["gap"] for c in calls if c.get("gap") is not None]
    times = [c["time_s"] for c in calls]
    print(f"{scenario.name}: {m['steps']} steps in {wall:.1f} s wall; {m['supervisor_calls']} "
          f"supervisor calls ({m['supervisor_failures']} failed); mean decision time "
          f"{m['mean_decision_time_s']:.2f} s wall, {m['mean_decision_cpu_s']:.2f} s CPU per step; "
          f"longest call {max(times, default=0):.2f} s wall")
    statuses: dict[str, int] = {}
    for c in calls:
        statuses[c["status"]] = statuses.get(c["status"], 0) + 1
    print(f"  statuses {statuses}; gaps: median {np.median(gaps) if gaps else float('nan'):.4f}, "
          f"max {max(gaps, default=float('nan')):.4f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settings", default=",".join(SETTINGS))
    ap.add_argument("--sample", type=int, default=6, help="problems per setting")
    ap.add_argument("--old", action="store_true",
                    help="also solve every problem without branch-and-price, right after")
    ap.add_argument("--also", type=json.loads, metavar="JSON",
                    help="also solve every problem with these advanced options (method "
                         "'also'), right after, e.g. '{\"team_price_nodes\": 0}'")
    ap.add_argument("--closed-loop", type=Path, help="a scenario to run in closed loop instead")
    ap.add_argument("--steps", type=int, help="steps of the closed loop")
    args = ap.parse_args()
    if args.closed_loop:
        closed_loop(args.closed_loop, args.steps)
        return
    settings = [s for s in args.settings.split(",") if s]
    unknown = sorted(set(settings) - set(SETTINGS))
    if unknown:
        ap.error(f"unknown setting(s) {', '.join(unknown)}; known: {', '.join(SETTINGS)}")
    rows = []
    for s in settings:
        for f in sample(dumps(s), args.sample):
            methods = ("new",) + (("old",) if args.old else ()) + (("also",) if args.also else ())
            for method in methods:
                r = solve(f, method, args.also)
                r["setting"] = s
                rows.append(r)
                print(f"{s:11s} {method} {f.name} J={r['J']:.5f} bound={r['bound']:.5f} "
                      f"gap={r['gap']:.4f} {r['status']} cpu={r['cpu_s']:.2f}s", flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "results.json").write_text(json.dumps(rows))
    report(rows, settings)


if __name__ == "__main__":
    main()
