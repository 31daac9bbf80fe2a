"""Offline solver comparison on dumped supervisor problems (``saropt compare``)."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.formulations.problem import SupervisorProblem
from saropt.output import atomic_write_bytes
from saropt.solvers.base import SolverUnavailable
from saropt.registry import SOLVERS, RegistryError, make_solver

__all__ = ["COMPARE_COLUMNS", "compare_problems", "problem_files", "summarise"]

COMPARE_COLUMNS = ("problem", "solver", "time_limit_s", "status", "objective", "bound",
                   "best_bound", "best_objective", "gap_to_best_bound", "fraction_of_best_bound",
                   "time_s", "iterations")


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


def compare_problems(files: Iterable[Path], solvers: list[str], time_limits: list[float],
                     progress=None) -> list[dict]:
    """Solve every problem with every backend at every time limit; one row per solve."""
    instances = {}
    for name in solvers:
        try:
            instances[name] = make_solver(name, key="--solvers")
        except InputError as exc:
            raise InputError(str(exc)) from None
    rows: list[dict] = []
    for f in files:
        try:
            problem = SupervisorProblem.load(f)
            warm = SupervisorProblem.load_warm_start(f)
        except (OSError, KeyError, ValueError) as exc:
            raise InputError(f"{f}: not a saved supervisor problem ({exc})") from None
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
    """Per (solver, time limit): median time, mean and worst gap to the best bound, statuses."""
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
        })
    return out


def write_csv(path: Path, rows: list[dict], columns) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in columns})
    atomic_write_bytes(path, buf.getvalue().encode())
