"""Offline solver comparison on dumped supervisor problems (``saropt compare``)."""

from __future__ import annotations

import csv
import io
import os
import time
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.output import atomic_write_bytes
from saropt.registry import make_solver

__all__ = ["COMPARE_COLUMNS", "STATUS_CLASSES", "SUMMARY_COLUMNS", "add_best", "check_compare_output", "check_problem_files",
           "check_solvers", "compare_problems", "problem_files", "status_class", "summarise",
           "write_csv"]

COMPARE_COLUMNS = ("problem", "solver", "budget", "time_limit_s", "status", "objective", "bound",
                   "gap", "best_bound", "best_objective", "gap_to_best_bound", "fraction_of_best_bound",
                   "time_s", "cpu_time_s", "iterations", "work", "work_unit")

SUMMARY_COLUMNS = ("solver", "budget", "time_limit_s", "problems", "solved", "median_time_s",
                   "max_time_s", "median_cpu_time_s", "median_work", "mean_gap_to_best_bound",
                   "max_gap_to_best_bound", "mean_fraction_of_best_J", "optimal", "feasible",
                   "budget_reached", "failed", "share_with_bound", "share_proved", "median_own_gap",
                   "max_own_gap", "gap_problems", "fraction_problems", "own_gap_problems",
                   "max_overrun_s", "overruns", "statuses")
"""Columns of compare_summary.csv: per (solver, budget, limit) the times, work, gaps to the
best bound any backend proved (``gap_problems`` problems), J over the best J found
(``fraction_problems``), how the solves ended, the share with a bound of their own and
the share proved optimal, the backend's own proven gap (``own_gap_problems``), and
the overrun of an opt-in wall clock."""

STATUS_CLASSES = ("optimal", "feasible", "budget_reached", "failed")
"""How a solve ended, for the summary: proven optimal; a solution without proof; stopped by its
work budget or wall clock with a solution; no solution (a declared failure)."""



def status_class(status: str) -> str:
    """The summary class (one of :data:`STATUS_CLASSES`) of a compare row's status."""
    return {"optimal": "optimal", "feasible": "feasible", "budget": "budget_reached",
            "time_limit": "budget_reached"}.get(status, "failed")


def problem_files(*directories: str | Path) -> list[Path]:
    """The saved problems (``problem_*.npz``, searched recursively, so a study folder works)."""
    files: list[Path] = []
    for directory in directories:
        d = Path(directory)
        if not d.is_dir():
            raise InputError(f"{d}: no such directory")
        found = sorted(d.rglob("problem_*.npz"))
        if not found:
            raise InputError(f"{d}: no supervisor problems (problem_*.npz) in it; write some "
                             "with `saropt solve --dump-problems DIR`")
        files.extend(found)
    return files


def _num(x) -> float | None:
    return None if x is None or not np.isfinite(x) else float(x)


def _settings(budgets: Sequence[str], time_limits: Sequence[float | None]
              ) -> list[tuple[str, float | None]]:
    return [(b, t) for b in budgets for t in time_limits]


def check_solvers(solvers: Sequence[str], budgets: Sequence[str] = ("default",),
                  time_limits: Sequence[float | None] = (None,)) -> dict:
    """An instance of every backend at every setting; InputError naming ``--solvers`` if a name
    is unknown or not installed."""
    instances = {}
    for name in solvers:
        for budget, limit in _settings(budgets, time_limits):
            opts = {} if limit is None else {"time_limit_s": float(limit)}
            instances[name, budget, limit] = make_solver(name, opts, key="--solvers", budget=budget)
    return instances


def _load(f: Path):
    """The problem and warm start saved in ``f``, checked as an input (:mod:`saropt.problem_files`)."""
    from saropt.problem_files import load_problem_file

    return load_problem_file(f)


def check_problem_files(files: Iterable[Path]) -> None:
    """InputError naming the first file that is not a readable saved problem, or whose folder's
    manifest says it is damaged (checked before any solve)."""
    from saropt.output import MANIFEST_FILE, manifest_problems

    checked: set[Path] = set()
    for f in files:
        folder = f.parent
        if folder not in checked and (folder / MANIFEST_FILE).is_file():
            checked.add(folder)
            bad = manifest_problems(folder)
            if bad:
                raise InputError(f"{folder}: damaged problem folder: {bad[0]}")
        _load(f)


def compare_problems(files: Iterable[Path], solvers: list[str],
                     budgets: Sequence[str] = ("default",),
                     time_limits: Sequence[float | None] = (None,),
                     progress=None) -> list[dict]:
    """Solve every problem with every backend at every budget and wall-clock limit.

    ``budgets`` are preset names ("small", "default", "large"); ``time_limits`` are
    seconds, or None for no wall clock (the default, which repeats exactly).  One row
    per solve, with the budget, status, J, bound, wall and CPU time (the process's, which
    another process's load does not inflate) and the work done.  A backend's
    declared failure is a row with status "failed"; any other exception propagates.
    """
    instances = check_solvers(solvers, budgets, time_limits)
    rows: list[dict] = []
    for f in files:
        problem, warm = _load(f)
        mine = []
        for (name, budget, limit), solver in instances.items():
            cpu = time.process_time()
            res = solver.solve(problem, warm_start=warm)
            cpu = time.process_time() - cpu
            ok = res.status.has_solution
            mine.append({"problem": str(f), "solver": name, "budget": budget, "time_limit_s": limit,
                         "status": res.status.value,
                         "objective": _num(res.objective) if ok else None,
                         "bound": _num(res.bound), "gap": _num(res.gap) if ok else None,
                         "time_s": _num(res.wall_time_s),
                         "cpu_time_s": cpu,
                         "iterations": res.iterations, "work": res.work,
                         "work_unit": res.work_unit})
            if progress is not None:
                progress()
        add_best(mine)
        rows.extend(mine)
    return rows


