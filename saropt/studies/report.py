"""``saropt report DIR``: the paper's tables and figures from a study's stored results.

Writes into ``DIR/report/``: one CSV per table (see
:data:`saropt.studies.aggregate.TABLES`), PNG figures per scenario (certainty
over time, victims, decision time, conflicts; for structured cases the robots'
paths side by side), the cases' detection tables, ``claims.csv`` (the paper's
claims beside the measured outcome) and ``report.md`` tying them together.
Nothing is simulated: the inputs are the run folders (results.csv must exist).  Only
complete, plausible runs are used (:func:`saropt.studies.results.study_status`); the
top of report.md compares the planned runs (study.json) with the finished ones and
lists every failed, damaged or missing run.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.metrics import RISE_LEVELS
from saropt.output import atomic_write_bytes
from saropt.studies import aggregate as agg
from saropt.studies.cases import CASE_COLUMNS, case_number, case_paths_figure, case_rows, is_case
from saropt.studies.claims import Claim, case_claims, general_claims
from saropt.studies.results import RESULT_COLUMNS, StudyStatus, read_row, study_status
from saropt.studies.figures import (
    certainty_figure,
    conflicts_figure,
    decision_figure,
    label_colours,
    victims_figure,
)

__all__ = ["REPORT_DIR", "write_report"]

REPORT_DIR = "report"


def _study_info(d: Path) -> dict:
    path = d / "study.json"
    if not path.is_file():
        return {"name": d.name}
    try:
        with open(path, encoding="utf-8") as fh:
            info = json.load(fh)
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: unreadable or corrupt ({exc.__class__.__name__})") from None
    if not isinstance(info, dict):
        raise InputError(f"{path}: corrupt (not a mapping)")
    return info


def _num(v, fmt: str = ".1f") -> str:
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "-"
    return format(v, fmt)


def _md_table(header: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out + [""]


def _rise_md(rows: list[dict]) -> list[str]:
    head = ["label", "runs", "final [%]"] + [f"{lvl} %" for lvl in RISE_LEVELS]
    body = []
    for r in rows:
        cells = [r["label"], str(r["runs"]),
                 f"{_num(r['final_certainty_mean'])} ± {_num(r['final_certainty_std'])}"]
        for lvl in RISE_LEVELS:
            cells.append(f"{_num(r[f'r{lvl}_of_mean_curve'], 'd')} ({_num(r[f'r{lvl}_mean'], '.0f')}, "
                         f"{r[f'r{lvl}_reached']}/{r['runs']})")
        body.append(cells)
    return _md_table(head, body)


def _case_md(rows: list[dict]) -> list[str]:
    labels = list(dict.fromkeys(r["label"] for r in rows))
    victims = list(dict.fromkeys(r["victim"] for r in rows))
    head = ["victim", "initial health"]
    for lab in labels:
        head += [f"{lab}: health at end", "visits", "detected (step)", "health at detection"]
    body = []
    for v in victims:
        mine = {r["label"]: r for r in rows if r["victim"] == v}
        first = next(iter(mine.values()))
        cells = [v, _num(first["initial_health"], ".2f")]
        for lab in labels:
            r = mine.get(lab)
            if r is None:
                cells += ["-"] * 4
                continue
            cells += [_num(r["health_at_end"], ".2f"), "-" if r["visits"] is None else str(r["visits"]),
                      r["detected_by"] or "-", _num(r["health_at_detection"], ".2f")]
        body.append(cells)
    return _md_table(head, body)


def _cell(v) -> str:
    if v is None:
        return ""
    return repr(v) if isinstance(v, float) else str(v)


def _good_rows(d: Path, status: StudyStatus) -> list[dict[str, str]]:
    """results.csv rows of the finished runs, rebuilt from their folders, in plan order."""
    order = {n: k for k, n in enumerate(status.planned)}
    names = sorted(status.finished, key=lambda n: (order.get(n, len(order)), n))
    return [{c: _cell(v) for c, v in read_row(d, n, status.finished[n]).items() if c in RESULT_COLUMNS}
            for n in names]


def _status_md(status: StudyStatus) -> list[str]:
    """The run-status section at the top of report.md: planned vs finished, and what is not."""
    planned = len(status.planned)
    done = sum(n in status.finished for n in status.planned) if planned else len(status.finished)
    head = (f"Runs: {done} of {planned} planned runs finished." if planned
            else f"Runs: {done} finished (no plan found in study.json).")
    md = [head, ""]
    rows = []
    for n in status.missing:
        if n in status.damaged:
            rows.append([n, "damaged", status.damaged[n]])
        elif n in status.failed:
            rows.append([n, "failed", status.failed[n] or "-"])
        else:
            rows.append([n, "missing", "not run yet (run `saropt study ... --resume`)"])
    for n, why in status.damaged.items():
        if n not in status.planned:
            rows.append([n, "damaged", why])
    if rows:
        md += [f"**{len(rows)} run{'s are' if len(rows) != 1 else ' is'} not in this report** "
               "(failed, damaged or missing; the tables below cover the finished runs only):", ""]
        md += _md_table(["run", "status", "why"], [[a, b, c.replace("|", "/")] for a, b, c in rows])
    return md


def write_report(study_dir: str | Path, with_status: bool = False):
    """Write DIR/report/ (tables, figures, report.md); returns the path of report.md
    (and the :class:`~saropt.studies.results.StudyStatus` with ``with_status``)."""
    d = Path(study_dir)
    status = study_status(d)
    runs = agg.load_runs(d, _good_rows(d, status))
    info = _study_info(d)
    study_name = info.get("name", d.name)
    rep = d / REPORT_DIR
    rep.mkdir(exist_ok=True)
    groups = agg.group_runs(runs)
    colours = label_colours(groups)
    tables = {
        "certainty_over_time": agg.certainty_rows(groups),
        "rise_times": agg.rise_time_rows(groups),
        "victims": agg.victim_rows(groups),
        "detections": agg.detection_rows(groups),
        "detection_summary": agg.detection_summary_rows(groups),
        "decision_time": agg.decision_rows(groups),
        "conflicts": agg.conflict_rows(groups),
        "supervisor": agg.supervisor_rows(groups),
    }
    for name, rows in tables.items():
        agg.write_table(rep / f"{name}.csv", rows, agg.TABLES[name])

    scenarios = list(dict.fromkeys(g.scenario for g in groups))
    seeds = sorted({r.seed for r in runs})
    md = [f"# Study report: {study_name}", ""]
    md += _status_md(status)
    if info.get("description"):
        md += [info["description"], ""]
    md += [(f"{len(runs)} finished runs: scenarios {', '.join(scenarios)}; labels "
           f"{', '.join(dict.fromkeys(g.label for g in groups))}; seeds {_seed_text(seeds)}; "
           f"steps {', '.join(str(s) for s in sorted({r.metrics['steps'] for r in runs}))}."), "",
           ("Everything below is measured from the stored runs (`results.csv` and the run folders); "
           "the paper's numbers appear only in the claims table. Variances are sample variances "
           "(ddof = 1) across runs."), ""]
    claims: list[Claim] = []
    for scn in scenarios:
        sg = [g for g in groups if g.scenario == scn]
        case = is_case(study_name, scn, sg)
        md += _scenario_section(rep, scn, sg, colours, tables, case)
        if case:
            n = case_number(scn, study_name)
            rows = case_rows(scn, sg)
            agg.write_table(rep / f"case_detections_{scn}.csv", rows, CASE_COLUMNS)
            atomic_write_bytes(rep / f"case_paths_{scn}.png", case_paths_figure(scn, sg))
            md += [f"### Paths and detections ({scn})", "",
                   f"![paths](case_paths_{scn}.png)", "",
                   ("Detection table (like the paper's Table 6): health at the end of the run, number of "
                   "visits (a robot coming to share the victim's cell), detections as robot@step "
                   "(first one first), health at the first detection. In the paper a victim's "
                   "health stops changing once detected; here it does not (design.md), so compare "
                   "the paper's 'health state' with *health at detection* for detected victims. "
                   f"[`case_detections_{scn}.csv`](case_detections_{scn}.csv)"), ""]
            md += _case_md(rows)
            if n is not None:
                claims += case_claims(n, sg)
        else:
            claims += [Claim(f"{c.where} ({scn})" if len(scenarios) > 1 else c.where, c.paper,
                             c.measured, c.verdict) for c in general_claims(sg)]
    claim_rows = [{"where": c.where, "paper": c.paper, "measured": c.measured, "verdict": c.verdict}
                  for c in claims]
    agg.write_table(rep / "claims.csv", claim_rows, ("where", "paper", "measured", "verdict"))
    md += ["## The paper's claims and what this study measured", ""]
    if claims:
        md += [("The verdict is about the direction (which controller is better); a claim with a "
                "number agrees only if the measured one has the same sign and is within a factor 2 "
                "of it (else *direction only*). Short or few runs (`--steps`, `--seeds`) are not "
                "the paper's setting: read the verdicts with the run length above in mind."), ""]
        md += _md_table(["where", "paper says", "measured here", "verdict"],
                        [[c.where, c.paper, c.measured, f"**{c.verdict}**"] for c in claims])
    else:
        md += ["No claim of the paper applies to the controllers of this study.", ""]
    md += ["## Files", "", "Tables: " + ", ".join(f"[`{n}.csv`]({n}.csv)" for n in tables) +
           ", [`claims.csv`](claims.csv).", ""]
    path = rep / "report.md"
    atomic_write_bytes(path, "\n".join(md).encode())
    return (path, status) if with_status else path


def _seed_text(seeds: list[int]) -> str:
    if len(seeds) > 3 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}..{seeds[-1]}"
    return ", ".join(str(s) for s in seeds)


def _scenario_section(rep: Path, scn: str, sg: list[agg.Group], colours: dict[str, str],
                      tables: dict[str, list[dict]], case: bool) -> list[str]:
    def rows(name: str) -> list[dict]:
        return [r for r in tables[name] if r["scenario"] == scn]

    figs = {
        "certainty": certainty_figure(sg, colours, f"{scn}: total scan certainty"),
        "victims": victims_figure(sg, colours, f"{scn}: victim detection"),
        "decision_time": decision_figure(sg, colours, f"{scn}: decision time per step"),
        "conflicts": conflicts_figure(sg, colours, f"{scn}: search conflicts"),
    }
    for name, png in figs.items():
        atomic_write_bytes(rep / f"{name}_{scn}.png", png)
    md = [f"## Scenario {scn}" + (" (structured case)" if case else ""), "",
          "### Total scan certainty", "", f"![certainty](certainty_{scn}.png)", "",
          ("Rise times: steps for the *mean* certainty curve to reach each level; in brackets the "
          "mean over the runs that reached it and how many did."), ""]
    md += _rise_md(rows("rise_times"))
    md += ["### Victims", "", f"![victims](victims_{scn}.png)", ""]
    det = {r["label"]: r for r in rows("detection_summary")}
    md += _md_table(
        ["label", "runs", "found (mean, var)", "deceased (mean, var)", "detection step (mean, median)",
         "health at detection (mean, min)"],
        [[r["label"], str(r["runs"]), f"{_num(r['found_mean'], '.2f')}, {_num(r['found_var'], '.3g')}",
          f"{_num(r['deceased_mean'], '.2f')}, {_num(r['deceased_var'], '.3g')}",
          f"{_num(det[r['label']]['step_mean'])}, {_num(det[r['label']]['step_median'])}",
          f"{_num(det[r['label']]['health_mean'])}, {_num(det[r['label']]['health_min'])}"]
         for r in rows("victims")])
    md += ["### Decision time and conflicts", "", f"![decision time](decision_time_{scn}.png)",
           f"![conflicts](conflicts_{scn}.png)", ""]
    conf = {r["label"]: r for r in rows("conflicts")}
    md += _md_table(
        ["label", "mean decision time per step [s]", "conflict steps (mean, var)",
         "supervisor calls (mean)", "wall time per run [s]"],
        [[r["label"], _num(r["mean_decision_time_s"], ".4g"),
          f"{_num(conf[r['label']]['conflict_steps_mean'])}, {_num(conf[r['label']]['conflict_steps_var'], '.3g')}",
          _num(r["supervisor_calls_mean"]), _num(r["wall_time_s_mean"], ".3g")]
         for r in rows("decision_time")])
    sup = rows("supervisor")
    if sup:
        md += [("Supervisor calls (from metrics.json `solver_stats`): solve time per call, failures "
               "(the local paths stayed in force), mean gap where the backend reports a bound, "
               "mean gain of the objective over the warm start."), ""]
        md += _md_table(["label", "calls", "failures", "solve time mean / max [s]", "gap", "gain",
                         "statuses"],
                        [[r["label"], str(r["calls"]), f"{r['failures']} ({100 * r['failure_rate']:.1f} %)",
                          f"{_num(r['solve_time_mean_s'], '.3g')} / {_num(r['solve_time_max_s'], '.3g')}",
                          _num(r["gap_mean"], ".3g"), _num(r["gain_over_warm_mean"], ".3g"),
                          r["statuses"]] for r in sup])
    return md
