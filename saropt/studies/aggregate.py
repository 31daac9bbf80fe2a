"""Stored study results, grouped and summarised: the numbers behind the report's tables.

Everything here reads what a study wrote (results.csv and the run folders); nothing
is simulated again.  Runs are grouped by (scenario, label), the label being the
controller, or ``controller (solver)`` when a controller ran with several solvers.
Variances are sample variances (``ddof=1``), empty for a single run.
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.metrics import RISE_LEVELS
from saropt.studies.results import RESULTS_FILE, read_results, write_csv

__all__ = [
    "TABLES",
    "Group",
    "RunData",
    "certainty_rows",
    "conflict_rows",
    "decision_rows",
    "detection_rows",
    "detection_summary_rows",
    "group_runs",
    "load_runs",
    "md_number",
    "md_table",
    "rise_of_curve",
    "rise_time_rows",
    "supervisor_rows",
    "victim_rows",
    "write_table",
]


@dataclass
class RunData:
    """One finished run of a study: its results.csv row and lazily read output files."""

    row: dict[str, str]
    folder: Path
    label: str = ""

    @property
    def name(self) -> str:
        return self.row["run_dir"]

    @property
    def scenario(self) -> str:
        return self.row["scenario"]

    @property
    def controller(self) -> str:
        return self.row["controller"]

    @property
    def solver(self) -> str:
        return self.row["solver"]

    @property
    def seed(self) -> int:
        return int(self.row["seed"])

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

    def by_seed(self, column: str) -> dict[int, float]:
        """seed -> the results.csv value of ``column`` (NaN when empty)."""
        return {r.seed: r.value(column) for r in self.runs}

    def per_seed(self, fn) -> dict[int, float]:
        """seed -> ``fn(run)`` for every run of the group."""
        return {r.seed: float(fn(r)) for r in self.runs}

    @property
    def steps(self) -> int:
        """The shortest run length of the group."""
        return min(int(r.row["steps"]) for r in self.runs)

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
    solvers: dict[tuple[str, str], set[str]] = {}
    for r in runs:
        solvers.setdefault((r.scenario, r.controller), set()).add(r.solver)
    for r in runs:
        several = len(solvers[(r.scenario, r.controller)]) > 1
        r.label = f"{r.controller} ({r.solver})" if several else r.controller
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


def md_table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A markdown table: the header, the rule and one line per row."""
    return ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|",
            *("| " + " | ".join(r) + " |" for r in rows)]


def md_number(v: object, fmt: str = ".1f") -> str:
    """A number as a report's cell: ``format(v, fmt)``, ``-`` for None or not finite."""
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "-"
    return format(v, fmt)


def _var(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.var(x, ddof=1)) if len(x) > 1 else float("nan")