def add_best(rows: list[dict]) -> None:
    """Fill in, for the rows of one problem, the best bound and J over all its solves and each
    solve's gap to them (replacing values there)."""
    bounds = [r["bound"] for r in rows if r["bound"] is not None]
    objs = [r["objective"] for r in rows if r["objective"] is not None]
    best_bound = min(bounds) if bounds else None
    best_obj = max(objs) if objs else None
    for r in rows:
        r["best_bound"] = best_bound
        r["best_objective"] = best_obj
        if best_bound is not None and r["objective"] is not None:
            r["gap_to_best_bound"] = max(0.0, (best_bound - r["objective"])
                                         / max(abs(best_bound), 1e-9))
            r["fraction_of_best_bound"] = r["objective"] / best_bound if best_bound else None
        else:
            r["gap_to_best_bound"] = None
            r["fraction_of_best_bound"] = None


def summarise(rows: list[dict]) -> list[dict]:
    """Per (solver, budget, time limit): times, median work, gaps to the best bound, statuses."""
    out = []
    order = {b: k for k, b in enumerate(("small", "default", "large"))}
    keys = sorted({(r["solver"], r["budget"], r["time_limit_s"]) for r in rows},
                  key=lambda k: (order.get(k[1], 99), k[1], -1.0 if k[2] is None else k[2], k[0]))
    for solver, budget, limit in keys:
        rs = [r for r in rows
              if (r["solver"], r["budget"], r["time_limit_s"]) == (solver, budget, limit)]
        times = [r["time_s"] for r in rs if r["time_s"] is not None]
        cpus = [r["cpu_time_s"] for r in rs if r.get("cpu_time_s") is not None]
        gaps = [r["gap_to_best_bound"] for r in rs if r["gap_to_best_bound"] is not None]
        rel = [r["objective"] / r["best_objective"] for r in rs
               if r["objective"] is not None and r["best_objective"]]
        own = [r["gap"] for r in rs if r.get("gap") is not None]
        statuses: dict[str, int] = {}
        for r in rs:
            statuses[r["status"]] = statuses.get(r["status"], 0) + 1
        out.append({
            "solver": solver, "budget": budget, "time_limit_s": limit, "problems": len(rs),
            "solved": sum(r["objective"] is not None for r in rs),
            "median_time_s": float(np.median(times)) if times else None,
            "max_time_s": float(np.max(times)) if times else None,
            "median_cpu_time_s": float(np.median(cpus)) if cpus else None,
            "median_work": float(np.median([r["work"] for r in rs])) if rs else None,
            "mean_gap_to_best_bound": float(np.mean(gaps)) if gaps else None,
            "max_gap_to_best_bound": float(np.max(gaps)) if gaps else None,
            "mean_fraction_of_best_J": float(np.mean(rel)) if rel else None,
            **{c: sum(status_class(r["status"]) == c for r in rs) for c in STATUS_CLASSES},
            "share_with_bound": sum(r["bound"] is not None for r in rs) / len(rs) if rs else None,
            "share_proved": sum(r["status"] == "optimal" for r in rs) / len(rs) if rs else None,
            "median_own_gap": float(np.median(own)) if own else None,
            "max_own_gap": float(np.max(own)) if own else None,
            "gap_problems": len(gaps), "fraction_problems": len(rel), "own_gap_problems": len(own),
            "max_overrun_s": (None if limit is None else
                              max([max(0.0, x - limit) for x in times], default=None)),
            "overruns": 0 if limit is None else sum(x > limit for x in times),
            "statuses": " ".join(f"{k}:{v}" for k, v in sorted(statuses.items())),
        })
    return out


def check_compare_output(out: Path, directories: Sequence[str | Path], files: Sequence[Path],
                         force: bool = False) -> Path:
    """``out`` (and its ``_summary`` sibling) checked as the tables to write, before any solve:
    InputError naming ``--out`` if one is an input file of the comparison, would be read as
    one (a problem file or a manifest inside an input folder, or not a ``.csv`` there), is
    not a regular file, or already exists (unless ``force``)."""
    from saropt.output import check_file_target

    out = Path(out)
    summary = out.with_name(out.stem + "_summary.csv")
    inputs = {Path(f).resolve() for f in files}
    folders = [Path(d).resolve() for d in directories]
    for target in (out, summary):
        resolved = target.resolve()
        if resolved in inputs:
            raise InputError(f"--out {target}: is an input of this comparison; choose another file")
        inside = next((d for d in folders if resolved.is_relative_to(d)), None)
        if inside is not None and (target.suffix.lower() != ".csv" or target.name == "manifest.json"
                                   or (target.name.startswith("problem_")
                                       and target.name.endswith(".npz"))):
            raise InputError(f"--out {target}: lies in the input folder {inside} and is not a "
                             ".csv table; choose a .csv file or another folder")
        check_file_target(target)
        if os.path.lexists(target) and not force:
            raise InputError(f"--out {target}: already exists; pass --force to replace it, or "
                             "choose another file")
    return out


def write_csv(path: Path, rows: list[dict], columns, replace: bool = True) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in columns})
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buf.getvalue().encode(), replace=replace)
