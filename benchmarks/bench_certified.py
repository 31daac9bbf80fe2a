"""Time to a certified gap: the "paths" backend against the MILP backends.

    python benchmarks/bench_certified.py                      # everything, a few minutes
    python benchmarks/bench_certified.py --settings 2r-H6 --milp-problems 0

1. Dumps supervisor problems with ``saropt solve SCENARIO --solver local
   --dump-problems DIR`` (the local controllers' paths leave many conflicts): the
   default scenario (seeds 1-3) at horizons 6, 8 and 10 (``supervisor.horizon``), the paper's
   cases in ``studies/cases/`` (cooperative controller, horizon 6), the scenario
   ``benchmarks/scenarios/three_robots.yaml`` at horizons 6 and 8, and
   ``ten_robots_100x100.yaml``.
   Dumps are kept in ``benchmarks/out/certified/`` and reused.
2. For each setting of the Targets table -- 2 robots H = 6, 8 and 10 (gap 1e-6), 3 robots
   H = 6 and 8 (1 %), 10 robots on 100 x 100 H = 6 (1 %) -- solves
   every problem (or an evenly spaced sample, ``--max-problems``) with ``paths`` at
   that gap tolerance and reads the time to the certified gap from its trace; and
   a few problems (``--milp-problems``) with ``milp`` (the pure MILP: presearch off)
   and ``scip`` at increasing time limits (``--milp-limits``), with ``mip_rel_gap``
   the setting's gap; where they prove the optimum, the optima must agree with
   ``paths`` to 1e-6.
3. Cross-check on every problem solved: ``paths``' bound is not below the best J
   any backend found (the warm start, ``search`` at 0.5 s, ``milp``, ``scip``).
4. Prints the table of time to certified gap per setting and backend, writes
   ``results.csv`` and one gap-versus-work PNG per backend (``paths``: its own
   counted work units; ``milp``/``scip``: seconds, the only budget they report).

BLAS is limited to one thread (as the backend does itself); every figure comes
from this one run.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import csv  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from saropt.formulations.evaluator import evaluate  # noqa: E402
from saropt.formulations.problem import SupervisorProblem  # noqa: E402
from saropt.world.scenario import DEFAULT_SCENARIO_PATH  # noqa: E402
import saropt  # noqa: E402
from saropt.registry import make_solver  # noqa: E402

HERE = Path(__file__).parent
OUT = HERE / "out" / "certified"
CASES = HERE.parent / "studies" / "cases"
SAROPT = [sys.executable, "-m", "saropt.cli"]

DEFAULT_SEEDS = (1, 2, 3)
SETTINGS = {  # name: (dump folders, gap, target median s, target max s or None, label)
    "2r-H6": (["default_H6", "cases_H6"], 1e-6, 0.25, 1.0, "2 robots, horizon 6"),
    "2r-H8": (["default_H8"], 1e-6, 0.2, None, "2 robots, horizon 8"),
    "2r-H10": (["default_H10"], 1e-6, 0.25, None, "2 robots, horizon 10"),
    "3r-H6": (["three_H6"], 1e-2, 1.0, None, "3 robots, horizon 6"),
    "3r-H8": (["three_H8"], 1e-2, 0.2, None, "3 robots, horizon 8"),
    "10r-H6": (["ten_H6"], 1e-2, 5.0, None, "10 robots, 100 x 100, horizon 6"),
}


def _cli_dump(scenario: Path, folder: Path, run_dir: Path) -> None:
    """``saropt solve scenario --solver local --dump-problems folder --out run_dir``."""
    folder.mkdir(parents=True, exist_ok=True)
    subprocess.run(SAROPT + ["solve", str(scenario), "--solver", "local", "--quiet",
                             "--no-plots", "--dump-problems", str(folder),
                             "--out", str(run_dir), "--force"], check=True)


def _with_horizon(src: dict, h: int, name: str, seed: int | None = None) -> Path:
    """``src`` with horizon ``h`` and the cooperative controller (and ``seed`` if given),
    written as ``OUT/scenarios/NAME.yaml``."""
    data = dict(src)
    data["supervisor"] = dict(data.get("supervisor", {}), horizon=h)
    data["controller"] = "cooperative"
    if seed is not None:
        data["seed"] = seed
    path = OUT / "scenarios" / f"{name}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def dump_all(settings: list[str]) -> None:
    """The problem dumps of the settings named (reused when present)."""
    default = yaml.safe_load(DEFAULT_SCENARIO_PATH.read_text())
    # seeds 1-3 of the default scenario (seed 0 happens to have no search conflict)
    jobs = {"default_H6": lambda: [_with_horizon(default, 6, f"default_H6_seed{s}", s) for s in DEFAULT_SEEDS],
            "default_H8": lambda: [_with_horizon(default, 8, f"default_H8_seed{s}", s) for s in DEFAULT_SEEDS],
            "default_H10": lambda: [_with_horizon(default, 10, f"default_H10_seed{s}", s)
                                    for s in DEFAULT_SEEDS],
            "three_H6": lambda: [HERE / "scenarios" / "three_robots.yaml"],
            "three_H8": lambda: [_with_horizon(_three(), 8, "three_H8")],
            "ten_H6": lambda: [HERE / "scenarios" / "ten_robots_100x100.yaml"],
            "cases_H6": _case_scenarios}
    wanted = {d for s in settings for d in SETTINGS[s][0]}
    for name, make in jobs.items():
        if name not in wanted:
            continue
        folder = OUT / name
        if folder.is_dir() and any(folder.rglob("problem_*.npz")):
            continue
        for k, scn in enumerate(make()):
            _cli_dump(scn, folder / f"part{k}", OUT / "runs" / f"{name}_part{k}")


def _three() -> dict:
    """The three-robot scenario's data."""
    return yaml.safe_load((HERE / "scenarios" / "three_robots.yaml").read_text())


