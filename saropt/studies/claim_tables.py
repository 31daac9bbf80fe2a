"""The claims part of a report: ``claims.csv``, ``comparisons.csv``, ``outcomes.csv`` and its
markdown (verdicts at a glance, the claims table with its test families, the claims
across scenarios), from the scenes the claims are judged on; the same for a report
written from the run folders and one judged again from stored tables."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from saropt.studies.aggregate import md_number as _num
from saropt.studies.aggregate import md_table, write_table
from saropt.studies.claims import Claim, case_claims, general_claims, judge
from saropt.studies.outcomes import Scene, outcome_rows, pool_layouts
from saropt.studies.stats import VERDICTS, Comparison, comparison_verdict
from saropt.studies.stats import why as disagreement

__all__ = ["CLAIM_COLUMNS", "COMPARISON_COLUMNS", "across_md", "all_claims", "claims_md",
           "glance_md", "write_claim_tables"]


def _md_table(header: list[str], rows: list[list[str]]) -> list[str]:
    return [*md_table(header, rows), ""]


COMPARISON_COLUMNS = ("key", "where", "comparison", "family", "duplicate", "n", "mean_a", "mean_b",
                      "kind", "expect", "margin", "paper_effect", "diff", "ci_low", "ci_high", "p",
                      "p_holm", "detectable_80", "verdict", "why", "not_tested")


CLAIM_COLUMNS = ("key", "where", "section", "paper", "measured", "comparisons", "verdict", "note")


def all_claims(scenes: dict[str, Scene]) -> tuple[list[Claim], dict[str, list[Claim]]]:
    """Every scene's claims, judged, with the pooled layouts of a case (one scene per case
    and variant, the layout as the unit); and the general claims per scenario."""
    scenes = {**scenes, **pool_layouts(scenes)}
    tag = len(scenes) > 1
    claims: list[Claim] = []
    general: dict[str, list[Claim]] = {}
    for name, sc in scenes.items():
        if sc.case is not None:
            claims += case_claims(sc.case, sc, tag)
        else:
            general[name] = general_claims(sc, tag)
            claims += general[name]
    return judge(claims), general


def write_claim_tables(rep: Path, claims: list[Claim], scenes: Iterable[Scene]) -> None:
    """Write claims.csv, comparisons.csv and outcomes.csv (the scenes' per-seed values)."""
    claim_rows, comparison_rows = [], []
    for c in claims:
        claim_rows.append({"key": c.key, "where": c.where, "section": c.section, "paper": c.paper,
                           "measured": c.measured, "verdict": c.verdict, "note": c.note,
                           "comparisons": " | ".join(_part_text(p) for p in c.parts)})
        for p in c.parts:
            comparison_rows.append({
                "key": c.key, "where": c.where, "comparison": p.label, "family": p.family,
                "duplicate": int(p.duplicate), "n": p.n, "mean_a": p.mean_a, "mean_b": p.mean_b,
                "kind": p.kind, "expect": p.expect, "margin": p.margin, "paper_effect": p.paper,
                "diff": p.diff, "ci_low": p.ci[0], "ci_high": p.ci[1], "p": p.p, "p_holm": p.p_adj,
                "detectable_80": p.mde, "verdict": comparison_verdict(p), "why": disagreement(p),
                "not_tested": p.reason})
    write_table(rep / "claims.csv", claim_rows, CLAIM_COLUMNS)
    write_table(rep / "comparisons.csv", comparison_rows, COMPARISON_COLUMNS)
    rows, cols = outcome_rows(scenes)
    write_table(rep / "outcomes.csv", rows, cols)


def _part_text(p: Comparison) -> str:
    """One comparison as the claims table shows it."""
    text = f"{p.label}: {_num(p.mean_a, '.3g')} vs {_num(p.mean_b, '.3g')}; {p.text()}"
    if p.duplicate:
        text += " (the same test as in that family, not counted again)"
    if not p.tested:
        return text
    w = disagreement(p)
    return f"{text} → {comparison_verdict(p)}" + (f" ({w})" if w else "")


def _families_md(claims: list[Claim]) -> list[str]:
    """How many distinct tests each family holds."""
    fams: dict[str, int] = {}
    for c in claims:
        for p in c.parts:
            if p.tested and not p.duplicate:
                name = f"{p.family} ({p.ident[0]})" if p.ident else p.family
                fams[name] = fams.get(name, 0) + 1
    if not fams:
        return []
    dup = sum(p.duplicate for c in claims for p in c.parts)
    return [("**Test families** (Holm within each; distinct tests per family): "
             + ", ".join(f"{k}: {v}" for k, v in fams.items())
             + f". {dup} comparisons repeat a test of an earlier family and reuse its p-value."), ""]


def claims_md(claims: list[Claim], scenes: dict[str, Scene]) -> list[str]:
    md = ["## The paper's claims and what this study measured", ""]
    if not claims:
        return md + ["No claim of the paper applies to the controllers of this study.", ""]
    for sc in scenes.values():
        if sc.n_seeds > 1 and sc.n_eff == 1:
            md += [(f"**Scenario `{sc.name}`: the {sc.n_seeds} seeds give identical runs** (nothing "
                    "random changes between them): effective n = 1, nothing is tested and the story "
                    "proportions count one run."), ""]
        md += [f"Scenario `{sc.name}`: {note}." for note in sc.notes]
    md += [("Each row: the paper's claim (its words and section), the measured means (C "
            "cooperative, S selfish, P pure MPC, A ACS, E exhaustive), every comparison (a vs b: "
            "the effect with its 95 % interval, the paper's effect on the same scale, raw p-value "
            "and Holm p-value within the named family, the smallest effect detectable with 80 % "
            "power) and the verdict by the rule at the top. Per seed: "
            "[`outcomes.csv`](outcomes.csv); every comparison: [`comparisons.csv`](comparisons.csv)."),
           ""]
    md += _families_md(claims)
    md += _md_table(["where", "paper says", "measured here", "comparisons", "verdict", "note"],
                    [[c.where, f"{c.paper} ({c.section})" if c.section else c.paper, c.measured,
                      "<br>".join(_part_text(p) for p in c.parts) or "-", f"**{c.verdict}**",
                      c.note or "-"] for c in claims])
    return md


def glance_md(claims: list[Claim], seeds: list[int]) -> list[str]:
    counts = {v: sum(c.verdict == v for c in claims) for v in (*VERDICTS, "frequency only")}
    out = ["## Verdicts at a glance", ""]
    if len(seeds) < 2:
        out += [("This study has a single seed: no claim gets a verdict (a paired test needs "
                 "several seeds); the measured numbers and the story elements are shown for "
                 "reading, not judged."), ""]
    out += [", ".join(f"{v}: {n}" for v, n in counts.items() if n) or "no claims", ""]
    against = {(c.where, p.label): p for c in claims for p in c.parts
               if disagreement(p) == "significant the other way"}
    if against:
        out += [("**Significant against the paper** (the study's own findings; each test "
                 "once, Holm within its family):"), ""]
        out += [f"- {where}: {p.label}: {p.show(p.diff)} [{p.show(p.ci[0])}, {p.show(p.ci[1])}], "
                f"Holm p = {p.p_adj:.2g} ({p.family})" for (where, _), p in against.items()
                if not p.duplicate]
        out += [""]
    return out


def across_md(general: dict[str, list[Claim]]) -> list[str]:
    """Claims across scenarios: the verdict of each claim per scenario, what survives each change."""
    scns = [s for s, cs in general.items() if cs]
    if len(scns) < 2:
        return []
    base = scns[0]
    keys = list(dict.fromkeys(c.key for s in scns for c in general[s] if not c.key.startswith("table4_")))
    verdict = {s: {c.key: c.verdict for c in general[s]} for s in scns}
    paper = {c.key: c.paper for s in scns for c in general[s]}
    body = [[paper[k], *(verdict[s].get(k, "-") for s in scns)] for k in keys]
    t4 = []
    for s in scns:
        rows = [c for c in general[s] if c.key.startswith("table4_")]
        t4.append(f"{sum(c.verdict == 'agrees' for c in rows)}/{len(rows)} agree")
    body.append(["Table 4 (every level, every controller against cooperative)", *t4])
    out = ["## Claims across scenarios", "",
           (f"The verdict of each claim in each scenario (the first, `{base}`, is the reference). A "
            "conclusion *survives* a change when it agrees both in the reference and under the "
            "change. Holm within each family, as stated above."), ""]
    out += _md_table(["claim", *scns], body)
    for s in scns[1:]:
        kept = [k for k in keys if verdict[base].get(k) == "agrees" and verdict[s].get(k) == "agrees"]
        lost = [k for k in keys if verdict[base].get(k) == "agrees" and verdict[s].get(k) != "agrees"]
        new = [k for k in keys if verdict[base].get(k) != "agrees" and verdict[s].get(k) == "agrees"]
        out += [f"- **{s}**: survive: {'; '.join(paper[k] for k in kept) or 'none'}. "
                f"Lost: {'; '.join(paper[k] for k in lost) or 'none'}. "
                f"Newly agreeing: {'; '.join(paper[k] for k in new) or 'none'}."]
    return out + [""]
