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
from saropt.world.names import COMPARE_SOLVERS

__all__ = ["COMPARE_COLUMNS", "DEFAULT_SOLVERS", "MEASURE_COLUMNS", "PROFILE_TOLERANCES",
           "SGM_SHIFT_S", "STATUS_CLASSES", "STATUS_LEGEND", "SUMMARY_COLUMNS", "add_best",
           "check_compare_output", "check_problem_files", "check_solvers", "compare_problems",
           "compare_outputs", "compare_text", "measure_lines", "measures", "measures_markdown", "measures_report",
           "problem_files", "profile_figure", "read_compare_csv", "status_class", "summarise",
           "summary_lines", "write_compare", "write_csv"]

DEFAULT_SOLVERS = COMPARE_SOLVERS
"""The backends ``saropt compare`` runs unless told (see :data:`saropt.world.names.COMPARE_SOLVERS`)."""

COMPARE_COLUMNS = ("problem", "solver", "budget", "time_limit_s", "status", "objective", "bound",
                   "gap", "best_bound", "best_objective", "gap_to_best_bound", "fraction_of_best_bound",
                   "time_s", "cpu_time_s", "iterations", "work", "work_unit", "verified")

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
            mine.append({"verified": _verified(problem, res) if ok else None,
                         "problem": str(f), "solver": name, "budget": budget, "time_limit_s": limit,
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


def _verified(problem: SupervisorProblem, res) -> bool:
    """Whether the evaluator finds ``res``'s paths feasible with the J the backend reported."""
    from saropt.formulations.evaluator import evaluate

    ev = evaluate(problem, res.paths)
    return not ev.violations and abs(ev.objective - res.objective) <= 1e-9 * (1.0 + abs(ev.objective))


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
    """``out`` and its siblings (:func:`compare_outputs`) checked as the files to write, before any solve:
    InputError naming ``--out`` if one is an input file of the comparison, would be read as
    one (a problem file or a manifest inside an input folder, or not a ``.csv`` there), is
    not a regular file, or already exists (unless ``force``)."""
    from saropt.output import check_file_target

    out = Path(out)
    inputs = {Path(f).resolve() for f in files}
    folders = [Path(d).resolve() for d in directories]
    for kind, target in compare_outputs(out).items():
        resolved = target.resolve()
        if resolved in inputs:
            raise InputError(f"--out {target}: is an input of this comparison; choose another file")
        inside = next((d for d in folders if resolved.is_relative_to(d)), None)
        suffix = ".png" if kind == "profile" else ".csv"
        if inside is not None and (target.suffix.lower() != suffix or target.name == "manifest.json"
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


PROFILE_TOLERANCES = (1e-6, 0.01)
"""Gaps to the best bound any backend proved within which a solve counts as solved."""

SGM_SHIFT_S = 1.0
"""The shift, in seconds, of the shifted geometric means of time."""

MEASURE_COLUMNS = ("budget", "time_limit_s", "solver", "problems", "sgm_cpu_time_s", "sgm_shift_s",
                   "failures", "charged_s", "solved_gap_1e-06", "solved_gap_0.01", "unverified")
"""Columns of compare_measures.csv: per setting and backend the shifted geometric mean of CPU
time (failures charged ``charged_s``), the solves within each gap of
:data:`PROFILE_TOLERANCES` and the solutions the evaluator did not confirm."""


def _setting_rows(rows: list[dict]) -> dict[tuple, list[dict]]:
    order = {b: k for k, b in enumerate(("small", "default", "large"))}
    out: dict[tuple, list[dict]] = {}
    for r in sorted(rows, key=lambda r: (order.get(r["budget"], 99), r["budget"],
                                         -1.0 if r["time_limit_s"] is None else r["time_limit_s"])):
        out.setdefault((r["budget"], r["time_limit_s"]), []).append(r)
    return out


def _time(r: dict) -> float:
    t = r.get("cpu_time_s")
    return float(r["time_s"] if t is None else t)


def _ok(r: dict) -> bool:
    return r["objective"] is not None and r.get("verified") is not False


def _solved(r: dict, tol: float) -> bool:
    return _ok(r) and r["gap_to_best_bound"] is not None and r["gap_to_best_bound"] <= tol


def _charge(rs: list[dict], limit: float | None) -> float:
    """What a failed solve is charged: the wall-clock limit if one was set, else the longest
    time of any solve at the setting."""
    return float(limit) if limit is not None else max(_time(r) for r in rs)


def measures(rows: list[dict], tolerances=PROFILE_TOLERANCES, shift: float = SGM_SHIFT_S
             ) -> list[dict]:
    """Per setting (budget, limit) and backend: the shifted geometric mean of CPU time
    (a failure -- no solution, or one the evaluator did not confirm -- charged the
    setting's limit, see :func:`_charge`) and the number of problems solved within
    each gap to the best bound."""
    from saropt.perfprof import charge_failures, shifted_geometric_mean

    out = []
    for (budget, limit), rs in _setting_rows(rows).items():
        charged = _charge(rs, limit)
        for solver in dict.fromkeys(r["solver"] for r in rs):
            mine = [r for r in rs if r["solver"] == solver]
            t = charge_failures([_time(r) for r in mine], [_ok(r) for r in mine], charged)
            out.append({"budget": budget, "time_limit_s": limit, "solver": solver,
                        "problems": len(mine), "sgm_cpu_time_s": shifted_geometric_mean(t, shift),
                        "sgm_shift_s": shift, "failures": sum(not _ok(r) for r in mine),
                        "charged_s": charged,
                        **{f"solved_gap_{tol:g}": sum(_solved(r, tol) for r in mine)
                           for tol in tolerances},
                        "unverified": sum(r.get("verified") is False for r in mine)})
    return out


def profile_figure(rows: list[dict], tolerances=PROFILE_TOLERANCES) -> bytes:
    """Dolan-More performance profiles of CPU time (PNG): one panel per setting and gap, a solve
    counting as solved when within the gap to the best bound any backend proved."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from saropt.perfprof import performance_profile

    settings = _setting_rows(rows)
    fig = Figure(figsize=(5.2 * len(tolerances), 3.2 * len(settings) + 0.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(settings), len(tolerances), squeeze=False)
    for i, ((budget, limit), rs) in enumerate(settings.items()):
        problems = sorted({r["problem"] for r in rs})
        for j, tol in enumerate(tolerances):
            times = {}
            for solver in dict.fromkeys(r["solver"] for r in rs):
                got = {r["problem"]: (_time(r) if _solved(r, tol) else np.inf)
                       for r in rs if r["solver"] == solver}
                times[solver] = [got.get(p, np.inf) for p in problems]
            taus, rho = performance_profile(times)
            right = max(2.0, 1.5 * float(taus[-1]))
            ax = axes[i][j]
            for solver, y in rho.items():
                ax.step(np.append(taus, right), np.append(y, y[-1]), where="post", label=solver)
            ax.set_xscale("log", base=2)
            ax.set_xlim(1.0, right)
            ax.set_ylim(-0.02, 1.02)
            clock = "" if limit is None else f", limit {limit:g} s"
            ax.set_title(f"budget {budget}{clock}: solved within gap {_gap_name(tol)}", fontsize=9)
            ax.set_xlabel("tau: CPU time within this factor of the fastest")
            ax.set_ylabel("share of problems")
            ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(len(labels), 6), fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    return buf.getvalue()


_NUMERIC = ("time_limit_s", "objective", "bound", "gap", "best_bound", "best_objective",
            "gap_to_best_bound", "fraction_of_best_bound", "time_s", "cpu_time_s")


def read_compare_csv(path: str | Path) -> list[dict]:
    """The rows of a compare.csv (written by ``saropt compare`` or a study's offline part),
    numbers as numbers and empty cells as None."""
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        for k in _NUMERIC:
            r[k] = float(r[k]) if r.get(k) not in (None, "") else None
        v = r.get("verified")
        r["verified"] = None if v in (None, "") else v == "True"
    return rows


def _gap_name(tol: float) -> str:
    return f"{100 * tol:g} %" if tol >= 1e-3 else f"{tol:g}"


def measures_markdown(measure_rows: list[dict], figure: str | None) -> list[str]:
    """A markdown table of :func:`measures` (and the profile figure's link), for reports."""
    if not measure_rows:
        return []
    tols = [k.removeprefix("solved_gap_") for k in measure_rows[0] if k.startswith("solved_gap_")]
    shift = measure_rows[0]["sgm_shift_s"]
    md = [(f"Performance (the optimisation literature's measures): the shifted geometric mean of "
           f"each backend's CPU time per problem (shift {shift:g} s; a failure -- no solution, or "
           "one the evaluator does not confirm -- is charged the setting's wall-clock limit, or "
           "without one the longest time of any solve at the setting), and the number of problems "
           "solved within each gap to the best bound any backend proved. `saropt compare` "
           "re-checks every solution with the evaluator; one it does not confirm counts as a "
           "failure (column *unverified*)."), ""]
    head = ["budget", "limit [s]", "backend", "problems", f"SGM CPU time [s] (shift {shift:g} s)",
            "failures", *[f"solved within {_gap_name(float(t))}" for t in tols], "unverified"]
    md += ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for m in measure_rows:
        lim = "-" if m["time_limit_s"] is None else f"{m['time_limit_s']:g}"
        md.append("| " + " | ".join([m["budget"], lim, f"`{m['solver']}`", str(m["problems"]),
                                     f"{m['sgm_cpu_time_s']:.3g}", str(m["failures"]),
                                     *[str(m[f"solved_gap_{t}"]) for t in tols],
                                     str(m["unverified"])]) + " |")
    md.append("")
    if figure:
        md += [f"![performance profiles]({figure})", "",
               ("*Figure: Dolan-More performance profiles: for each backend the share of the "
                "problems it solves (within the panel's gap) in at most tau times the CPU time of "
                "the fastest backend on that problem.*"), ""]
    return md


STATUS_LEGEND = (
    "statuses: opt = proven optimal, feas = a solution without proof, budget = stopped by its "
    "work budget (or wall clock) with a solution, fail = a declared failure; bound = share with "
    "a bound of its own; gap and J/best J are means over the n problems in brackets (gap: to "
    "the best bound any backend proved); overrun = the largest time over an opt-in wall clock")


def _f(v, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def summary_lines(summary: list[dict]) -> list[str]:
    """The summary table of :func:`summarise` as fixed-width text lines (a header first)."""
    lines = [f"{'solver':8s} {'budget':8s} {'limit':>6s} {'opt':>4s} {'feas':>4s} {'budget':>6s} "
             f"{'fail':>4s} {'bound':>6s} {'median t':>9s} {'work':>9s} {'mean gap (n)':>15s} "
             f"{'max gap':>8s} {'J/best J (n)':>15s} {'overrun':>8s}"]
    for s in summary:
        over = "-" if s["max_overrun_s"] is None else format(s["max_overrun_s"], "7.3f") + "s"
        lines.append(
            f"{s['solver']:8s} {s['budget']:8s} {_f(s['time_limit_s'], '6.2f'):>6s} "
            f"{s['optimal']:4d} {s['feasible']:4d} {s['budget_reached']:6d} {s['failed']:4d} "
            f"{_f(s['share_with_bound'], '6.0%')} {_f(s['median_time_s'], '9.3f')} "
            f"{_f(s['median_work'], '9.0f')} "
            f"{_f(s['mean_gap_to_best_bound'], '9.2%')} ({s['gap_problems']:>3d}) "
            f"{_f(s['max_gap_to_best_bound'], '8.2%')} "
            f"{_f(s['mean_fraction_of_best_J'], '9.4f')} ({s['fraction_problems']:>3d}) {over:>8s}")
    return lines


def measure_lines(measure_rows: list[dict]) -> list[str]:
    """The table of :func:`measures` as fixed-width text lines (a note and a header first)."""
    if not measure_rows:
        return []
    tols = [k.removeprefix("solved_gap_") for k in measure_rows[0] if k.startswith("solved_gap_")]
    shift = measure_rows[0]["sgm_shift_s"]
    lines = [f"performance: SGM = shifted geometric mean of CPU seconds per problem (shift "
             f"{shift:g} s; a failure is charged the wall-clock limit, or without one the longest "
             "solve at the setting); within X = problems solved within gap X of the best bound; "
             "unverified = solutions the evaluator did not confirm",
             f"{'solver':8s} {'budget':8s} {'limit':>6s} {'SGM [s]':>9s} {'fail':>4s} "
             + " ".join(f"{'within ' + _gap_name(float(t)):>13s}" for t in tols)
             + f" {'unverified':>10s}"]
    for m in measure_rows:
        lines.append(f"{m['solver']:8s} {m['budget']:8s} {_f(m['time_limit_s'], '6.2f'):>6s} "
                     f"{m['sgm_cpu_time_s']:9.3f} {m['failures']:4d} "
                     + " ".join(f"{m[f'solved_gap_{t}']:>6d} of {m['problems']:<3d}" for t in tols)
                     + f" {m['unverified']:>10d}")
    return lines


def compare_text(n_problems: int, table: Path, summary: list[dict], measure_rows: list[dict],
                 profile: Path | None = None) -> str:
    """What ``saropt compare`` prints: where the tables are, the legend, both tables."""
    files = f"table: {table}" + (f"; performance profiles: {profile}" if profile else "")
    return "\n".join([f"{n_problems} problems; {files}", STATUS_LEGEND, *summary_lines(summary),
                      "", *measure_lines(measure_rows)])


def compare_outputs(out: Path) -> dict[str, Path]:
    """The files ``saropt compare`` writes for the table ``out``: the table, its summary, the
    measures and the performance profiles (PNG), by kind."""
    out = Path(out)
    return {"table": out, "summary": out.with_name(out.stem + "_summary.csv"),
            "measures": out.with_name(out.stem + "_measures.csv"),
            "profile": out.with_name(out.stem + "_profile.png")}


def write_compare(out: Path, rows: list[dict], replace: bool = True
                  ) -> tuple[list[dict], list[dict], Path]:
    """Write compare.csv (``out``), its ``_summary.csv`` and ``_measures.csv`` and the
    ``_profile.png`` performance profiles beside it (the table last); returns (summary,
    measures, png path).  Without ``replace`` an existing file is an error."""
    files = compare_outputs(out)
    summary = summarise(rows)
    meas = measures(rows)
    atomic_write_bytes(files["profile"], profile_figure(rows), replace=replace)
    write_csv(files["measures"], meas, MEASURE_COLUMNS, replace=replace)
    write_csv(files["summary"], summary, SUMMARY_COLUMNS, replace=replace)
    write_csv(files["table"], rows, COMPARE_COLUMNS, replace=replace)
    return summary, meas, files["profile"]


def measures_report(compare_csv: str | Path, folder: str | Path,
                    figure: str = "performance_profile.png",
                    table: str = "performance_measures.csv") -> list[str]:
    """For a report: :func:`measures` and :func:`profile_figure` of a stored compare.csv,
    written into ``folder`` (``table``, ``figure``), and their markdown ([] without the csv)."""
    path, folder = Path(compare_csv), Path(folder)
    if not path.is_file():
        return []
    rows = read_compare_csv(path)
    if not rows:
        return []
    meas = measures(rows)
    write_csv(folder / table, meas, MEASURE_COLUMNS)
    atomic_write_bytes(folder / figure, profile_figure(rows))
    unchecked = sum(r["verified"] is None and r["objective"] is not None for r in rows)
    note = ([f"{unchecked} of the {len(rows)} stored solves were written before compare re-checked "
             "solutions with the evaluator (empty *verified* column); they count as solved, the solver template having scored them with the evaluator.", ""]
            if unchecked else [])
    return (["### Performance profiles and shifted geometric means", "", *note,
             *measures_markdown(meas, figure), f"Table: [`{table}`]({table}).", ""])
