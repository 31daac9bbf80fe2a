"""The report's "What a better supervisor buys": closed-loop outcomes beside offline quality and proof.

For a study that runs a solver-calling controller with several backends at several work
budgets (variants differing in ``supervisor.budget``) and stores an offline comparison
(:mod:`saropt.studies.offline`): one table per scenario (per budget), a row per backend, with
the closed loop over the seeds (final certainty and victims found alive with 95 % bootstrap
intervals, decision time, supervisor calls and failures, runs that called it at all) beside
the offline measures at the same budget (``compare_summary.csv``, no wall clock, else the
largest limit).  A backend without a work budget (e.g. ``local``) may run in one variant
only; the other budgets' tables then show those runs and say where they come from.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from saropt.studies.aggregate import Group
from saropt.studies.markdown import number as _n
from saropt.studies.markdown import section
from saropt.studies.offline import OFFLINE_DIR, SUMMARY_FILE, stored_offline
from saropt.studies.results import read_csv
from saropt.studies.stats import mean_ci

__all__ = ["SECTION_TITLE", "VALUE_COLUMNS", "budget_free", "run_budget", "value_figure",
           "value_markdown", "value_tables"]

SECTION_TITLE = "What a better supervisor buys"

VALUE_COLUMNS = (
    "scenario", "budget", "controller", "solver", "closed_loop_from", "runs", "runs_with_calls",
    "final_certainty_mean", "final_certainty_ci_low", "final_certainty_ci_high",
    "found_alive_mean", "found_alive_ci_low", "found_alive_ci_high",
    "mean_decision_time_s", "supervisor_calls", "supervisor_failures",
    "offline_problems", "offline_time_limit_s", "j_over_best_j", "share_proved",
    "median_own_gap", "own_gap_problems", "share_with_bound", "offline_median_work",
)
"""Columns of ``supervisor_value_<scenario>.csv`` (one file per table)."""

_ORDER = {"small": 0, "default": 1, "large": 2}


def run_budget(group: Group) -> str:
    """The work-budget preset (``supervisor.budget``) the group's runs were made with."""
    from saropt.world.scenario import parse_scenario

    return parse_scenario(group.runs[0].scenario_data, group.label).supervisor.budget


def budget_free(solver: str) -> bool:
    """Whether the backend's budget presets are all equal (its runs do not depend on the budget)."""
    from saropt.registry import SOLVERS, RegistryError

    try:
        presets = SOLVERS.get_class(solver).budgets
    except (RegistryError, ImportError):
        return False
    return len({json.dumps(v, sort_keys=True) for v in presets.values()}) <= 1


def _core(group: Group) -> str:
    """The group's scenario without its name, seed, steps, controller, solver and budget."""
    data = {k: v for k, v in group.runs[0].scenario_data.items()
            if k not in ("name", "seed", "steps", "controller", "solver")}
    sup = {k: v for k, v in (data.get("supervisor") or {}).items() if k != "budget"}
    return json.dumps(dict(data, supervisor=sup), sort_keys=True)


def read_summary(study_dir: Path) -> tuple[dict[tuple[str, str], dict], dict | None]:
    """(solver, budget) -> its compare_summary.csv row (no wall clock, else the largest limit),
    and offline.json; both empty / None when no complete offline result is stored."""
    info, _ = stored_offline(study_dir)
    if info is None:
        return {}, None
    rows = read_csv(Path(study_dir) / OFFLINE_DIR / SUMMARY_FILE)
    limit = lambda r: float(r["time_limit_s"]) if r["time_limit_s"] else float("inf")  # noqa: E731
    out: dict[tuple[str, str], dict] = {}
    for r in rows:
        key = (r["solver"], r["budget"])
        if key not in out or limit(r) >= limit(out[key]):
            out[key] = r
    return out, info


def _f(text: str | None) -> float | None:
    return float(text) if text not in (None, "") else None