def _mean(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(x.mean()) if len(x) else float("nan")


def _std(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(x.std(ddof=1)) if len(x) > 1 else float("nan")


def rise_of_curve(percent: np.ndarray, level: float) -> int | None:
    """First step at which ``percent`` reaches ``level`` (None if never)."""
    hit = np.flatnonzero(percent >= level - 1e-9)
    return int(hit[0]) if len(hit) else None


# --- the tables: name -> columns ------------------------------------------------------------

TABLES: dict[str, tuple[str, ...]] = {
    "certainty_over_time": ("scenario", "label", "step", "runs", "mean", "std", "min", "max"),
    "rise_times": ("scenario", "label", "runs", "final_certainty_mean", "final_certainty_std",
                   *(f"r{lvl}_{what}" for lvl in RISE_LEVELS
                     for what in ("mean", "reached", "of_mean_curve"))),
    "victims": ("scenario", "label", "runs", "victims_total", "found_mean", "found_var", "found_min",
                "found_max", "found_alive_mean", "found_dead_mean", "deceased_mean", "deceased_var",
                "deceased_min", "deceased_max", "deceased_before_found_mean",
                "deceased_before_found_var"),
    "detections": ("scenario", "label", "controller", "solver", "seed", "victim", "robot", "step",
                   "health", "first"),
    "detection_summary": ("scenario", "label", "runs", "victims_detected", "step_mean",
                          "step_median", "step_max", "health_mean", "health_median", "health_min"),
    "decision_time": ("scenario", "label", "runs", "mean_decision_time_s", "std_decision_time_s",
                      "max_decision_time_s", "mean_decision_cpu_s", "supervisor_calls_mean",
                      "wall_time_s_mean"),
    "conflicts": ("scenario", "label", "runs", "conflict_steps_mean", "conflict_steps_var",
                  "conflict_steps_min", "conflict_steps_max", "supervisor_calls_mean"),
    "supervisor": ("scenario", "label", "calls", "failures", "failure_rate", "solve_time_mean_s",
                   "solve_time_median_s", "solve_time_max_s", "gap_mean", "gain_over_warm_mean",
                   "statuses"),
}


def certainty_rows(groups: list[Group]) -> list[dict]:
    rows = []
    for g in groups:
        c = g.curve()
        for k in range(c.shape[1]):
            col = c[:, k]
            rows.append({"scenario": g.scenario, "label": g.label, "step": k, "runs": len(col),
                         "mean": col.mean(), "std": _std(col), "min": col.min(), "max": col.max()})
    return rows


def rise_time_rows(groups: list[Group]) -> list[dict]:
    rows = []
    for g in groups:
        final = g.values("final_certainty_percent")
        row = {"scenario": g.scenario, "label": g.label, "runs": len(g.runs),
               "final_certainty_mean": _mean(final), "final_certainty_std": _std(final)}
        mean_curve = g.curve().mean(axis=0)
        for lvl in RISE_LEVELS:
            t = g.values(f"r{lvl}")
            row[f"r{lvl}_mean"] = _mean(t)
            row[f"r{lvl}_reached"] = int(np.isfinite(t).sum())
            row[f"r{lvl}_of_mean_curve"] = rise_of_curve(mean_curve, lvl)
        rows.append(row)
    return rows


def victim_rows(groups: list[Group]) -> list[dict]:
    rows = []
    for g in groups:
        f, d = g.values("victims_found"), g.values("victims_deceased")
        lost = g.values("victims_deceased_before_found")
        rows.append({"scenario": g.scenario, "label": g.label, "runs": len(g.runs),
                     "victims_total": _mean(g.values("victims_total")),
                     "found_mean": _mean(f), "found_var": _var(f), "found_min": np.min(f),
                     "found_max": np.max(f), "deceased_mean": _mean(d), "deceased_var": _var(d),
                     "deceased_min": np.min(d), "deceased_max": np.max(d),
                     "found_alive_mean": _mean(g.values("victims_found_alive")),
                     "found_dead_mean": _mean(g.values("victims_found_dead")),
                     "deceased_before_found_mean": _mean(lost),
                     "deceased_before_found_var": _var(lost)})
    return rows


def detection_rows(groups: list[Group]) -> list[dict]:
    """Every detection; ``first`` marks the first detection of a victim in its run."""
    rows = []
    for g in groups:
        for r in g.runs:
            seen: set[int] = set()
            for det in sorted(r.metrics["detections"], key=lambda d: (d["step"], d["robot"])):
                first = det["victim"] not in seen
                seen.add(det["victim"])
                rows.append({"scenario": g.scenario, "label": g.label, "controller": r.controller,
                             "solver": r.solver, "seed": r.seed, "victim": det["victim"],
                             "robot": det["robot"], "step": det["step"], "health": det["health"],
                             "first": int(first)})
    return rows


def first_detections(g: Group) -> tuple[np.ndarray, np.ndarray]:
    """Steps and health of the first detection of every victim, over the group's runs."""
    rows = [r for r in detection_rows([g]) if r["first"]]
    return (np.array([r["step"] for r in rows], dtype=float),
            np.array([r["health"] for r in rows], dtype=float))


def detection_summary_rows(groups: list[Group]) -> list[dict]:
    rows = []
    for g in groups:
        steps, health = first_detections(g)
        nan = float("nan")
        rows.append({"scenario": g.scenario, "label": g.label, "runs": len(g.runs),
                     "victims_detected": len(steps),
                     "step_mean": _mean(steps), "step_median": float(np.median(steps)) if len(steps) else nan,
                     "step_max": float(steps.max()) if len(steps) else nan,
                     "health_mean": _mean(health),
                     "health_median": float(np.median(health)) if len(health) else nan,
                     "health_min": float(health.min()) if len(health) else nan})
    return rows


def decision_column(groups: list[Group]) -> str:
    """The decision-time column the comparisons use: ``mean_decision_cpu_s`` (CPU seconds of
    the run's process, which do not grow while it waits for a core) when every run has it,
    else the wall-clock ``mean_decision_time_s`` (results written before it was recorded)."""
    if all(np.isfinite(g.values("mean_decision_cpu_s")).all() for g in groups):
        return "mean_decision_cpu_s"
    return "mean_decision_time_s"


def decision_rows(groups: list[Group]) -> list[dict]:
    rows = []
    for g in groups:
        t = g.values("mean_decision_time_s")
        cpu = g.values("mean_decision_cpu_s")
        rows.append({"scenario": g.scenario, "label": g.label, "runs": len(g.runs),
                     "mean_decision_time_s": _mean(t), "std_decision_time_s": _std(t),
                     "max_decision_time_s": float(np.nanmax(t)),
                     "mean_decision_cpu_s": _mean(cpu) if np.isfinite(cpu).all() else None,
                     "supervisor_calls_mean": _mean(g.values("supervisor_calls")),
                     "wall_time_s_mean": _mean(g.values("wall_time_s"))})
    return rows


def conflict_rows(groups: list[Group]) -> list[dict]:
    rows = []
    for g in groups:
        c = g.values("conflict_steps")
        rows.append({"scenario": g.scenario, "label": g.label, "runs": len(g.runs),
                     "conflict_steps_mean": _mean(c), "conflict_steps_var": _var(c),
                     "conflict_steps_min": np.min(c), "conflict_steps_max": np.max(c),
                     "supervisor_calls_mean": _mean(g.values("supervisor_calls"))})
    return rows


def supervisor_rows(groups: list[Group]) -> list[dict]:
    """Per-call solver statistics (metrics.json ``solver_stats``) of the groups that call one."""
    rows = []
    for g in groups:
        calls = [c for r in g.runs for c in r.metrics.get("solver_stats", [])]
        if not calls:
            continue
        times = np.array([c["time_s"] for c in calls], dtype=float)
        gaps = np.array([c["gap"] for c in calls if c.get("gap") is not None], dtype=float)
        gains = np.array([c["objective"] - c["warm_objective"] for c in calls
                          if c.get("objective") is not None and c.get("warm_objective") is not None])
        statuses: dict[str, int] = {}
        for c in calls:
            statuses[c["status"]] = statuses.get(c["status"], 0) + 1
        failures = int(sum(bool(c["failed"]) for c in calls))
        rows.append({"scenario": g.scenario, "label": g.label, "calls": len(calls),
                     "failures": failures, "failure_rate": failures / len(calls),
                     "solve_time_mean_s": float(times.mean()),
                     "solve_time_median_s": float(np.median(times)),
                     "solve_time_max_s": float(times.max()), "gap_mean": _mean(gaps),
                     "gain_over_warm_mean": _mean(gains),
                     "statuses": ";".join(f"{k}:{v}" for k, v in sorted(statuses.items()))})
    return rows
