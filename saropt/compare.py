"""Offline solver comparison on dumped supervisor problems (``saropt compare``).

Every input is checked before the first solve: the backends exist and are
installed, every problem file is a readable saved problem (and matches the
manifest of its folder, where there is one).
"""

from __future__ import annotations

import csv
import io
import zipfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.formulations.problem import SupervisorProblem
from saropt.output import atomic_write_bytes
from saropt.registry import make_solver

__all__ = ["COMPARE_COLUMNS", "STATUS_CLASSES", "SUMMARY_COLUMNS", "check_problem_files",
           "check_solvers", "compare_problems", "problem_files", "status_class", "summarise"]

COMPARE_COLUMNS = ("problem", "solver", "time_limit_s", "status", "objective", "bound",
                   "best_bound", "best_objective", "gap_to_best_bound", "fraction_of_best_bound",
                   "time_s", "iterations")
SUMMARY_COLUMNS = ("solver", "time_limit_s", "problems", "solved", "median_time_s",
                   "mean_gap_to_best_bound", "max_gap_to_best_bound", "mean_fraction_of_best_J",
                   "optimal", "feasible", "budget_reached", "failed", "share_with_bound",
                   "gap_problems", "fraction_problems", "max_overrun_s", "overruns")
"""Columns of compare_summary.csv; the first eight are those of earlier versions."""

STATUS_CLASSES = ("optimal", "feasible", "budget_reached", "failed")
"""How a solve ended, for the summary: proven optimal; a solution without proof; stopped by the
time limit with a solution; no solution (infeasible, failed, or the backend raised)."""

_LOAD_ERRORS = (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile, TypeError)


def status_class(status: str) -> str:
    """The summary class (one of :data:`STATUS_CLASSES`) of a compare row's status."""
    return {"optimal": "optimal", "feasible": "feasible",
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


def check_solvers(solvers: list[str]) -> dict:
    """An instance of every backend named; InputError naming ``--solvers`` if one is unknown or
    not installed."""
    return {name: make_solver(name, key="--solvers") for name in solvers}


def _load(f: Path):
    try:
        return SupervisorProblem.load(f), SupervisorProblem.load_warm_start(f)
    except _LOAD_ERRORS as exc:
        raise InputError(f"{f}: not a saved supervisor problem (truncated or corrupt: "
                         f"{exc.__class__.__name__})") from None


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


def compare_problems(files: Iterable[Path], solvers: list[str], time_limits: list[float],
                     progress=None) -> list[dict]:
    """Solve every problem with every backend at every time limit; one row per solve."""
    instances = check_solvers(solvers)
    rows: list[dict] = []
    for f in files:
        problem, warm = _load(f)
        mine = []
        for limit in time_limits:
            for name, solver in instances.items():
                try:
                    res = solver.solve(problem, warm_start=warm, time_limit_s=limit)
                    status, obj, bound = res.status.value, res.objective, res.bound
                    t, it = res.wall_time_s, res.iterations
                except Exception as exc:  # noqa: BLE001 - a crashing backend is a result here
                    status, obj, bound, t, it = f"error: {exc.__class__.__name__}", None, None, None, 0
                mine.append({"problem": str(f), "solver": name, "time_limit_s": limit,
                             "status": status, "objective": _num(obj), "bound": _num(bound),
                             "time_s": _num(t), "iterations": it})
                if progress is not None:
                    progress()
        bounds = [r["bound"] for r in mine if r["bound"] is not None]
        objs = [r["objective"] for r in mine if r["objective"] is not None]
        best_bound = min(bounds) if bounds else None
        best_obj = max(objs) if objs else None
        for r in mine:
            r["best_bound"] = best_bound
            r["best_objective"] = best_obj
            if best_bound is not None and r["objective"] is not None:
                r["gap_to_best_bound"] = max(0.0, (best_bound - r["objective"]) / max(abs(best_bound), 1e-9))
                r["fraction_of_best_bound"] = r["objective"] / best_bound if best_bound else None
            else:
                r["gap_to_best_bound"] = None
                r["fraction_of_best_bound"] = None
        rows.extend(mine)
    return rows


def summarise(rows: list[dict]) -> list[dict]:
    """Per (solver, time limit): median time, mean and worst gap to the best bound, statuses.

    ``solved`` counts the solves with a solution; ``optimal``, ``feasible``,
    ``budget_reached`` and ``failed`` split them by how they ended
    (:func:`status_class`); ``share_with_bound`` is the share of problems for which
    some backend gave a bound; ``gap_problems`` and ``fraction_problems`` are the
    numbers of problems the two means are taken over; ``max_overrun_s`` is the
    largest time over the limit (0 if none) and ``overruns`` how many solves took
    longer than the limit.
    """
    out = []
    keys = sorted({(r["solver"], r["time_limit_s"]) for r in rows}, key=lambda k: (k[1], k[0]))
    for solver, limit in keys:
        rs = [r for r in rows if r["solver"] == solver and r["time_limit_s"] == limit]
        times = [r["time_s"] for r in rs if r["time_s"] is not None]
        gaps = [r["gap_to_best_bound"] for r in rs if r["gap_to_best_bound"] is not None]
        rel = [r["objective"] / r["best_objective"] for r in rs
               if r["objective"] is not None and r["best_objective"]]
        out.append({
            "solver": solver, "time_limit_s": limit, "problems": len(rs),
            "solved": sum(r["objective"] is not None for r in rs),
            "median_time_s": float(np.median(times)) if times else None,
            "mean_gap_to_best_bound": float(np.mean(gaps)) if gaps else None,
            "max_gap_to_best_bound": float(np.max(gaps)) if gaps else None,
            "mean_fraction_of_best_J": float(np.mean(rel)) if rel else None,
            **{c: sum(status_class(r["status"]) == c for r in rs) for c in STATUS_CLASSES},
            "share_with_bound": (sum(r["best_bound"] is not None for r in rs) / len(rs)) if rs else None,
            "gap_problems": len(gaps), "fraction_problems": len(rel),
            "max_overrun_s": max([max(0.0, t - limit) for t in times], default=None),
            "overruns": sum(t > limit for t in times),
        })
    return out


def write_csv(path: Path, rows: list[dict], columns) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in columns})
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buf.getvalue().encode())