def value_tables(study_dir: Path, groups: list[Group], info: dict) -> dict[str, list[dict]]:
    """scenario -> the rows of its table (see the module docstring), for every scenario with a
    solver-calling group; ordered by budget (small, default, large), then as run."""
    summary, _ = read_summary(study_dir)
    calling = [g for g in groups if g.solver != "-"]
    scenarios = list(dict.fromkeys(g.scenario for g in calling))
    budgets = {s: run_budget(next(g for g in calling if g.scenario == s)) for s in scenarios}
    scenarios.sort(key=lambda s: _ORDER.get(budgets[s], 99))
    off_solvers = list((info.get("offline") or {}).get("solvers") or [])
    solvers = list(dict.fromkeys([*(info.get("solvers") or []), *(g.solver for g in calling),
                                  *off_solvers]))
    controllers = list(dict.fromkeys(g.controller for g in calling))
    cores = {id(g): _core(g) for g in calling}
    tables: dict[str, list[dict]] = {}
    for scn in scenarios:
        rows = []
        for ctrl in controllers:
            mine = {g.solver: g for g in calling if g.scenario == scn and g.controller == ctrl}
            if not mine:
                continue
            core = cores[id(next(iter(mine.values())))]
            for solver in solvers:
                g, source = mine.get(solver), scn
                if g is None and budget_free(solver):
                    lent = [h for h in calling if h.controller == ctrl and h.solver == solver
                            and cores[id(h)] == core]
                    if lent:
                        g, source = lent[0], lent[0].scenario
                off = summary.get((solver, budgets[scn]))
                if g is None and off is None:
                    continue
                rows.append(_row(scn, budgets[scn], ctrl, solver, g, source, off))
        tables[scn] = rows
    return tables


def _with_ci(key: str, x: np.ndarray) -> dict:
    lo, hi = mean_ci(x)
    return {f"{key}_mean": float(np.nanmean(x)), f"{key}_ci_low": lo, f"{key}_ci_high": hi}


def _row(scn: str, budget: str, ctrl: str, solver: str, g: Group | None, source: str,
         off: dict | None) -> dict:
    row: dict = {"scenario": scn, "budget": budget, "controller": ctrl, "solver": solver}
    if g is not None:
        calls = g.values("supervisor_calls")
        row.update({
            "closed_loop_from": source, "runs": len(g.runs),
            "runs_with_calls": int(np.sum(calls > 0)),
            **_with_ci("final_certainty", g.values("final_certainty_percent")),
            **_with_ci("found_alive", g.values("victims_found_alive")),
            "mean_decision_time_s": float(np.nanmean(g.values("mean_decision_time_s"))),
            "supervisor_calls": int(np.nansum(calls)),
            "supervisor_failures": int(np.nansum(g.values("supervisor_failures"))),
        })
    if off is not None:
        row.update({col: cast(off[key]) for col, (key, cast) in _OFFLINE.items()})
    return row


_OFFLINE = {"offline_problems": ("problems", int), "offline_time_limit_s": ("time_limit_s", _f),
            "j_over_best_j": ("mean_fraction_of_best_J", _f), "share_proved": ("share_proved", _f),
            "median_own_gap": ("median_own_gap", _f), "own_gap_problems": ("own_gap_problems", int),
            "share_with_bound": ("share_with_bound", _f), "offline_median_work": ("median_work", _f)}
"""Offline columns of a table row: column -> (compare_summary.csv column, conversion)."""


def _mean_ci_text(row: dict, key: str, fmt: str) -> str:
    mean = row.get(f"{key}_mean")
    if mean is None:
        return "-"
    lo, hi = row.get(f"{key}_ci_low"), row.get(f"{key}_ci_high")
    if lo is None or not np.isfinite(lo):
        return _n(mean, fmt)
    return f"{_n(mean, fmt)} [{_n(lo, fmt)}, {_n(hi, fmt)}]"


def _offline_md(info: dict, study_dir: Path) -> list[str]:
    """What the offline columns hold: the problems and settings of the stored comparison."""
    _, off_info = read_summary(study_dir)
    offline = info.get("offline") or {}
    if off_info is None:
        why = ("the study has no offline section" if not offline else
               "no complete offline comparison is stored (`saropt study ... --resume` computes it)")
        return section("value_no_offline", why=why)
    settings = off_info["settings"]
    clock = ("no wall clock" if not settings.get("time_limits_s") else
             f"wall-clock limits {settings['time_limits_s']} s (the largest is shown)")
    per_run = settings.get("max_per_run")
    n = len(off_info["problems"])
    return section("value_offline", n=n, problems="problems" if n != 1 else "problem",
                   src=offline.get("from_solver") or "every solver-calling run",
                   per_run=f" ({per_run} per run, evenly spaced over the run)" if per_run else "",
                   budgets=", ".join(settings["budgets"]), clock=clock)


