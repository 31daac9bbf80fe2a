"""``saropt report DIR``: the paper's tables and figures from a study's stored results.

Writes ``DIR/report/``: the CSV tables (``tables.yaml``), PNG figures per scenario (for a
structured case also its paths, detections and story), "What a better supervisor buys"
(:mod:`saropt.studies.supervisor_value`), the claims (:mod:`saropt.studies.claims`) and
``report.md`` (its texts: ``report.yaml``).  Nothing is simulated; only complete runs are
used, and the top of report.md lists every failed, damaged or missing one.  The claims are
judged one way (:func:`_judged`), from the tables the report writes, so a study whose run
folders are not kept has them judged again from its stored tables (:func:`rejudge`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from saropt.errors import InputError
from saropt.metrics import RISE_LEVELS
from saropt.output import MANIFEST_FILE, StagedFolder, atomic_write_bytes, write_manifest
from saropt.studies import aggregate as agg
from saropt.studies.cases import (CASE_COLUMNS, case_number, case_paths_figure, case_rows, is_case,
                                  story_keys, story_rows, table6_rows)
from saropt.studies.claims import (across_md, all_claims, claims_data, claims_md, glance_md,
                                   write_claim_tables)
from saropt.studies.deviations import deviations_markdown
from saropt.studies.figures import BAND_CAPTION, label_colours, scenario_figures
from saropt.studies.markdown import md_table, number, section, table
from saropt.studies.offline import OFFLINE_DIR
from saropt.studies.outcomes import Scene, add_ranks, fold_faults, scenes_from_tables
from saropt.studies.results import (RESULT_COLUMNS, StudyStatus, cell, read_results, read_row,
                                    study_status)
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


def _good_rows(d: Path, status: StudyStatus) -> list[dict[str, str]]:
    """results.csv rows of the finished runs, rebuilt from their folders, in plan order
    (without a plan in study.json: in results.csv's order)."""
    listed = status.planned or [r.get("run_dir", "") for r in read_results(d)]
    order = {n: k for k, n in enumerate(listed)}
    names = sorted(status.finished, key=lambda n: (order.get(n, len(order)), n))
    return [{c: cell(v) for c, v in read_row(d, n, status.finished[n]).items() if c in RESULT_COLUMNS}
            for n in names]


def _status_md(status: StudyStatus) -> list[str]:
    """The run-status section at the top of report.md: planned vs finished, and what is not."""
    planned = len(status.planned)
    done = sum(n in status.finished for n in status.planned) if planned else len(status.finished)
    md = [f"Runs: {done} of {planned} planned runs finished." if planned
          else f"Runs: {done} finished (no plan found in study.json).", ""]
    rows = []
    for n in status.missing:
        if n in status.damaged:
            rows.append((n, "damaged", status.damaged[n]))
        elif n in status.failed:
            rows.append((n, "failed", status.failed[n] or "-"))
        else:
            rows.append((n, "missing", "not run yet (run `saropt study ... --resume`)"))
    rows += [(n, "damaged", why) for n, why in status.damaged.items() if n not in status.planned]
    if rows:
        md += [f"**{len(rows)} run{'s are' if len(rows) != 1 else ' is'} not in this report** "
               "(failed, damaged or missing; the tables below cover the finished runs only):", ""]
        md += table("status", [{"run": a, "status": b, "why": c.replace("|", "/")}
                               for a, b, c in rows])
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
    tables = agg.table_rows(groups)
    for name, rows in tables.items():
        agg.write_table(rep / f"{name}.csv", rows, agg.TABLES[name])
    head = [f"# Study report: {study_name}", "", *_status_md(status)]
    if info.get("description"):
        head += [info["description"], ""]
    head += section("summary", runs=len(runs), scenarios=_joined(g.scenario for g in groups),
                    labels=_joined(g.label for g in groups),
                    seeds=_seed_text(sorted({r.seed for r in runs})),
                    steps=_joined(str(s) for s in sorted({r.metrics["steps"] for r in runs})),
                    profiles=_joined(g.profile for g in groups))
    md = _scenarios_md(rep, study_name, groups, tables, info.get("borrow") or {})
    value_csvs: list[str] = []
    if info.get("offline") or (d / OFFLINE_DIR).exists():
        md_value, value_csvs = _value_section(d, rep, groups, info)
        md += md_value
    data: dict[str, dict] = {}
    for g in groups:
        data.setdefault(g.scenario, g.runs[0].scenario_data)
    top, tail = _judged(d, rep, info, good, data)
    files = [*(f"{n}.csv" for n in tables), "claims.csv", "comparisons.csv", "outcomes.csv",
             *value_csvs]
    md += [*tail, "## Files", "", "Tables: " + ", ".join(f"[`{n}`]({n})" for n in files) + ".", ""]
    path = rep / "report.md"
    atomic_write_bytes(path, "\n".join(head + top + md).encode())
    return path


def _joined(items) -> str:
    """The distinct ``items`` in order, comma-separated."""
    return ", ".join(dict.fromkeys(items))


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


def _scenarios_md(rep: Path, study_name: str, groups: list[agg.Group],
                  tables: dict[str, list[dict]], borrow: dict[str, str]) -> list[str]:
    """Every scenario's section of report.md (figures, tables, case paths and stories, the
    tables written into ``rep``)."""
    colours = label_colours(groups)
    by_scn: dict[str, list[agg.Group]] = {}
    for g in groups:
        by_scn.setdefault(g.scenario, []).append(g)
    md: list[str] = []
    for scn, sg in by_scn.items():
        case = is_case(study_name, scn, sg)
        md += _scenario_section(rep, scn, sg, colours, tables, case)
        own = {g.controller for g in sg}
        lent = [g for g in by_scn.get(borrow.get(scn, ""), []) if g.controller not in own]
        if lent:
            md += section("borrowed", labels=", ".join(g.label for g in lent), source=borrow[scn])
        if case:
            n = case_number(scn, study_name)
            md += _case_paths_md(rep, scn, sg)
            if n is not None:
                md += _story_md(rep, scn, n, sg + lent)
        else:
            md += _table4_md(sg + lent)
    return md


def _scenario_section(rep: Path, scn: str, sg: list[agg.Group], colours: dict[str, str],
                      tables: dict[str, list[dict]], case: bool) -> list[str]:
    """A scenario's figures (written into ``rep``) and its tables of ``tables``."""
    mine = {name: [r for r in rows if r["scenario"] == scn] for name, rows in tables.items()}
    for name, png in scenario_figures(sg, colours, scn).items():
        atomic_write_bytes(rep / f"{name}_{scn}.png", png)
    det = {r["label"]: r for r in mine["detection_summary"]}
    conf = {r["label"]: r for r in mine["conflicts"]}
    rows = {"rise_times": mine["rise_times"],
            "victims": [dict(r, det=det[r["label"]]) for r in mine["victims"]],
            "decision_time": [dict(r, conf=conf[r["label"]]) for r in mine["decision_time"]],
            "supervisor": [dict(r, failure_percent=100 * r["failure_rate"])
                           for r in mine["supervisor"]]}
    md = section("scenario", rows, scn=scn, case=" (structured case)" if case else "",
                 band=BAND_CAPTION)
    return md + (section("supervisor", rows) if rows["supervisor"] else [])


def _case_paths_md(rep: Path, scn: str, sg: list[agg.Group]) -> list[str]:
    """The case's paths figure and its detection table (like the paper's Table 6)."""
    rows = case_rows(scn, sg)
    agg.write_table(rep / f"case_detections_{scn}.csv", rows, CASE_COLUMNS)
    atomic_write_bytes(rep / f"case_paths_{scn}.png", case_paths_figure(scn, sg))
    labels = list(dict.fromkeys(r["label"] for r in rows))
    head = ["victim", "initial health"]
    for lab in labels:
        head += [f"{lab}: health at end", "visits", "detected (step)", "health at detection"]
    body = []
    for v in dict.fromkeys(r["victim"] for r in rows):
        mine = {r["label"]: r for r in rows if r["victim"] == v}
        cells = [v, number(next(iter(mine.values()))["initial_health"], ".2f")]
        for lab in labels:
            r = mine.get(lab, {})
            cells += [number(r.get("health_at_end"), ".2f"), number(r.get("visits"), ""),
                      r.get("detected_by") or "-", number(r.get("health_at_detection"), ".2f")]
        body.append(cells)
    return section("case_paths", scn=scn) + md_table(head, body)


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
    dcol = agg.decision_column(groups)
    rows = []
    for ctrl, paper in t4.items():
        g = by.get(ctrl)
        if g is None:
            continue
        mean_curve = g.curve().mean(axis=0)
        row = {"controller": ctrl, "paper_time": t5[ctrl], "time": np.nanmean(g.values(dcol))}
        for lvl, p in zip(RISE_LEVELS, paper):
            t = g.values(f"r{lvl}")
            reached = t[np.isfinite(t)]
            row |= {f"paper{lvl}": p, f"curve{lvl}": agg.rise_of_curve(mean_curve, lvl),
                    f"median{lvl}": np.median(reached) if len(reached) else None,
                    f"reached{lvl}": len(reached), "runs": len(t)}
        rows.append(row)
    clock = "CPU seconds" if dcol == "mean_decision_cpu_s" else "wall-clock seconds"
    return section("table4", {"table4": rows}, clock=clock)


def _story_md(rep: Path, scn: str, case: int, sg: list[agg.Group]) -> list[str]:
    """The paper's story of a case seed by seed (and Table 6 beside case 5's runs)."""
    rows = story_rows(scn, case, sg)
    elements = (claims_data("cases")["cases"].get(case) or {}).get("stories", [])
    if not rows:
        return []
    cols = ("scenario", "label", "seed", *story_keys(case), *story_keys(case, "pairs"), "narrative")
    agg.write_table(rep / f"case_stories_{scn}.csv", rows, cols)
    body = []
    for e in elements:
        line = {"text": e["text"]}
        for lab in ("selfish", "cooperative"):
            mine = [r for r in rows if r["label"] == lab]
            paper = e.get(lab)
            said = "yes" if paper else "no" if paper is not None else "not said"
            line[lab] = f"{sum(r[e['key']] for r in mine)}/{len(mine)} (paper: {said})"
        body.append(line)
    first = min({r["seed"] for r in rows})
    out = section("story", {"story": body}, scn=scn, seed=first)
    out += [f"- {r['label']}: {r['narrative']}" for r in rows if r["seed"] == first] + [""]
    if case == 5:
        t6 = table6_rows(sg)
        agg.write_table(rep / f"table6_{scn}.csv", t6, tuple(t6[0]) if t6 else ("label",))
        shown = [dict(r, matches="yes" if r["health_matches"] else
                      ("no" if r["story_matches"] else "story differs"))
                 for r in t6 if r["seed"] == first]
        out += section("table6", {"table6": shown}, scn=scn, seed=first)
    return out


def _seed_text(seeds: list[int]) -> str:
    if len(seeds) > 3 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}..{seeds[-1]}"
    return ", ".join(str(s) for s in seeds)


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
    top, tail = _judged(d, rep, info, read_results(d), _scenario_data(d, info))
    old = (rep / "report.md").read_text(encoding="utf-8")
    head = old[:old.index(RULE_MARK)] if RULE_MARK in old else old[:old.find(SCENARIO_MARK) + 1]
    body = old[old.index(SCENARIO_MARK) + 1:old.index(CLAIMS_MARK) + 1] if (
        SCENARIO_MARK in old and CLAIMS_MARK in old) else ""
    body = _with_measures(d, rep, body)
    md = [head.rstrip("\n"), "", *top, *section("not_kept"), body.rstrip("\n"), "", *tail]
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
