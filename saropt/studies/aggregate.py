"""Stored study results, grouped and summarised: the numbers behind the report's tables.

Everything here reads what a study wrote (results.csv and the run folders); nothing
is simulated again.  Runs are grouped by (scenario, label), the label being the
controller, or ``controller (solver)`` when a controller ran with several solvers.
Variances are sample variances (``ddof=1``), empty for a single run.
"""

from __future__ import annotations

import csv
import json
from collections import Counter
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.studies.markdown import expand_levels, package_yaml
from saropt.studies.results import RESULTS_FILE, multi_solver, read_results, write_csv

__all__ = ["TABLES", "Group", "RunData", "decision_column", "first_detections", "group_runs",
           "load_runs", "rise_of_curve", "table_rows", "write_table"]


@dataclass
class RunData:
    """One finished run of a study: its results.csv row and lazily read output files."""

    row: dict[str, str]
    folder: Path
    label: str = ""

    name = property(lambda self: self.row["run_dir"])
    scenario = property(lambda self: self.row["scenario"])
    controller = property(lambda self: self.row["controller"])
    solver = property(lambda self: self.row["solver"])
    seed = property(lambda self: int(self.row["seed"]))

    def value(self, column: str) -> float:
        """A numeric results.csv column (NaN when empty: a level never reached)."""
        text = self.row.get(column, "")
        return float(text) if text not in ("", None) else float("nan")

    @cached_property
    def metrics(self) -> dict:
        with open(self.folder / "metrics.json", encoding="utf-8") as fh:
            return json.load(fh)

    @cached_property
    def info(self) -> dict:
        with open(self.folder / "run.json", encoding="utf-8") as fh:
            return json.load(fh)

    @property
    def scenario_data(self) -> dict:
        """The scenario mapping the run was made from (as the study wrote it)."""
        return self.info.get("scenario_data", {}) or {}

    @cached_property
    def timeseries(self) -> dict[str, np.ndarray]:
        return _read_columns(self.folder / "timeseries.csv")

    @cached_property
    def trajectories(self) -> np.ndarray:
        """Robot cells ``(T+1, N, 2)``."""
        cols = _read_columns(self.folder / "trajectories.csv")
        return _by_step(cols, "robot")

    @cached_property
    def victim_track(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Victims' cells ``(T+1, V, 2)`` and health ``(T+1, V)``, if victims.csv was written."""
        path = self.folder / "victims.csv"
        if not path.is_file():
            return None
        cols = _read_columns(path)
        if len(cols["step"]) == 0:
            return None
        cells = _by_step(cols, "victim")
        steps = int(cols["step"].max()) + 1
        n = int(cols["victim"].max()) + 1
        health = np.zeros((steps, n))
        health[cols["step"].astype(int), cols["victim"].astype(int)] = cols["health"]
        return cells, health

    @cached_property
    def final_state(self) -> dict[str, np.ndarray]:
        with np.load(self.folder / "final_state.npz", allow_pickle=False) as data:
            return {k: data[k] for k in data.files}


def _read_columns(path: Path) -> dict[str, np.ndarray]:
    with open(path, encoding="utf-8", newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    return {h: np.array([float(r[k]) for r in body]) for k, h in enumerate(header)}


def _by_step(cols: dict[str, np.ndarray], who: str) -> np.ndarray:
    steps = int(cols["step"].max()) + 1 if len(cols["step"]) else 0
    n = int(cols[who].max()) + 1 if len(cols[who]) else 0
    out = np.zeros((steps, n, 2), dtype=int)
    k, i = cols["step"].astype(int), cols[who].astype(int)
    out[k, i, 0] = cols["x"].astype(int)
    out[k, i, 1] = cols["y"].astype(int)
    return out


@dataclass
class Group:
    """The runs of one label in one scenario (across seeds)."""

    scenario: str
    label: str
    controller: str
    solver: str
    runs: list[RunData] = field(default_factory=list)

    def values(self, column: str) -> np.ndarray:
        return np.array([r.value(column) for r in self.runs])

    @property
    def profile(self) -> str:
        """The scenario profile the group's runs were made with (``saropt`` if none was named)."""
        return str(self.runs[0].scenario_data.get("profile", "saropt"))

    def curve(self, column: str = "certainty_percent") -> np.ndarray:
        """Per-step values of ``column`` ``(runs, T+1)``, cut to the shortest run."""
        series = [r.timeseries[column] for r in self.runs]
        n = min(len(s) for s in series)
        return np.stack([s[:n] for s in series])


def _inside_study(d: Path, run_dir: str) -> Path:
    """``d / run_dir`` if it names a folder inside the study ``d`` (symbolic links resolved);
    InputError otherwise: a report never reads a run from outside its study."""
    rel = Path(str(run_dir))
    folder = d / rel
    if (not str(run_dir) or rel.is_absolute() or ".." in rel.parts
            or not folder.resolve().is_relative_to(d.resolve())):
        shown = str(run_dir) if len(str(run_dir)) <= 80 else str(run_dir)[:77] + "..."
        raise InputError(f"{d}/{RESULTS_FILE}: run_dir {shown!r} lies outside the study folder")
    return folder


def load_runs(study_dir: str | Path, rows: list[dict[str, str]] | None = None) -> list[RunData]:
    """Every run listed in ``study_dir/results.csv`` (or in ``rows``, rows of that table),
    labelled; InputError if there is none."""
    d = Path(study_dir)
    if not (d / RESULTS_FILE).is_file():
        raise InputError(f"{d}: no {RESULTS_FILE} (not a study output; run `saropt study` first)")
    runs = [RunData(row, _inside_study(d, row.get("run_dir", "")))
            for row in (read_results(d) if rows is None else rows)]
    if not runs:
        raise InputError(f"{d}/{RESULTS_FILE}: no finished runs yet")
    several = multi_solver(r.row for r in runs)
    for r in runs:
        r.label = f"{r.controller} ({r.solver})" if (r.scenario, r.controller) in several else r.controller
    return runs


def group_runs(runs: list[RunData]) -> list[Group]:
    """Groups by (scenario, label), in the order of results.csv."""
    out: dict[tuple[str, str], Group] = {}
    for r in runs:
        g = out.setdefault((r.scenario, r.label), Group(r.scenario, r.label, r.controller, r.solver))
        g.runs.append(r)
    return list(out.values())


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, (float, np.floating)):
        return "" if not np.isfinite(v) else f"{float(v):.6g}"
    return str(v)


def write_table(path: Path, rows: list[dict], columns: tuple[str, ...]) -> Path:
    """Write ``rows`` as a report's CSV file (atomically): six significant digits, empty cell =
    not available."""
    return write_csv(path, rows, columns, _fmt)


def _finite(x: np.ndarray) -> np.ndarray:
    return x[np.isfinite(x)]


def _mean(x: np.ndarray) -> float:
    return float(_finite(x).mean()) if len(_finite(x)) else float("nan")


def _var(x: np.ndarray) -> float:
    return float(np.var(_finite(x), ddof=1)) if len(_finite(x)) > 1 else float("nan")


def _std(x: np.ndarray) -> float:
    return float(_finite(x).std(ddof=1)) if len(_finite(x)) > 1 else float("nan")


def _or_nan(fn):
    return lambda x: float(fn(x)) if len(x) else float("nan")


_STATS = {"mean": _mean, "var": _var, "std": _std, "min": np.min, "max": np.max, "nanmax": lambda x: float(np.nanmax(x)),
          "median": _or_nan(np.median), "lo": _or_nan(np.min), "hi": _or_nan(np.max),
          "mean_all": lambda x: _mean(x) if np.isfinite(x).all() else None, "count": len,
          "reached": lambda x: int(np.isfinite(x).sum())}
"""The statistics of tables.yaml over an array of the group's values."""


def rise_of_curve(percent: np.ndarray, level: float) -> int | None:
    """First step at which ``percent`` reaches ``level`` (None if never)."""
    hit = np.flatnonzero(percent >= level - 1e-9)
    return int(hit[0]) if len(hit) else None


SPECS: dict[str, list[str] | dict[str, str]] = package_yaml("tables.yaml")
"""tables.yaml: each table of the report, its columns (and how they are computed)."""

TABLES: dict[str, tuple[str, ...]] = {
    name: tuple(spec) if isinstance(spec, list)
    else ("scenario", "label", *(k for k, _ in expand_levels(spec.items())))
    for name, spec in SPECS.items()}
"""The report's tables: name -> columns (one CSV file each)."""


def _summary(g: Group, key: dict, spec: dict[str, str]) -> list[dict]:
    """The one row of a table of statistics over the runs of ``g`` (see tables.yaml)."""
    firsts = dict(zip(("first_step", "first_health"), first_detections(g)))
    row = dict(key)
    for col, how in expand_levels(spec.items()):
        stat, _, of = how.partition(" ")
        if stat == "runs":
            row[col] = len(g.runs)
        elif stat == "rise":
            row[col] = rise_of_curve(g.curve().mean(axis=0), float(of))
        else:
            row[col] = _STATS[stat](firsts[of] if of in firsts else g.values(of))
    return [row]


def _certainty(g: Group, key: dict) -> list[dict]:
    c = g.curve()
    return [dict(key, step=k, runs=len(c), mean=c[:, k].mean(), std=_std(c[:, k]),
                 min=c[:, k].min(), max=c[:, k].max()) for k in range(c.shape[1])]


def _detections(g: Group, key: dict) -> list[dict]:
    """Every detection; ``first`` marks the first detection of a victim in its run."""
    rows = []
    for r in g.runs:
        seen: set[int] = set()
        for det in sorted(r.metrics["detections"], key=lambda d: (d["step"], d["robot"])):
            rows.append(dict(key, controller=r.controller, solver=r.solver, seed=r.seed,
                             victim=det["victim"], robot=det["robot"], step=det["step"],
                             health=det["health"], first=int(det["victim"] not in seen)))
            seen.add(det["victim"])
    return rows


def first_detections(g: Group) -> tuple[np.ndarray, np.ndarray]:
    """Steps and health of the first detection of every victim, over the group's runs."""
    rows = [r for r in _detections(g, {}) if r["first"]]
    return (np.array([r["step"] for r in rows], dtype=float),
            np.array([r["health"] for r in rows], dtype=float))


def decision_column(groups: list[Group]) -> str:
    """The decision-time column the comparisons use: ``mean_decision_cpu_s`` (CPU seconds of
    the run's process, which do not grow while it waits for a core) when every run has it,
    else the wall-clock ``mean_decision_time_s`` (results written before it was recorded)."""
    if all(np.isfinite(g.values("mean_decision_cpu_s")).all() for g in groups):
        return "mean_decision_cpu_s"
    return "mean_decision_time_s"


def _supervisor(g: Group, key: dict) -> list[dict]:
    """Per-call solver statistics (metrics.json ``solver_stats``) of a group that calls one."""
    calls = [c for r in g.runs for c in r.metrics.get("solver_stats", [])]
    if not calls:
        return []
    times = np.array([c["time_s"] for c in calls], dtype=float)
    gaps = np.array([c["gap"] for c in calls if c.get("gap") is not None], dtype=float)
    gains = np.array([c["objective"] - c["warm_objective"] for c in calls
                      if c.get("objective") is not None and c.get("warm_objective") is not None])
    statuses = Counter(c["status"] for c in calls)
    failures = int(sum(bool(c["failed"]) for c in calls))
    return [dict(key, calls=len(calls), failures=failures, failure_rate=failures / len(calls),
                 solve_time_mean_s=float(times.mean()), solve_time_median_s=float(np.median(times)),
                 solve_time_max_s=float(times.max()), gap_mean=_mean(gaps),
                 gain_over_warm_mean=_mean(gains),
                 statuses=";".join(f"{k}:{v}" for k, v in sorted(statuses.items())))]


_CODE = {"certainty_over_time": _certainty, "detections": _detections, "supervisor": _supervisor}


def table_rows(groups: list[Group]) -> dict[str, list[dict]]:
    """Every table of :data:`TABLES`: name -> its rows, the groups in order."""
    out: dict[str, list[dict]] = {}
    for name, spec in SPECS.items():
        out[name] = [row for g in groups for row in (
            _CODE[name](g, {"scenario": g.scenario, "label": g.label}) if name in _CODE
            else _summary(g, {"scenario": g.scenario, "label": g.label}, spec))]
    return out