def _cells(r: dict, scn: str, several: bool) -> dict:
    """The row ``r`` of a value table with the cells that join several of its values."""
    name = f"{r['controller']} / {r['solver']}" if several else r["solver"]
    if r.get("closed_loop_from") not in (None, scn):
        name += f" (runs of `{r['closed_loop_from']}`)"
    runs = r.get("runs") is not None
    return dict(r, name=name,
                calls_cell=f"{r['supervisor_failures']} / {r['supervisor_calls']}" if runs else "-",
                runs_cell=f"{r['runs_with_calls']} / {r['runs']}" if runs else "-",
                final_certainty_cell=_mean_ci_text(r, "final_certainty", ".2f"),
                found_alive_cell=_mean_ci_text(r, "found_alive", ".2f"),
                gap_cell=(f"{_n(r.get('median_own_gap'), '.3%')} ({r['own_gap_problems']})"
                          if r.get("offline_problems") is not None else "-"))


def value_markdown(tables: dict[str, list[dict]], info: dict, study_dir: Path,
                   csv_names: dict[str, str], figure: str | None) -> list[str]:
    """The section's markdown: what is joined, one table per budget, the figure."""
    md = section("value", title=SECTION_TITLE) + _offline_md(info, study_dir)
    md += section("value_columns")
    several = len({r["controller"] for rows in tables.values() for r in rows}) > 1
    for scn, rows in tables.items():
        if rows:
            md += section("value_table", {"value": [_cells(r, scn, several) for r in rows]},
                          budget=rows[0]["budget"], scn=scn, csv=csv_names[scn])
    return md + (section("value_figure", figure=figure) if figure else [])


def value_figure(tables: dict[str, list[dict]]) -> bytes | None:
    """Closed-loop final certainty against offline J / best J per backend and budget (PNG), or
    None when no row has both."""
    import matplotlib
    from matplotlib.lines import Line2D

    from saropt.plots import figure_png, new_figure

    rows = [r for rs in tables.values() for r in rs
            if r.get("final_certainty_mean") is not None and r.get("j_over_best_j") is not None]
    if not rows:
        return None
    cycle = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    solvers = list(dict.fromkeys(r["solver"] for r in rows))
    markers = {"small": "v", "default": "o", "large": "^"}
    fig = new_figure((7.5, 4.8))
    ax = fig.subplots()
    for r in rows:
        colour = cycle[solvers.index(r["solver"]) % len(cycle)]
        y, lo, hi = r["final_certainty_mean"], r["final_certainty_ci_low"], r["final_certainty_ci_high"]
        err = None
        if lo is not None and np.isfinite(lo):
            err = [[y - lo], [hi - y]]
        filled = r["budget"] == "default"  # open markers stay visible over a coinciding point
        ax.errorbar([r["j_over_best_j"]], [y], yerr=err, fmt=markers.get(r["budget"], "s"),
                    color=colour, ms=6 if filled else 10, mfc=colour if filled else "none",
                    capsize=3, lw=1)
    handles = [Line2D([], [], color=cycle[k % len(cycle)], marker="o", ls="", label=s)
               for k, s in enumerate(solvers)]
    handles += [Line2D([], [], color="black", marker=m, ls="", label=f"budget {b}",
                           mfc="black" if b == "default" else "none")
                for b, m in markers.items() if any(r["budget"] == b for r in rows)]
    ax.legend(handles=handles, fontsize=8, loc="best", ncol=2)
    ax.set_xlabel("offline J / best J (mean over the dumped problems)")
    ax.set_ylabel("closed-loop final certainty [%]")
    ax.set_title(SECTION_TITLE)
    ax.grid(alpha=0.3)
    return figure_png(fig)