def _case_scenarios() -> list[Path]:
    """The paper's cases as scenario files (their base, cooperative, horizon 6)."""
    from saropt.studies.spec import load_study

    out = []
    for path in sorted(CASES.glob("case*.yaml")):
        study = load_study(path)
        for name, scn, _ in study.scenarios:
            data = scn.model_dump(by_alias=True, mode="json")
            data["steps"] = int(study.steps or scn.steps)
            out.append(_with_horizon(data, 6, f"{path.stem}_{name}"))
    return out


def problems(setting: str, limit: int | None) -> list[Path]:
    files = sorted(p for d in SETTINGS[setting][0] for p in (OUT / d).rglob("problem_*.npz"))
    if limit and len(files) > limit:
        files = [files[int(k)] for k in np.linspace(0, len(files) - 1, limit).round()]
    return files


def time_to_gap(trace: list[dict], gap: float) -> float | None:
    """First trace time at which ``(bound - value) / |bound| <= gap``."""
    for t in trace:
        if (t["bound"] - t["value"]) / max(abs(t["bound"]), 1e-9) <= gap:
            return float(t["time_s"])
    return None


def run_paths(f: Path, gap: float, cap: float | None) -> dict:
    p = SupervisorProblem.load(f)
    warm = SupervisorProblem.load_warm_start(f)
    t0 = time.perf_counter()
    opts = {"gap_tol": gap}
    if cap:
        opts["time_limit_s"] = cap
    out = saropt.solve(p, "paths", warm, **opts)
    wall = time.perf_counter() - t0
    proved = out.status is saropt.SolveStatus.OPTIMAL
    trace = out.info.get("trace", [])
    return {"problem": str(f.relative_to(OUT)), "solver": "paths", "limit_s": cap,
            "objective": out.objective, "bound": out.bound, "gap": out.gap,
            "proved": proved, "status": out.status.value, "time_s": wall,
            "time_to_gap_s": time_to_gap(trace, gap) if proved else None,
            "work": out.work, "robots": p.n_robots,
            "trace": [(t["work"], t["time_s"], (t["bound"] - t["value"]) / max(abs(t["bound"]), 1e-9))
                      for t in trace],
            "warm": evaluate(p, warm).objective if warm is not None else None}


