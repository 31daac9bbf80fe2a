"""The study output folder on disk: finished runs, stale temporary folders, results.csv.

Layout of a study output ``DIR``::

    DIR/study.json                              the plan (what the last invocation asked for)
    DIR/results.csv                             one row per finished run (rebuilt from disk)
    DIR/failures.json                           runs that failed in the last invocation
    DIR/<scenario>/<controller>[-<solver>]/seed<NNN>/   one finished run: the output
        contract of `saropt solve` plus run.json

``results.csv`` is always written from the run folders, never from memory alone,
so it agrees with what is on disk.
"""

from __future__ import annotations

import csv
import io
import json
import shutil
from pathlib import Path

from saropt.metrics import RISE_LEVELS
from saropt.output import atomic_write_bytes
from saropt.studies.execute import RUN_FILE, TMP_PREFIX

__all__ = [
    "RESULTS_FILE",
    "RESULT_COLUMNS",
    "TIMING_COLUMNS",
    "finished_runs",
    "read_results",
    "read_row",
    "remove_stale",
    "run_folders",
    "write_results",
]

RESULTS_FILE = "results.csv"
TIMING_COLUMNS = ("mean_decision_time_s", "wall_time_s")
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
    return sorted(p.parent for p in Path(out).glob(_RUN_GLOB)
                  if not any(part.startswith(".") for part in p.relative_to(out).parts))


def finished_runs(out: Path) -> dict[str, dict]:
    """run name -> the content of its run.json, for every finished run under ``out``."""
    out = Path(out)
    runs = {}
    for folder in run_folders(out):
        with open(folder / RUN_FILE, encoding="utf-8") as fh:
            runs[folder.relative_to(out).as_posix()] = json.load(fh)
    return runs


def read_row(out: Path, name: str, info: dict | None = None) -> dict:
    """The results.csv row of the finished run ``name`` (from its run.json and metrics.json)."""
    folder = Path(out) / name
    if info is None:
        with open(folder / RUN_FILE, encoding="utf-8") as fh:
            info = json.load(fh)
    with open(folder / "metrics.json", encoding="utf-8") as fh:
        m = json.load(fh)
    row = {
        "scenario": info["scenario"], "controller": info["controller"], "solver": info["solver"],
        "seed": info["seed"], "steps": m["steps"], "run_dir": name,
        "final_certainty_percent": m["final_certainty_percent"],
        "victims_total": m["victims_total"], "victims_found": m["victims_found"],
        "victims_deceased": m["victims_deceased"],
        "victims_found_alive": m.get("victims_found_alive"),
        "victims_found_dead": m.get("victims_found_dead"),
        "victims_deceased_before_found": m.get("victims_deceased_before_found"),
        "conflict_steps": m["conflict_steps"],
        "supervisor_calls": m["supervisor_calls"], "supervisor_failures": m["supervisor_failures"],
        "mean_decision_time_s": m["mean_decision_time_s"], "wall_time_s": info["wall_time_s"],
    }
    for lvl in RISE_LEVELS:
        row[f"r{lvl}"] = m["rise_times"].get(str(lvl))
    return row


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_results(out: Path, rows: list[dict]) -> Path:
    """Write ``rows`` to ``out/results.csv`` atomically (empty cell = never reached)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(RESULT_COLUMNS)
    for row in rows:
        w.writerow([_cell(row.get(c)) for c in RESULT_COLUMNS])
    path = Path(out) / RESULTS_FILE
    atomic_write_bytes(path, buf.getvalue().encode())
    return path


def read_results(out: Path) -> list[dict[str, str]]:
    """The rows of ``out/results.csv`` as strings (as written)."""
    with open(Path(out) / RESULTS_FILE, encoding="utf-8", newline="") as fh:
        return list(csv.DictReader(fh))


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
