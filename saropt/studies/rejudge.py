"""Judge the claims again from a study's stored tables, when its run folders are not kept.

A committed study result holds results.csv, study.json and the report's tables
(detections.csv, certainty_over_time.csv, case_stories_<scenario>.csv), not the raw run
folders.  :func:`rejudge` rebuilds the per-seed outcomes from these tables
(:func:`saropt.studies.outcomes.scenes_from_tables`), judges the claims by the current
rule and rewrites claims.csv, comparisons.csv, outcomes.csv and report.md; the
report's scenario sections (figures and descriptive tables, which only the run folders
could change) are kept as written, but for the performance profiles and measures of a
stored offline comparison, rendered again from ``offline/compare.csv``.  The scenario files (faults, profile, the health
freeze) come from the study file named in study.json, where it is found.
"""

from __future__ import annotations

import csv
from pathlib import Path

from saropt.errors import InputError
from saropt.output import atomic_write_bytes
from saropt.studies.cases import case_number
from saropt.studies.outcomes import Scene, fold_faults, scenes_from_tables
from saropt.studies.spec import load_study

__all__ = ["rejudge", "stored_report"]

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


def scenes_of(d: Path, rep: Path, info: dict) -> dict[str, Scene]:
    """The study's scenes from its tables, a faulty cooperative-only scenario folded into
    its intact counterpart as ``cooperative_faults`` (as the full report does)."""
    with open(d / "results.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    data = _scenario_data(d, info)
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
    from saropt.studies.offline import OFFLINE_DIR

    fresh = measures_report(d / OFFLINE_DIR / "compare.csv", rep)
    if not fresh:
        return body
    kept = body[:body.index(MEASURES_MARK)] if MEASURES_MARK in body else body
    return kept.rstrip("\n") + "\n\n" + "\n".join(fresh)


def rejudge(d: Path, info: dict) -> Path:
    """Rewrite the claims of the stored report of ``d`` (see the module docstring)."""
    from saropt.studies.claim_tables import (
        across_md,
        all_claims,
        claims_md,
        glance_md,
        write_claim_tables,
    )
    from saropt.studies.deviations import deviations_markdown
    from saropt.studies.outcomes import add_ranks
    from saropt.studies.stats import RULE

    rep = stored_report(d)
    if rep is None:
        raise InputError(f"{d}: no run folders and no stored report tables to judge")
    scenes = scenes_of(d, rep, info)
    for sc in scenes.values():
        add_ranks(sc.values)
    claims, general = all_claims(scenes)
    write_claim_tables(rep, claims, scenes.values())
    old = (rep / "report.md").read_text(encoding="utf-8")
    head = old[:old.index(RULE_MARK)] if RULE_MARK in old else old[:old.find(SCENARIO_MARK) + 1]
    body = old[old.index(SCENARIO_MARK) + 1:old.index(CLAIMS_MARK) + 1] if (
        SCENARIO_MARK in old and CLAIMS_MARK in old) else ""
    body = _with_measures(d, rep, body)
    seeds = sorted({s for sc in scenes.values() for rows in sc.values.values() for s in rows})
    note = [("*The run folders of this study are not kept: the claims below were judged again from "
             "the stored tables (results.csv, detections.csv, certainty_over_time.csv, the "
             "case_stories CSVs) by the rule above; the scenario sections are those written from "
             "the run folders.*"), ""]
    md = [head.rstrip("\n"), "", RULE, "", *glance_md(claims, seeds), *note, body.rstrip("\n"), ""]
    md += claims_md(claims, scenes)
    md += across_md(general)
    md += deviations_markdown(list(dict.fromkeys(sc.profile for sc in scenes.values())))
    files = old[old.index("\n## Files"):] if "\n## Files" in old else ""
    if "outcomes.csv" not in files:
        files = files.replace(", [`comparisons.csv`](comparisons.csv)",
                              ", [`comparisons.csv`](comparisons.csv), "
                              "[`outcomes.csv`](outcomes.csv)", 1)
    text = "\n".join(md) + files
    path = rep / "report.md"
    atomic_write_bytes(path, text.encode())
    return path
