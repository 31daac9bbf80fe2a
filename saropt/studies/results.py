"""The study output folder on disk: finished runs, stale temporary folders, results.csv.

A study output ``DIR`` holds ``study.json`` (the last plan), ``results.csv`` (a row per
finished run, rebuilt from the run folders), ``failures.json`` and per run
``<scenario>/<controller>[-<solver>]/seed<NNN>/`` (``.damaged-seed<NNN>-<time>/`` once set
aside).  Only runs that pass :func:`stored_run_problems` count as finished.
"""

from __future__ import annotations

import csv
import io
import json
import shutil
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from saropt.metrics import RISE_LEVELS
from saropt.output import atomic_write_bytes, run_folder_problems
from saropt.studies.execute import RUN_FILE, TMP_PREFIX

__all__ = ["DAMAGED_PREFIX", "RESULTS_FILE", "RESULT_COLUMNS", "TIMING_COLUMNS", "cell",
           "finished_runs", "multi_solver", "read_csv", "read_results", "read_row", "remove_stale", "run_folders", "set_aside",
           "stored_run_problems", "stored_runs", "study_status", "write_csv", "write_results"]

DAMAGED_PREFIX = ".damaged-"

RESULTS_FILE = "results.csv"
TIMING_COLUMNS = ("mean_decision_time_s", "mean_decision_cpu_s", "wall_time_s")
RESULT_COLUMNS = (
    "scenario", "controller", "solver", "seed", "steps", "run_dir",
    "final_certainty_percent", *(f"r{lvl}" for lvl in RISE_LEVELS),
    "victims_total", "victims_found", "victims_found_alive", "victims_found_dead",
    "victims_deceased", "victims_deceased_before_found",
    "conflict_steps",
    "supervisor_calls", "supervisor_failures", *TIMING_COLUMNS,
)
_RUN_GLOB = f"*/*/*/{RUN_FILE}"


def run_folders(out: Path) -> list[Path]:
    """The finished run folders under ``out`` (those with run.json, under a final name)."""
    root = Path(out).resolve()
    return sorted(p.parent for p in Path(out).glob(_RUN_GLOB)
                  if not any(part.startswith(".") for part in p.relative_to(out).parts)
                  and p.resolve().is_relative_to(root))  # a link out of the study is no run of it


_RUN_KEYS = ("name", "scenario", "controller", "solver", "seed", "steps", "fingerprint", "wall_time_s")


def stored_run_problems(out: Path, name: str, check_sums: bool = True) -> tuple[dict | None, str]:
    """(run.json content, "") for a complete, plausible stored run ``name``; (None, the reason)
    for a damaged one (see :func:`saropt.output.run_folder_problems`)."""
    folder = Path(out) / name
    problems = run_folder_problems(folder, check_sums)
    if problems:
        return None, problems[0]
    try:
        with open(folder / RUN_FILE, encoding="utf-8") as fh:
            info = json.load(fh)
        missing = [k for k in _RUN_KEYS if k not in info]
        if missing:
            return None, f"{RUN_FILE} lacks {', '.join(missing)}"
        with open(folder / "metrics.json", encoding="utf-8") as fh:
            steps = json.load(fh)["steps"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return None, f"{RUN_FILE} is unreadable ({exc.__class__.__name__})"
    if info["name"] != name:
        return None, f"{RUN_FILE} names another run ({info['name']!r})"
    if info["steps"] != steps:
        return None, f"{RUN_FILE} says {info['steps']} steps, metrics.json {steps}"
    return info, ""


def stored_runs(out: Path, check_sums: bool = True, planned: Iterable[str] = ()
                ) -> tuple[dict[str, dict], dict[str, str]]:
    """(run name -> run.json, run name -> why it is damaged) for every run folder under ``out``,
    a ``planned`` run's folder without a complete run among the damaged."""
    out = Path(out)
    good: dict[str, dict] = {}
    bad: dict[str, str] = {}
    for folder in run_folders(out):
        name = folder.relative_to(out).as_posix()
        info, why = stored_run_problems(out, name, check_sums)
        if info is None:
            bad[name] = why
        else:
            good[name] = info
    for name in planned:
        if name not in good and name not in bad and (out / name).is_dir():
            bad[name] = f"no {RUN_FILE} (the run was never completed)"
    return good, bad


def finished_runs(out: Path) -> dict[str, dict]:
    """run name -> the content of its run.json, for every complete, plausible run under ``out``."""
    return stored_runs(out)[0]


def set_aside(out: Path, name: str) -> Path:
    """Move the damaged run folder ``name`` to a hidden sibling ``.damaged-<leaf>-<time>``
    (kept for inspection, ignored as a run); returns the new path."""
    folder = Path(out) / name
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S%f")
    target = folder.parent / f"{DAMAGED_PREFIX}{folder.name}-{stamp}"
    folder.rename(target)
    return target


@dataclass
class StudyStatus:
    """Planned runs (study.json) beside what is stored: finished, damaged, failed, missing."""

    planned: list[str] = field(default_factory=list)
    finished: dict[str, dict] = field(default_factory=dict)
    damaged: dict[str, str] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)

    @property
    def missing(self) -> list[str]:
        """Planned runs that are not finished (failed and damaged ones included)."""
        return [n for n in self.planned if n not in self.finished]


