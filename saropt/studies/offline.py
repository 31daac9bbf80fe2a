"""The offline step of a study: every dumped supervisor problem solved by every offline backend.

Once every planned run is stored, :func:`run_offline` solves the problems the runs dumped
into ``<run>/<dump_dir>/`` (all, or ``max_per_run`` per run, evenly spaced) with every
backend of ``offline.solvers`` at every budget (and opt-in wall-clock limit), and stores
``compare.csv``, ``compare_summary.csv`` and ``offline.json`` (settings, problems with their
SHA-256, the fingerprint) in ``DIR/offline/`` all or nothing.  On ``--resume`` a result
with the same fingerprint is kept, one for other problems computed again, one with other
settings refused, a damaged one set aside.  Without a wall clock every column but the
times (:data:`TIME_COLUMNS`, :data:`SUMMARY_TIME_COLUMNS`) repeats exactly.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from saropt.errors import InputError
from saropt.output import StagedFolder, atomic_write_bytes, manifest_problems, sha256_file
from saropt.studies.execute import interruptible
from saropt.studies.spec import Offline, RunTask

__all__ = ["COMPARE_FILE", "INFO_FILE", "OFFLINE_DIR", "SUMMARY_FILE", "SUMMARY_TIME_COLUMNS",
           "TIME_COLUMNS", "OfflineOutcome", "check_offline", "check_stored_offline",
           "offline_problems", "offline_settings", "run_offline", "select_evenly", "solve_problem",
           "stored_offline"]

OFFLINE_DIR = "offline"
COMPARE_FILE = "compare.csv"
SUMMARY_FILE = "compare_summary.csv"
INFO_FILE = "offline.json"
_COST = {"small": 0, "default": 1, "large": 2}
TIME_COLUMNS = ("time_s", "cpu_time_s")
"""Columns of compare.csv that depend on the machine and its load."""
SUMMARY_TIME_COLUMNS = ("median_time_s", "max_time_s", "median_cpu_time_s", "max_overrun_s",
                        "overruns")
"""Columns of compare_summary.csv that depend on the machine and its load."""


@dataclass
class OfflineOutcome:
    """What the offline step did: ``computed`` now, or ``kept`` a stored result, or neither
    (``reason`` says why: runs failed or are missing)."""

    problems: int = 0
    settings: int = 0
    computed: bool = False
    kept: bool = False
    reason: str = ""
    elapsed_s: float = 0.0


def offline_settings(offline: Offline) -> dict:
    """The settings an offline result depends on (besides its problems), as stored."""
    return {"solvers": list(offline.solvers), "budgets": list(offline.budgets),
            "time_limits_s": None if offline.time_limits_s is None else list(offline.time_limits_s),
            "max_per_run": offline.max_per_run}


def select_evenly(items: list, k: int | None) -> list:
    """``k`` of ``items`` evenly spaced over the list, first and last included (all if
    ``k`` is None or at least their number; the middle one for ``k = 1``)."""
    n = len(items)
    if k is None or k >= n:
        return list(items)
    if k == 1:
        return [items[(n - 1) // 2]]
    return [items[j * (n - 1) // (k - 1)] for j in range(k)]


def offline_problems(out: Path, tasks: list[RunTask], offline: Offline) -> list[str]:
    """The problems the offline step solves, relative to ``out``: per dumping run (in plan
    order) its ``problem_*.npz`` files in name (= step) order, ``max_per_run`` of them."""
    out = Path(out)
    chosen: list[str] = []
    for t in tasks:
        if not t.dump_dir:
            continue
        folder = out / t.name / t.dump_dir
        files = sorted(p.name for p in folder.glob("problem_*.npz")) if folder.is_dir() else []
        chosen += [f"{t.name}/{t.dump_dir}/{f}" for f in select_evenly(files, offline.max_per_run)]
    return chosen


def _fingerprint(settings: dict, problems: list[dict]) -> str:
    text = json.dumps({"settings": settings, "problems": problems}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def check_offline(offline: Offline, source: str) -> None:
    """InputError (naming ``offline.solvers``) if an offline backend cannot run here, before any run."""
    from saropt.registry import make_solver

    for name in offline.solvers:
        for budget in offline.budgets:
            for limit in offline.limits():
                opts = {} if limit is None else {"time_limit_s": float(limit)}
                try:
                    make_solver(name, opts, key="offline.solvers", budget=budget)
                except InputError as exc:
                    raise InputError(f"{source}: {exc}") from None


def stored_offline(out: Path) -> tuple[dict | None, str]:
    """(offline.json, "") of a complete stored offline result; (None, why) if it is damaged;
    (None, "") if there is none."""
    folder = Path(out) / OFFLINE_DIR
    if not folder.exists():
        return None, ""
    bad = manifest_problems(folder)
    if bad:
        return None, bad[0]
    try:
        with open(folder / INFO_FILE, encoding="utf-8") as fh:
            info = json.load(fh)
        info["fingerprint"], info["settings"], info["problems"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return None, f"{INFO_FILE} is unreadable ({exc.__class__.__name__})"
    return info, ""


def check_stored_offline(out: Path, offline: Offline | None) -> None:
    """InputError if ``out`` holds an offline result computed with other offline settings."""
    info, _ = stored_offline(out)
    if info is None or offline is None:
        return
    if info["settings"] != offline_settings(offline):
        raise InputError(
            f"--resume: {Path(out) / OFFLINE_DIR} was computed with other offline settings "
            f"({json.dumps(info['settings'], sort_keys=True)}) than the study asks now "
            f"({json.dumps(offline_settings(offline), sort_keys=True)}); use the same study, "
            "or another --out")


def solve_problem(path: str, solver: str, budget: str, limit: float | None) -> dict:
    """The compare row of one problem file solved by one backend at one setting (a worker's
    job; the best-J and best-bound columns are filled in later, over all its solves)."""
    from saropt.compare import compare_problems

    with interruptible():
        return compare_problems([Path(path)], [solver], [budget], [limit])[0]


def remove_stale_offline(out: Path) -> None:
    """Remove temporary offline folders left by an interrupted or killed study."""
    for p in Path(out).glob(f".{OFFLINE_DIR}.tmp-*"):
        shutil.rmtree(p, ignore_errors=True)


def run_offline(out: Path, offline: Offline, tasks: list[RunTask], *, jobs: int = 1,
                progress: bool = True, report=None) -> OfflineOutcome:
    """Solve the offline problems of the stored runs ``tasks`` and store the tables in
    ``out/offline/`` (see the module docstring); keeps a stored result with the same
    fingerprint.  Call with the study's lock held, after every dumping run is stored."""
    from saropt.compare import (COMPARE_COLUMNS, SUMMARY_COLUMNS, add_best, check_problem_files,
                                summarise, write_csv)
    from saropt.studies.execute import map_processes, progress_bar
    from saropt.studies.results import set_aside

    t0 = time.perf_counter()
    out = Path(out)
    remove_stale_offline(out)
    settings = offline_settings(offline)
    names = offline_problems(out, tasks, offline)
    problems = [{"file": n, "sha256": sha256_file(out / n)} for n in names]
    fingerprint = _fingerprint(settings, problems)
    n_settings = len(offline.solvers) * len(offline.budgets) * len(offline.limits())
    outcome = OfflineOutcome(problems=len(names), settings=n_settings)
    info, why = stored_offline(out)
    if info is not None and info["fingerprint"] == fingerprint:
        outcome.kept = True
        outcome.elapsed_s = time.perf_counter() - t0
        return outcome
    if why:
        moved = set_aside(out, OFFLINE_DIR)  # .damaged-offline-<time>
        if report is not None:
            report(f"the stored offline comparison is damaged ({why}); set aside as "
                   f"{moved.relative_to(out).as_posix()}, it is computed again")
    elif info is not None:
        check_stored_offline(out, offline)
        if report is not None:
            report(f"the stored offline comparison covers other problems ({len(info['problems'])} "
                   f"stored, {len(names)} now); it is computed again")
    check_problem_files([out / n for n in names])
    # one job per solve, the table's order: problem, backend, budget, limit (as compare_problems)
    jobs_list = [(k, s, b, t) for k in range(len(names)) for s in offline.solvers
                 for b in offline.budgets for t in offline.limits()]
    # the costly budgets first, so that the last jobs to finish are short ones
    order = sorted(range(len(jobs_list)), key=lambda j: (-_COST.get(jobs_list[j][2], 0), j))
    args = [(str(out / names[jobs_list[j][0]]), *jobs_list[j][1:]) for j in order]
    tick, close = progress_bar(len(args), progress, "solve", "offline")
    solved: dict[int, dict] = {}
    try:
        for i, row in map_processes(solve_problem, args, jobs):
            solved[order[i]] = row
            tick()
    finally:
        close()
    rows = []
    for k, name in enumerate(names):
        mine = [solved[j] for j, job in enumerate(jobs_list) if job[0] == k]
        for r in mine:
            r["problem"] = name
        add_best(mine)
        rows += mine
    with StagedFolder(out / OFFLINE_DIR, replace=True) as stage:  # the manifest last
        write_csv(stage.path / COMPARE_FILE, rows, COMPARE_COLUMNS)
        write_csv(stage.path / SUMMARY_FILE, summarise(rows), SUMMARY_COLUMNS)
        written = datetime.now(timezone.utc).isoformat(timespec="seconds")
        info = {"fingerprint": fingerprint, "settings": settings, "problems": problems,
                "rows": len(rows), "written": written, "elapsed_s": time.perf_counter() - t0}
        atomic_write_bytes(stage.path / INFO_FILE, (json.dumps(info, indent=2) + "\n").encode())
        stage.commit()
    outcome.computed = True
    outcome.elapsed_s = time.perf_counter() - t0
    return outcome