def run_backend(name: str, f: Path, gap: float, limit: float, exact: bool = False) -> dict:
    p = SupervisorProblem.load(f)
    warm = SupervisorProblem.load_warm_start(f)
    # the wall clock is the budget here: the work budgets are lifted
    opts = {"gap_tol": gap, "time_limit_s": limit}
    if name in ("milp", "scip"):
        opts["node_limit"] = 10**9
    if exact:  # the settings under which tests/test_milp.py proves optima
        opts.update(refine_rounds=30, refine_tol=1e-7)
    res = make_solver(name, opts).solve(p, warm)
    gap_now = res.gap
    return {"problem": str(f.relative_to(OUT)), "solver": name, "limit_s": limit,
            "objective": res.objective, "bound": res.bound, "gap": gap_now,
            "proved": gap_now is not None and gap_now <= gap, "time_s": res.wall_time_s,
            "time_to_gap_s": res.wall_time_s if gap_now is not None and gap_now <= gap else None,
            "work": res.iterations, "robots": p.n_robots, "status": res.status.value}


def _fmt(v, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def plot(rows: list[dict], path_png: Path) -> None:
    from saropt.plots import new_figure

    colours = {s: f"C{k}" for k, s in enumerate(SETTINGS)}
    for backend in sorted({r["solver"] for r in rows} & {"paths", "milp", "scip"}):
        fig = new_figure((7, 4.5))
        ax = fig.subplots()
        mine = [r for r in rows if r["solver"] == backend]
        for setting in SETTINGS:
            sel = [r for r in mine if r["setting"] == setting]
            if not sel:
                continue
            if backend == "paths":
                for k, r in enumerate(sel):
                    w = [max(t[0], 1) for t in r["trace"]]
                    g = [max(t[2], 1e-9) for t in r["trace"]]
                    ax.step(w, g, where="post", color=colours[setting], alpha=0.5,
                            label=SETTINGS[setting][4] if k == 0 else None)
            else:
                by_problem: dict[str, list] = {}
                for r in sel:
                    if r["gap"] is not None:
                        by_problem.setdefault(r["problem"], []).append(
                            (r["limit_s"], max(r["gap"], 1e-9)))
                for k, pts in enumerate(by_problem.values()):
                    pts.sort()
                    ax.plot([a for a, _ in pts], [b for _, b in pts], "o-",
                            color=colours[setting], alpha=0.6,
                            label=SETTINGS[setting][4] if k == 0 else None)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.axhline(1e-2, color="grey", lw=0.8, ls="--")
        ax.axhline(1e-6, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("work units (prefixes + pairs + master nodes)" if backend == "paths"
                      else "time limit (s): the budget HiGHS/SCIP report")
        ax.set_ylabel("certified gap (bound - J) / |bound|")
        ax.set_title(f"{backend}: certified gap versus work")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path_png.with_name(f"gap_vs_work_{backend}.png"), dpi=120)


def _solve_setting(s: str, args, limits: list[float], sample: dict, rows: list[dict]) -> None:
    """Every problem of setting ``s`` with paths (and search), then milp/scip where asked."""
    _, gap, _, _, label = SETTINGS[s]
    files = problems(s, int(sample.get(s, 0)) or None)
    print(f"\n{label}: {len(files)} problems, gap {gap:g}", flush=True)
    for f in files:
        r = run_paths(f, gap, args.paths_cap)
        r["setting"] = s
        rows.append(r)
        print(f"  paths  {r['problem']:48s} J={r['objective']:.6f} bound={r['bound']:.6f} "
              f"gap={r['gap']:.1e} t={r['time_s']:.3f}s to-gap={_fmt(r['time_to_gap_s'], '.3f')}",
              flush=True)
        x = run_backend("search", f, gap, 0.5)
        x["setting"] = s
        rows.append(x)
    if s == "2r-H6" and args.prove_problems:  # long budgets: proven optima to compare
        for f in files[:args.prove_problems]:
            for name in ("milp", "scip"):
                r = run_backend(name, f, 1e-7, args.prove_limit, exact=True)
                r["setting"] = s
                r["proof_run"] = True
                rows.append(r)
                print(f"  {name:6s} {r['problem']:48s} limit {args.prove_limit:5.1f}s "
                      f"J={r['objective']:.6f} bound={_fmt(r['bound'], '.6f')} "
                      f"status={r['status']} t={r['time_s']:.2f}s", flush=True)
    if s in args.milp_settings.split(",") and args.milp_problems:
        picks = [files[int(k)] for k in np.linspace(0, len(files) - 1,
                                                    min(args.milp_problems, len(files))).round()]
        for f in picks:
            for name in ("milp", "scip"):
                for lim in limits:
                    r = run_backend(name, f, gap, lim)
                    r["setting"] = s
                    rows.append(r)
                    print(f"  {name:6s} {r['problem']:48s} limit {lim:5.1f}s J={r['objective']:.6f} "
                          f"bound={_fmt(r['bound'], '.6f')} gap={_fmt(r['gap'], '.1e')} "
                          f"t={r['time_s']:.2f}s", flush=True)
                    if r["proved"]:
                        break


def _cross_check(rows: list[dict]) -> tuple[list, list, list, int]:
    """``(bad bounds, disagreeing optima, proofs compared, problems seen)``."""
    problems_seen = sorted({(r["setting"], r["problem"]) for r in rows})
    bad, disagree, proofs = [], [], []
    for s, prob in problems_seen:
        rs = [r for r in rows if r["problem"] == prob and r["setting"] == s]
        mine = next(r for r in rs if r["solver"] == "paths")
        best_j = max([r["objective"] for r in rs if r["objective"] is not None]
                     + ([mine["warm"]] if mine["warm"] is not None else []))
        if mine["bound"] < best_j - 1e-7 * max(1.0, abs(best_j)):
            bad.append((prob, mine["bound"], best_j))
        for r in rs:
            if r["solver"] in ("milp", "scip") and r.get("status") == "optimal" \
                    and SETTINGS[s][1] <= 1e-6 and mine["proved"]:
                proofs.append((prob, r["solver"], r["objective"], mine["objective"]))
                if abs(r["objective"] - mine["objective"]) > 1e-6:
                    disagree.append((prob, r["solver"], r["objective"], mine["objective"]))
    return bad, disagree, proofs, len(problems_seen)


def _summary_row(s: str, backend: str, rows: list[dict]) -> dict | None:
    """The table row of one setting and backend (None if it has no runs)."""
    _, gap, t_med, t_max, label = SETTINGS[s]
    rs = [r for r in rows if r["setting"] == s and r["solver"] == backend
          and not r.get("proof_run")]
    if not rs:
        return None
    per: dict[str, dict] = {}
    for r in rs:  # milp/scip: the first limit that certified, else the last
        cur = per.get(r["problem"])
        if cur is None or (not cur["proved"] and (r["proved"] or r["limit_s"] > cur["limit_s"])):
            per[r["problem"]] = r
    rs = list(per.values())
    times = [r["time_to_gap_s"] for r in rs if r["time_to_gap_s"] is not None]
    n_ok = len(times)
    all_times = [r["time_to_gap_s"] if r["time_to_gap_s"] is not None else np.inf for r in rs]
    med = float(np.median(all_times))
    mx = float(np.max(all_times))
    gaps = [r["gap"] for r in rs if r["gap"] is not None]
    target = f"<= {t_med:g}" + (f", max {t_max:g}" if t_max else "")
    met = "" if backend != "paths" else (" MET" if n_ok == len(rs) and med <= t_med and
                                         (t_max is None or mx <= t_max) else
                                         (" median met" if med <= t_med else " missed"))
    print(f"{label:34s} {backend:7s} {len(rs):5d} {n_ok:4d}/{len(rs):<4d} "
          f"{_fmt(med if np.isfinite(med) else None, '8.3f'):>8s} "
          f"{_fmt(mx if np.isfinite(mx) else None, '8.3f'):>8s} "
          f"{_fmt(float(np.median(gaps)) if gaps else None, '9.1e'):>9s} {target:>16s}{met}")
    return {"setting": s, "backend": backend, "problems": len(rs), "certified": n_ok,
            "median_s": med, "max_s": mx, "median_gap": float(np.median(gaps)) if gaps else None}


def _parse_sample(text: str, settings: list[str], ap: argparse.ArgumentParser) -> dict:
    """``--sample``: ``SETTING=N,...`` or one ``N`` for every setting."""
    if text.strip().isdigit():
        return {s: int(text) for s in settings}
    try:
        return {k: int(v) for k, v in (kv.split("=") for kv in text.split(",") if kv)}
    except ValueError:
        ap.error(f"--sample: expected SETTING=N,... or N, got {text!r}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settings", default=",".join(SETTINGS))
    ap.add_argument("--sample", default="3r-H6=24,10r-H6=8",
                    help="problems per setting for paths (evenly spaced sample): "
                         "SETTING=N,... (settings not named: every problem) or one N for "
                         "every setting")
    ap.add_argument("--milp-problems", type=int, default=2, help="problems per setting for milp/scip")
    ap.add_argument("--milp-limits", default="1,10", help="time limits (s) for milp/scip")
    ap.add_argument("--milp-settings", default="2r-H6,2r-H8,3r-H6")
    ap.add_argument("--paths-cap", type=float, default=20.0,
                    help="wall-clock cap (s) of one paths run (its option time_limit_s)")
    ap.add_argument("--prove-problems", type=int, default=2,
                    help="2-robot H=6 problems that milp and scip solve to optimality")
    ap.add_argument("--prove-limit", type=float, default=60.0, help="their time limit (s)")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    settings = [s for s in args.settings.split(",") if s]
    unknown = [s for s in settings if s not in SETTINGS]
    if unknown:
        ap.error(f"unknown setting(s) {', '.join(unknown)}; known: {', '.join(SETTINGS)}")
    dump_all(settings)
    limits = [float(x) for x in args.milp_limits.split(",") if x]
    rows: list[dict] = []
    sample = _parse_sample(args.sample, settings, ap)
    for s in settings:
        _solve_setting(s, args, limits, sample, rows)
    bad, disagree, proofs, n_seen = _cross_check(rows)
    print("\ntime to certified gap (s), per setting and backend")
    print(f"{'setting':34s} {'backend':7s} {'probs':>5s} {'certified':>9s} {'median':>8s} "
          f"{'max':>8s} {'med. gap':>9s} {'target':>16s}")
    summary = [row for s in settings for backend in ("paths", "milp", "scip")
               if (row := _summary_row(s, backend, rows)) is not None]
    print(f"\ncross-check, {n_seen} problems: paths' bound below the best J any "
          f"backend found on {len(bad)}; proven optima disagreeing with paths by > 1e-6: "
          f"{len(disagree)}")
    for b in bad + disagree:
        print("   ", b)
    for prob, name, j_other, j_paths in proofs:
        print(f"    {name} proved {j_other:.9f} on {prob}; paths {j_paths:.9f} "
              f"(difference {abs(j_other - j_paths):.1e})")
    cols = ("setting", "problem", "solver", "limit_s", "objective", "bound", "gap", "proved",
            "status", "time_s", "time_to_gap_s", "work", "robots")
    with open(OUT / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    (OUT / "summary.json").write_text(json.dumps(summary, indent=1))
    plot(rows, OUT / "gap_vs_work.png")
    print(f"wrote {OUT / 'results.csv'}, {OUT / 'summary.json'} and gap_vs_work_*.png")
    if bad or disagree:
        sys.exit(1)

if __name__ == "__main__":
    main()