def study_status(out: Path, check_sums: bool = True) -> StudyStatus:
    """The :class:`StudyStatus` of the study output ``out`` (plan from study.json, failures from
    failures.json, each read leniently: a damaged file counts as none)."""
    out = Path(out)
    st = StudyStatus()
    try:
        with open(out / "study.json", encoding="utf-8") as fh:
            st.planned = [str(r["name"]) for r in json.load(fh)["runs"]]
    except (OSError, ValueError, KeyError, TypeError):
        st.planned = []
    try:
        with open(out / "failures.json", encoding="utf-8") as fh:
            st.failed = {str(f["name"]): str(f.get("error", "")) for f in json.load(fh)}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        st.failed = {}
    st.finished, st.damaged = stored_runs(out, check_sums, st.planned)
    return st


def read_row(out: Path, name: str, info: dict | None = None) -> dict:
    """The results.csv row of the finished run ``name`` (from its run.json and metrics.json)."""
    folder = Path(out) / name
    if info is None:
        with open(folder / RUN_FILE, encoding="utf-8") as fh:
            info = json.load(fh)
    with open(folder / "metrics.json", encoding="utf-8") as fh:
        m = json.load(fh)
    row = {k: info[k] for k in ("scenario", "controller", "solver", "seed", "wall_time_s")}
    row |= {"steps": m["steps"], "run_dir": name, **{k: m[k] for k in _METRICS},
            **{k: m.get(k) for k in _LATER_METRICS}}
    return row | {f"r{lvl}": m["rise_times"].get(str(lvl)) for lvl in RISE_LEVELS}


_METRICS = ("final_certainty_percent", "victims_total", "victims_found", "victims_deceased",
            "conflict_steps", "supervisor_calls", "supervisor_failures", "mean_decision_time_s")
_LATER_METRICS = ("victims_found_alive", "victims_found_dead", "victims_deceased_before_found",
                  "mean_decision_cpu_s")
"""metrics.json keys of results.csv: always there, and added later (empty in older runs)."""


def cell(v: object) -> str:
    """A value as results.csv writes it: floats in full (``repr``), None as an empty cell."""
    if v is None:
        return ""
    return repr(v) if isinstance(v, float) else str(v)


def write_csv(path: Path, rows: list[dict], columns: tuple[str, ...],
              fmt: Callable[[object], str] = cell) -> Path:
    """Write ``rows`` (the ``columns`` of each, each value through ``fmt``) as a CSV file,
    atomically: the one table writer of the studies."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    w.writerows([fmt(row.get(c)) for c in columns] for row in rows)
    atomic_write_bytes(path, buf.getvalue().encode())
    return path


def write_results(out: Path, rows: list[dict]) -> Path:
    """Write ``rows`` to ``out/results.csv`` atomically (empty cell = never reached)."""
    return write_csv(Path(out) / RESULTS_FILE, rows, RESULT_COLUMNS)


def read_csv(path: Path, missing_ok: bool = False) -> list[dict[str, str]]:
    """The rows of the CSV file ``path`` as strings (as written); none for a missing file
    with ``missing_ok``."""
    if missing_ok and not Path(path).is_file():
        return []
    with open(path, encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


def read_results(out: Path) -> list[dict[str, str]]:
    """The rows of ``out/results.csv`` as strings (as written)."""
    return read_csv(Path(out) / RESULTS_FILE)


def multi_solver(rows: Iterable[Mapping[str, str]]) -> set[tuple[str, str]]:
    """The (scenario, controller) pairs of results.csv ``rows`` that ran with more than one
    solver: their runs are labelled ``controller (solver)`` and no claim judges them."""
    solvers: dict[tuple[str, str], set[str]] = {}
    for r in rows:
        solvers.setdefault((r["scenario"], r["controller"]), set()).add(r["solver"])
    return {key for key, names in solvers.items() if len(names) > 1}


def remove_stale(out: Path) -> int:
    """Remove temporary run folders left by killed workers; how many were removed.

    Call only while no worker writes into ``out``.
    """
    out = Path(out)
    n = 0
    for depth in ("*", "*/*", "*/*/*"):
        for p in out.glob(f"{depth}/{TMP_PREFIX}*"):
            if p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
                n += 1
    for p in out.glob(f".{RESULTS_FILE}.*"):  # a results.csv write interrupted midway
        p.unlink(missing_ok=True)
    return n
