"""``saropt report DIR``: the paper's tables and figures from a study's stored results.

Writes ``DIR/report/``: one CSV per table (:data:`saropt.studies.aggregate.TABLES`), PNG
figures per scenario (for structured cases also the robots' paths, detections and the
paper's story seed by seed), "What a better supervisor buys" for a study with an offline
comparison (:mod:`saropt.studies.supervisor_value`), the claims
(:mod:`saropt.studies.claims`) and ``report.md`` tying them together.  Nothing is simulated.
A variant that ``borrow``-s an earlier scenario's runs of other controllers is judged with
them; a cooperative-only scenario with ``faults`` against its intact twin.  Only complete,
plausible runs are used; the top of report.md lists every failed, damaged or missing run.

The claims are judged one way (:func:`_judged`): from the tables the report writes
(results.csv, detections.csv, certainty_over_time.csv, the case_stories CSVs), never from
the run folders, so a fresh report carries the tables' precision.  A study whose run
folders are not kept (a committed result) has its claims judged again from those stored
tables (:func:`rejudge`) by the same code; its scenario sections are kept as written.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.metrics import RISE_LEVELS
from saropt.output import MANIFEST_FILE, StagedFolder, atomic_write_bytes, write_manifest
from saropt.studies import aggregate as agg
from saropt.studies.cases import (CASE_COLUMNS, case_number, case_paths_figure, case_rows, is_case,
                                  pair_keys, story_keys, story_rows, table6_rows)
from saropt.studies.claims import (across_md, all_claims, claims_data, claims_md, glance_md,
                                   write_claim_tables)
from saropt.studies.deviations import deviations_markdown
from saropt.studies.figures import BAND_CAPTION, label_colours, scenario_figures
from saropt.studies.offline import OFFLINE_DIR
from saropt.studies.outcomes import Scene, add_ranks, fold_faults, scenes_from_tables
from saropt.studies.results import RESULT_COLUMNS, StudyStatus, cell, read_row, study_status
from saropt.studies.spec import load_study
from saropt.studies.stats import RULE
from saropt.studies.supervisor_value import VALUE_COLUMNS, value_figure, value_markdown, value_tables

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


_num = agg.md_number
_md_table = agg.md_table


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


def _good_rows(d: Path, status: StudyStatus) -> list[dict[str, str]]:
    """results.csv rows of the finished runs, rebuilt from their folders, in plan order
    (without a plan in study.json: in results.csv's order)."""
    listed = status.planned or [r.get("run_dir", "") for r in agg.read_results(d)]
    order = {n: k for k, n in enumerate(listed)}
    names = sorted(status.finished, key=lambda n: (order.get(n, len(order)), n))
    return [{c: cell(v) for c, v in read_row(d, n, status.finished[n]).items() if c in RESULT_COLUMNS}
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
    """Write DIR/report/ (tables, figures, report.md) all or nothing: into a temporary
    sibling, renamed into place when complete (an old report is replaced whole; one that
    appeared meanwhile is kept, :class:`~saropt.output.TargetAppeared`).  A study whose run
    folders are not kept has its stored report's claims judged again in place, file by
    file (:func:`rejudge`).  Returns the path of report.md (and the
    :class:`~saropt.studies.results.StudyStatus` with ``with_status``)."""
    d = Path(study_dir)
    status = study_status(d)
    info = _study_info(d)
    if not status.finished and (d / "results.csv").is_file() and stored_report(d) is not None:
        path = rejudge(d, info)
        return (path, status) if with_status else path
    final = d / REPORT_DIR
    if final.exists() and (final.is_symlink() or not final.is_dir()):
        raise InputError(f"{final}: is not a folder saropt wrote; move it away")
    with StagedFolder(final, replace=final.is_dir(), flag="report") as stage:
        path = _write_report(d, stage.path, status, info)
        stage.commit()
    path = final / path.name
    return (path, status) if with_status else path


def _write_report(d: Path, rep: Path, status: StudyStatus, info: dict) -> Path:
    """Write the report of the study ``d`` into the folder ``rep``; returns report.md."""
    good = _good_rows(d, status)
    runs = agg.load_runs(d, good)
    study_name = info.get("name", d.name)
    groups = agg.group_runs(runs)
    colours = label_colours(groups)
    tables = agg.table_rows(groups)
    for name, rows in tables.items():
        agg.write_table(rep / f"{name}.csv", rows, agg.TABLES[name])

    scenarios = list(dict.fromkeys(g.scenario for g in groups))
    seeds = sorted({r.seed for r in runs})
    head = [f"# Study report: {study_name}", ""]
    head += _status_md(status)
    if info.get("description"):
        head += [info["description"], ""]
    profiles_used = ", ".join(dict.fromkeys(g.profile for g in groups))
    head += [(f"{len(runs)} finished runs: scenarios {', '.join(scenarios)}; labels "
           f"{', '.join(dict.fromkeys(g.label for g in groups))}; seeds {_seed_text(seeds)}; "
           f"steps {', '.join(str(s) for s in sorted({r.metrics['steps'] for r in runs}))}; "
           f"profile {profiles_used}."), "",
           ("Everything below is measured from the stored runs (`results.csv` and the run folders); "
           "the paper's numbers appear only in the Table 4/5 comparison and the claims table. "
           "Variances are sample variances (ddof = 1) across runs."), ""]
    md = _scenarios_md(rep, study_name, groups, colours, tables, info.get("borrow") or {})
    value_csvs: list[str] = []
    if info.get("offline") or (d / OFFLINE_DIR).exists():
        md_value, value_csvs = _value_section(d, rep, groups, info)
        md += md_value
    data: dict[str, dict] = {}
    for g in groups:
        data.setdefault(g.scenario, g.runs[0].scenario_data)
    top, tail = _judged(d, rep, info, good, data)
    head += top
    md += tail
    md += ["## Files", "", "Tables: " + ", ".join(f"[`{n}.csv`]({n}.csv)" for n in tables) +
           ", [`claims.csv`](claims.csv), [`comparisons.csv`](comparisons.csv), "
           "[`outcomes.csv`](outcomes.csv)" +
           "".join(f", [`{n}`]({n})" for n in value_csvs) + ".", ""]
    path = rep / "report.md"
    atomic_write_bytes(path, "\n".join(head + md).encode())
    return path


def _judged(d: Path, rep: Path, info: dict, rows: list[dict[str, str]],
            data: dict[str, dict]) -> tuple[list[str], list[str]]:
    """The one judging of a study's claims: from the tables of the report folder ``rep``
    (:func:`scenes_of`; ``rows``: the results.csv rows, ``data``: scenario -> its mapping),
    writing the claim tables there.  Returns the markdown at the top of report.md (the rule,
    verdicts at a glance) and at its end (claims, across scenarios, deviations)."""
    scenes = scenes_of(d, rep, info, rows, data)
    for sc in scenes.values():
        add_ranks(sc.values)
    seeds = sorted({s for sc in scenes.values() for runs in sc.values.values() for s in runs})
    profiles = list(dict.fromkeys(sc.profile for sc in scenes.values()))
    claims, general = all_claims(scenes)
    write_claim_tables(rep, claims, scenes.values())
    return ([RULE, "", *glance_md(claims, seeds)],
            [*claims_md(claims, scenes), *across_md(general), *deviations_markdown(profiles)])


def _scenarios_md(rep: Path, study_name: str, groups: list[agg.Group], colours: dict[str, str],
                  tables: dict[str, list[dict]], borrow: dict[str, str]) -> list[str]:
    """Every scenario's section of report.md (figures, tables, case paths and stories, the
    tables written into ``rep``)."""
    scenarios = list(dict.fromkeys(g.scenario for g in groups))
    md: list[str] = []
    by_scn = {scn: [g for g in groups if g.scenario == scn] for scn in scenarios}
    for scn in scenarios:
        sg = by_scn[scn]
        case = is_case(study_name, scn, sg)
        md += _scenario_section(rep, scn, sg, colours, tables, case)
        own = {g.controller for g in sg}
        lent = [g for g in by_scn.get(borrow.get(scn, ""), []) if g.controller not in own]
        if lent:
            md += [(f"Runs of {', '.join(g.label for g in lent)} are those of scenario "
                    f"`{borrow[scn]}` (this variant does not change them)."), ""]
        if case:
            n = case_number(scn, study_name)
            md += _case_paths_md(rep, scn, sg)
            if n is not None:
                md += _story_md(rep, scn, n, sg + lent)
        else:
            md += _table4_md(sg + lent)
    return md


def _case_paths_md(rep: Path, scn: str, sg: list[agg.Group]) -> list[str]:
    rows = case_rows(scn, sg)
    agg.write_table(rep / f"case_detections_{scn}.csv", rows, CASE_COLUMNS)
    atomic_write_bytes(rep / f"case_paths_{scn}.png", case_paths_figure(scn, sg))
    return [f"### Paths and detections ({scn})", "", f"![paths](case_paths_{scn}.png)", "",
            ("Detection table (like the paper's Table 6) for the smallest seed: health at the end "
             "of the run, number of visits (a robot coming to share the victim's cell), "
             "detections as robot@step (first one first), health at the first detection. With "
             "the health frozen at detection (the default) the health at the end of a detected "
             "victim is its health at detection, as in the paper's Table 6. "
             f"[`case_detections_{scn}.csv`](case_detections_{scn}.csv)"), "",
            *_case_md(rows)]


def _value_section(d: Path, rep: Path, groups: list[agg.Group], info: dict) -> tuple[list[str], list[str]]:
    """"What a better supervisor buys" (:mod:`saropt.studies.supervisor_value`): its markdown,
    and the CSV files written (one per table), plus ``supervisor_value.png``."""
    tables = value_tables(d, groups, info)
    names = {scn: f"supervisor_value_{scn}.csv" for scn in tables}
    for scn, rows in tables.items():
        agg.write_table(rep / names[scn], rows, VALUE_COLUMNS)
    png = value_figure(tables)
    figure = None
    if png is not None:
        figure = "supervisor_value.png"
        atomic_write_bytes(rep / figure, png)
    from saropt.compare import measures_report

    md = value_markdown(tables, info, d, names, figure)
    md += measures_report(d / OFFLINE_DIR / "compare.csv", rep)  # the optimisation field's measures
    return md, list(names.values())


def _table4_md(groups: list[agg.Group]) -> list[str]:
    """Table 4 side by side: the paper's steps and the measured ones, every controller and level."""
    by = {g.controller: g for g in groups}
    t4, t5 = claims_data("general")["table4"]["steps"], claims_data("general")["table5"]
    if not set(by) & set(t4):
        return []
    head = ["controller"] + [f"{lvl} %: paper / mean curve / median (reached)" for lvl in RISE_LEVELS]
    head += ["decision time [s]: paper / here"]
    dcol = agg.decision_column(groups)
    body = []
    for ctrl, paper in t4.items():
        g = by.get(ctrl)
        if g is None:
            continue
        mean_curve = g.curve().mean(axis=0)
        cells = [ctrl]
        for j, lvl in enumerate(RISE_LEVELS):
            t = g.values(f"r{lvl}")
            reached = t[np.isfinite(t)]
            curve = agg.rise_of_curve(mean_curve, lvl)
            med = f"{np.median(reached):.0f}" if len(reached) else "-"
            cells.append(f"{'-' if paper[j] is None else paper[j]} / {_num(curve, 'd')} / {med} "
                         f"({len(reached)}/{len(t)})")
        cells.append(f"{t5[ctrl]:.1f} / {np.nanmean(g.values(dcol)):.3g}")
        body.append(cells)
    return ["### Table 4 and Table 5 beside the paper", "",
            ("Steps to reach each level of total scan certainty: the paper's Table 4, the step at "
             "which the mean curve over the runs reaches it, and the median over the runs that "
             "reached it (how many of all did). '-': not within the run. Decision times: Table 5 "
             "(MATLAB, the authors' PC) and the mean here (this machine, "
             + ("CPU seconds" if dcol == "mean_decision_cpu_s" else "wall-clock seconds")
             + "; only ratios compare)."), ""
            ] + _md_table(head, body)


def _story_md(rep: Path, scn: str, case: int, sg: list[agg.Group]) -> list[str]:
    rows = story_rows(scn, case, sg)
    elements = (claims_data("cases")["cases"].get(case) or {}).get("stories", [])
    if not rows:
        return []
    cols = ("scenario", "label", "seed", *story_keys(case), *pair_keys(case), "narrative")
    agg.write_table(rep / f"case_stories_{scn}.csv", rows, cols)
    out = [f"### The paper's story, seed by seed ({scn})", "",
           ("Each statement of the paper's narrative checked in every run: in how many seeds it "
            "holds per controller, beside what the paper says (the claims table judges the share "
            "with its Wilson interval). Per seed: "
            f"[`case_stories_{scn}.csv`](case_stories_{scn}.csv)."),
           ""]
    body = []
    for e in elements:
        cells = [e["text"]]
        for lab in ("selfish", "cooperative"):
            mine = [r for r in rows if r["label"] == lab]
            k = sum(r[e["key"]] for r in mine)
            paper = e.get(lab)
            said = "yes" if paper else "no" if paper is not None else "not said"
            cells.append(f"{k}/{len(mine)} (paper: {said})")
        body.append(cells)
    out += _md_table(["statement", "selfish", "cooperative"], body)
    first = min({r["seed"] for r in rows})
    out += [f"Narrative of seed {first}:", ""]
    out += [f"- {r['label']}: {r['narrative']}" for r in rows if r["seed"] == first] + [""]
    if case == 5:
        t6 = table6_rows(sg)
        agg.write_table(rep / f"table6_{scn}.csv", t6, tuple(t6[0]) if t6 else ("label",))
        body = [[r["label"], str(r["seed"]), r["victim"], f"{r['paper_health']:.2f} / {r['health']:.2f}",
                 f"{r['paper_visits']} / {r['visits']}",
                 f"{'-' if r['paper_detection_step'] is None else r['paper_detection_step']} / "
                 f"{'-' if r['detection_step'] is None else r['detection_step']}",
                 "yes" if r["health_matches"] else ("no" if r["story_matches"] else "story differs")]
                for r in t6 if r["seed"] == first]
        out += [f"Table 6 beside seed {first} (paper / here); the health is compared where the "
                f"detection step (or no detection) is the paper's. All seeds: "
                f"[`table6_{scn}.csv`](table6_{scn}.csv).", ""]
        out += _md_table(["controller", "seed", "victim", "health state", "visits", "detection step",
                          "health matches"], body)
    return out


def _seed_text(seeds: list[int]) -> str:
    if len(seeds) > 3 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}..{seeds[-1]}"
    return ", ".join(str(s) for s in seeds)


def _scenario_section(rep: Path, scn: str, sg: list[agg.Group], colours: dict[str, str],
                      tables: dict[str, list[dict]], case: bool) -> list[str]:
    def rows(name: str) -> list[dict]:
        return [r for r in tables[name] if r["scenario"] == scn]

    figs = scenario_figures(sg, colours, scn)
    for name, png in figs.items():
        atomic_write_bytes(rep / f"{name}_{scn}.png", png)
    md = [f"## Scenario {scn}" + (" (structured case)" if case else ""), "",
          "### Total scan certainty", "", f"![certainty](certainty_{scn}.png)", "",
          f"*Figure: total scan certainty over time; {BAND_CAPTION}.*", "",
          ("Rise times: steps for the *mean* certainty curve to reach each level; in brackets the "
          "mean over the runs that reached it and how many did."), ""]
    md += _rise_md(rows("rise_times"))
    md += ["### Victims", "", f"![victims](victims_{scn}.png)", "",
           (f"*Figure: (a) victims found and (b) victims deceased over time ({BAND_CAPTION}); (c) the "
            "step of each victim's first detection and (d) its health then, one point per detected "
            "victim over all runs (box from 3 points of more than one run).*"), "",
           ("Found alive / found dead: health above 0 / equal to 0 at the first detection; deceased "
            "before found: found dead, or died and never found (with the health frozen at detection, "
            "the default, this is everyone deceased at the end)."), ""]
    det = {r["label"]: r for r in rows("detection_summary")}
    md += _md_table(
        ["label", "runs", "found (mean, var)", "found alive / dead (mean)", "deceased (mean, var)",
         "deceased before found (mean)", "detection step (mean, median)",
         "health at detection (mean, min)"],
        [[r["label"], str(r["runs"]), f"{_num(r['found_mean'], '.2f')}, {_num(r['found_var'], '.3g')}",
          f"{_num(r['found_alive_mean'], '.2f')} / {_num(r['found_dead_mean'], '.2f')}",
          f"{_num(r['deceased_mean'], '.2f')}, {_num(r['deceased_var'], '.3g')}",
          _num(r["deceased_before_found_mean"], ".2f"),
          f"{_num(det[r['label']]['step_mean'])}, {_num(det[r['label']]['step_median'])}",
          f"{_num(det[r['label']]['health_mean'])}, {_num(det[r['label']]['health_min'])}"]
         for r in rows("victims")])
    md += ["### Decision time and conflicts", "", f"![decision time](decision_time_{scn}.png)",
           f"![conflicts](conflicts_{scn}.png)", "",
           ("*Figures: mean decision time per step (CPU seconds where every run recorded them; "
            "bar: mean over the runs, points: the runs, log "
            "scale); steps with a search conflict per run (points: the runs, box from 3 runs, red "
            "line: mean).*"), ""]
    conf = {r["label"]: r for r in rows("conflicts")}
    md += _md_table(
        ["label", "mean decision time per step [s]", "CPU [s]", "conflict steps (mean, var)",
         "supervisor calls (mean)", "wall time per run [s]"],
        [[r["label"], _num(r["mean_decision_time_s"], ".4g"), _num(r["mean_decision_cpu_s"], ".4g"),
          f"{_num(conf[r['label']]['conflict_steps_mean'])}, "
          f"{_num(conf[r['label']]['conflict_steps_var'], '.3g')}",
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


# --- judged again from the stored tables ---------------------------------------------------

SCENARIO_MARK = "\n## Scenario "
CLAIMS_MARK = "\n## The paper's claims"
RULE_MARK = "**How the verdicts are given"


def stored_report(d: Path) -> Path | None:
    """The folder holding the stored report of study output ``d`` (``d/report`` or ``d``)."""
    for folder in (d / "report", d):
        if (folder / "report.md").is_file() and (folder / "detections.csv").is_file():
            return folder
    return None


def _scenario_data(d: Path, info: dict) -> dict[str, dict]:
    src = info.get("source")
    for base in (Path.cwd(), *d.resolve().parents):
        if src and (base / src).is_file():
            try:
                return {name: data for name, _, data in load_study(base / src).scenarios}
            except InputError:
                return {}
    return {}


def scenes_of(d: Path, rep: Path, info: dict, rows: list[dict[str, str]],
              data: dict[str, dict]) -> dict[str, Scene]:
    """The scenes the claims of study ``d`` are judged on, from its tables: the results.csv
    ``rows`` and the report tables in ``rep`` (:func:`~saropt.studies.outcomes.scenes_from_tables`);
    ``data``: scenario -> its mapping (health freezing, profile, faults).  A ``borrow``-ing
    variant gets the lent controllers' values; a faulty cooperative-only scenario is folded
    into its intact counterpart as ``cooperative_faults``."""
    names = list(dict.fromkeys(r["scenario"] for r in rows))
    cases = {n: case_number(n, str(info.get("name", d.name))) for n in names}
    freezes = {n: (data.get(n, {}).get("victims", {}) or {}).get("health_freezes_on_detection", True)
               is not False for n in names}
    profiles = {n: str(data.get(n, {}).get("profile", "saropt")) for n in names}
    scenes = scenes_from_tables(d, rep, rows, cases, freezes, profiles)
    borrow = info.get("borrow") or {}
    for n, src in borrow.items():
        if n in scenes and src in scenes:
            lent = {c: {s: dict(row) for s, row in v.items()}  # a copy: ranks are per scene
                    for c, v in scenes[src].values.items() if c not in scenes[n].values}
            scenes[n].values.update(lent)
    fold_faults(scenes, {n: data.get(n, {}) for n in names})
    return scenes


MEASURES_MARK = "### Performance profiles and shifted geometric means"


def _with_measures(d: Path, rep: Path, body: str) -> str:
    """The kept scenario sections with the performance measures of the stored offline
    comparison (``offline/compare.csv``) at their end, rendered again from that table."""
    from saropt.compare import measures_report

    fresh = measures_report(d / OFFLINE_DIR / "compare.csv", rep)
    if not fresh:
        return body
    kept = body[:body.index(MEASURES_MARK)] if MEASURES_MARK in body else body
    return kept.rstrip("\n") + "\n\n" + "\n".join(fresh)


def rejudge(d: Path, info: dict) -> Path:
    """Rewrite the claims of the stored report of ``d`` (see the module docstring)."""
    rep = stored_report(d)
    if rep is None:
        raise InputError(f"{d}: no run folders and no stored report tables to judge")
    with open(d / "results.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    top, tail = _judged(d, rep, info, rows, _scenario_data(d, info))
    old = (rep / "report.md").read_text(encoding="utf-8")
    head = old[:old.index(RULE_MARK)] if RULE_MARK in old else old[:old.find(SCENARIO_MARK) + 1]
    body = old[old.index(SCENARIO_MARK) + 1:old.index(CLAIMS_MARK) + 1] if (
        SCENARIO_MARK in old and CLAIMS_MARK in old) else ""
    body = _with_measures(d, rep, body)
    note = [("*The run folders of this study are not kept: the claims below were judged again from "
             "the stored tables (results.csv, detections.csv, certainty_over_time.csv, the "
             "case_stories CSVs) by the rule above; the scenario sections are those written from "
             "the run folders.*"), ""]
    md = [head.rstrip("\n"), "", *top, *note, body.rstrip("\n"), "", *tail]
    files = old[old.index("\n## Files"):] if "\n## Files" in old else ""
    if "outcomes.csv" not in files:
        files = files.replace(", [`comparisons.csv`](comparisons.csv)",
                              ", [`comparisons.csv`](comparisons.csv), "
                              "[`outcomes.csv`](outcomes.csv)", 1)
    text = "\n".join(md) + files
    path = rep / "report.md"
    atomic_write_bytes(path, text.encode())
    if (rep / MANIFEST_FILE).is_file():
        write_manifest(rep)  # the folder's checksums, of the files as they now are
    return path
