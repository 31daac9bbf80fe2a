"""The paper's claims (package data in ``claims/*.yaml``) judged on a study's per-seed outcomes,
and the claims part of a report (claims.csv, comparisons.csv, outcomes.csv, markdown).

``claims/general.yaml`` (section 4.2) and ``claims/cases.yaml`` (section 4.3) give each
claim's quote, section, comparisons (metric, controllers, the paper's direction, effect and
margin) and the cases' story elements; they are evaluated on a
:class:`~saropt.studies.outcomes.Scene` with :mod:`saropt.studies.stats`.  Every distinct
test is made once (a comparison of an earlier claim, the same metric and controllers in
either order, is reused and keeps its family); families are one per claim, one for Table 4,
one for the tests against constants, Holm within each (:func:`judge`).  A story element is a
proportion of runs with its Wilson interval; a scene whose runs do not vary tests nothing.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from saropt.studies.aggregate import write_table
from saropt.studies.markdown import md_table, package_yaml, section, table
from saropt.studies.markdown import number as _num
from saropt.studies.outcomes import Scene, outcome_rows, pool_layouts
from saropt.studies.stats import (VERDICTS, Comparison, Proportion, adjust, claim_verdict, compare,
                                  comparison_verdict, proportion, story_verdict)
from saropt.studies.stats import why as disagreement

__all__ = ["CLAIM_COLUMNS", "COMPARISON_COLUMNS", "Claim", "across_md", "all_claims",
           "case_claims", "claims_data", "claims_md", "general_claims", "glance_md", "judge",
           "write_claim_tables"]

NAMES = {"cooperative": "C", "selfish": "S", "pure_mpc": "P", "acs": "A", "exhaustive": "E",
         "cooperative_faults": "C with faults"}
EXPECT = {">": +1, "<": -1, "~": 0}
CONSTANTS = "constants"
TABLE4 = "table4"


def claims_data(name: str) -> dict:
    """The package data file ``claims/<name>.yaml`` (``general``, ``cases``, ``deviations``)."""
    return package_yaml(f"claims/{name}.yaml")


@dataclass
class Claim:
    """One claim of the paper, its comparisons (``parts[0]`` the main one) or its story
    proportions, and the verdict (set by :func:`judge`)."""

    key: str
    where: str
    paper: str
    parts: list[Comparison] = field(default_factory=list)
    measured: str = ""
    note: str = ""
    verdict: str = ""
    section: str = ""
    story: tuple[Proportion, Proportion, bool | None, bool | None] | None = None


def _mean(d: dict[int, float]) -> float:
    v = np.array([x for x in d.values() if np.isfinite(x)])
    return float(v.mean()) if len(v) else float("nan")


def _effect(paper: dict | None, mean_b: float) -> float | None:
    """The paper's effect on the test's scale (see claims/general.yaml)."""
    if not paper:
        return None
    if "ratio" in paper:
        return float(np.log(paper["ratio"]))
    if "relative" in paper:
        return float(paper["relative"]) * mean_b
    if "diff" in paper:
        return float(paper["diff"])
    return float(paper["a"]) - float(paper["b"])


def _margin(margin, mean_b: float) -> float | None:
    if margin is None:
        return None
    if isinstance(margin, dict):
        if "ratio" in margin:
            return float(np.log(margin["ratio"]))
        return float(margin["relative"]) * abs(mean_b)
    return float(margin)


class Evaluator:
    """Makes the comparisons of one scene, each distinct test once."""

    def __init__(self, scene: Scene, need: int):
        self.scene = scene
        short = f"runs of {scene.steps} steps, the paper's are {need}" if scene.steps < need else ""
        still = "" if scene.varies() or scene.n_seeds <= 1 else (
            f"the {scene.n_seeds} seeds give identical runs: effective n = 1")
        self.reason = short or still
        self.seen: dict[tuple, str] = {}

    def part(self, spec: dict, family: str) -> Comparison | None:
        """The comparison of ``spec`` (a part of a claims file), None if a controller is absent."""
        sc, metric, a, b = self.scene, spec["metric"], spec["a"], spec["b"]
        const = not isinstance(b, str)
        if a not in sc.values or (not const and b not in sc.values):
            return None
        kind, expect = spec.get("kind", "mean"), EXPECT[spec["expect"]]
        va, vb = sc.of(a, metric), (float(b) if const else sc.of(b, metric))
        mean_b = float(b) if const else _mean(vb)
        reason = self.reason
        if spec.get("needs") == "freeze" and not sc.freezes:
            reason = "health does not freeze at detection: deaths do not depend on the controller"
        ident = (spec.get("test_of", metric), kind, expect == 0, frozenset((a, str(b))))
        dup = ident in self.seen
        fam = CONSTANTS if const else self.seen.setdefault(ident, family)
        label = f"{metric}: {NAMES.get(a, a)} vs {b if const else NAMES.get(b, b)}"
        c = compare(label, va, vb, expect, margin=_margin(spec.get("margin"), mean_b),
                    paper=_effect(spec.get("paper"), mean_b), kind=kind, family=fam,
                    reason=reason)
        return replace(c, ident=(sc.name, *ident), duplicate=dup and not const)


def _where(base: str, scene: Scene, tag: bool) -> str:
    return f"{base} ({scene.name})" if tag else base


def _measured(scene: Scene, parts: list[dict]) -> str:
    seen = dict.fromkeys((p["metric"], c) for p in parts for c in (p["a"], p["b"])
                         if isinstance(c, str) and c in scene.values)
    return ", ".join(f"{m} {NAMES.get(c, c)} {_mean(scene.of(c, m)):.3g}" for m, c in seen)


def general_claims(scene: Scene, tag: bool = False) -> list[Claim]:
    """The claims of claims/general.yaml that the controllers of ``scene`` allow to check
    (the parts whose controllers are present; the first of them is the main part)."""
    data = claims_data("general")
    ev = Evaluator(scene, int(data["steps"]))
    out = []
    for spec in data["claims"]:
        parts = [c for p in spec["parts"] if (c := ev.part(p, spec["key"])) is not None]
        if not parts:
            continue
        out.append(Claim(spec["key"], _where("general", scene, tag), spec["quote"], parts,
                         _measured(scene, spec["parts"]), spec.get("note", ""),
                         section=spec.get("section", "")))
    return out + table4_claims(scene, ev, data["table4"], tag)


def table4_claims(scene: Scene, ev: Evaluator, t4: dict, tag: bool) -> list[Claim]:
    """Table 4 in full: cooperative against each other controller at each level, one family.

    Both of the paper's numbers within 2 steps: comparable (margin 5 % of the cooperative
    controller's steps); otherwise the paper's order, its effect their difference where
    the paper gives both; neither reached within 300 steps: no claim.
    """
    steps = t4["steps"]
    if "cooperative" not in scene.values:
        return []
    out = []
    for other in ("selfish", "acs", "pure_mpc", "exhaustive"):
        if other not in scene.values:
            continue
        for lvl, a, b in zip(t4["levels"], steps["cooperative"], steps[other]):
            if a is None and b is None:
                continue
            spec = {"metric": f"r{lvl}", "a": "cooperative", "b": other}
            if a is not None and b is not None and abs(a - b) <= 2:
                spec |= {"expect": "~", "margin": 0.05 * a}
                says = f"comparable ({a} vs {b})"
            else:
                faster = b is None or (a is not None and a < b)
                spec["expect"] = "<" if faster else ">"
                if a is not None and b is not None:
                    spec["paper"] = {"a": a, "b": b}
                says = f"{'C' if faster else NAMES[other]} first ({a or '-'} vs {b or '-'})"
            part = ev.part(spec, TABLE4)
            reach = [sum(v < scene.steps + 1 for v in scene.of(k, f"r{lvl}").values())
                     for k in ("cooperative", other)]
            out.append(Claim(
                f"table4_{other}_{lvl}", _where("general (Table 4)", scene, tag),
                f"{lvl} %: cooperative vs {other}: {says}", [part],
                f"mean steps C {_mean(scene.of('cooperative', f'r{lvl}')):.1f} ({reach[0]} reached), "
                f"{NAMES[other]} {_mean(scene.of(other, f'r{lvl}')):.1f} ({reach[1]} reached)",
                section=t4["section"]))
    return out


def _story(scene: Scene, ev: Evaluator, spec: dict, tag: bool, case: int) -> Claim:
    n_eff = scene.n_eff
    props = []
    for ctrl in ("cooperative", "selfish"):
        vals = [v for v in scene.of(ctrl, spec["key"]).values() if np.isfinite(v)]
        if n_eff == 1 and vals:
            vals = vals[:1]
        props.append(proportion(int(sum(vals)), len(vals)))
    pc, ps, yc, ys = props[0], props[1], spec.get("cooperative"), spec.get("selfish")
    judged = (pc, yc) if yc is not None else (ps, ys)
    verdict = "not tested" if ev.reason else story_verdict(*judged)
    said = lambda v: "not said" if v is None else "yes" if v else "no"
    return Claim(
        f"case{case}_{spec['key']}", _where(f"case {case}", scene, tag),
        f"{spec['text']} (selfish: {said(ys)}, cooperative: {said(yc)})", [],
        f"holds in cooperative {pc.text()}, selfish {ps.text()} (Wilson 95 %)"
        + (f"; {ev.reason}" if ev.reason else ""),
        spec.get("note", ""), verdict, section="4.3", story=(pc, ps, yc, ys))


def case_claims(case: int, scene: Scene, tag: bool = False) -> list[Claim]:
    """The claims of one structured case: certainty and every story element."""
    spec = claims_data("cases")["cases"].get(case)
    if spec is None or not {"cooperative", "selfish"} <= set(scene.values):
        return []
    ev = Evaluator(scene, int(spec["steps"]))
    cert = spec["certainty"]
    family = f"case{case}_certainty"
    parts = [ev.part({"metric": "final", "a": "cooperative", "b": "selfish", "expect": ">",
                      "paper": {"relative": cert["relative"]}}, family)]
    if cert.get("gained"):
        # S(0) is the same for both controllers: the gain's differences are the total's,
        # the same test (counted once), against the paper's effect on the gain
        parts.append(ev.part({"metric": "gained", "a": "cooperative", "b": "selfish",
                              "expect": ">", "paper": {"relative": cert["relative"]},
                              "test_of": "final"}, family))
    where = _where(f"case {case}", scene, tag)
    out = [Claim(family, where, f"cooperative's final total scan certainty {cert['quote']} over "
                 "selfish's", parts, _measured(scene, [{"metric": "final", "a": "cooperative",
                                                        "b": "selfish"}]),
                 spec.get("note", ""), section="4.3")]
    out += [_story(scene, ev, s, tag, case) for s in spec.get("stories", [])]
    for pe in spec.get("pairs", []):
        vals = [v for v in scene.of("cooperative", pe["key"]).values() if np.isfinite(v)]
        if not vals:  # not in the stored tables
            continue
        unit = "layouts" if scene.notes else "seeds"
        out.append(Claim(f"case{case}_{pe['key']}", where, pe["text"], [],
                         f"holds in {int(sum(vals))}/{len(vals)} {unit}", verdict="frequency only",
                         section="4.3"))
    return out


def judge(claims: list[Claim]) -> list[Claim]:
    """Holm within each family over the distinct tests, then every claim's verdict."""
    flat = [p for c in claims for p in c.parts]
    owners = adjust([p for p in flat if not p.duplicate])
    by_ident = {p.ident: p.p_adj for p in owners}
    fixed = iter(owners)
    for c in claims:
        c.parts = [replace(p, p_adj=by_ident.get(p.ident, float("nan"))) if p.duplicate
                   else next(fixed) for p in c.parts]
        if c.parts:
            c.verdict = claim_verdict(c.parts)
    return claims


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
    claim_rows = [dict(vars(c), comparisons=" | ".join(_part_text(p) for p in c.parts))
                  for c in claims]
    comparison_rows = [dict(vars(p), key=c.key, where=c.where, comparison=p.label,
                            duplicate=int(p.duplicate), paper_effect=p.paper, ci_low=p.ci[0],
                            ci_high=p.ci[1], p_holm=p.p_adj, detectable_80=p.mde,
                            verdict=comparison_verdict(p), why=disagreement(p), not_tested=p.reason)
                       for c in claims for p in c.parts]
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
    return section("families", families=", ".join(f"{k}: {v}" for k, v in fams.items()),
                   dup=sum(p.duplicate for c in claims for p in c.parts))


def claims_md(claims: list[Claim], scenes: dict[str, Scene]) -> list[str]:
    """The claims section of report.md: every claim, its comparisons and verdict."""
    md = section("claims")
    if not claims:
        return md + section("no_claims")
    for sc in scenes.values():
        if sc.n_seeds > 1 and sc.n_eff == 1:
            md += section("identical_seeds", scn=sc.name, n=sc.n_seeds)
        md += [f"Scenario `{sc.name}`: {note}." for note in sc.notes]
    md += section("claims_rows") + _families_md(claims)
    return md + table("claims", [dict(vars(c), says=f"{c.paper} ({c.section})" if c.section
                                      else c.paper,
                                      comparisons="<br>".join(_part_text(p) for p in c.parts))
                                 for c in claims])


def glance_md(claims: list[Claim], seeds: list[int]) -> list[str]:
    """Verdicts at a glance: how many of each, and the findings against the paper."""
    counts = {v: sum(c.verdict == v for c in claims) for v in (*VERDICTS, "frequency only")}
    out = section("glance") + (section("single_seed") if len(seeds) < 2 else [])
    out += [", ".join(f"{v}: {n}" for v, n in counts.items() if n) or "no claims", ""]
    against = {(c.where, p.label): p for c in claims for p in c.parts
               if disagreement(p) == "significant the other way"}
    if against:
        out += section("against")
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
    keys = list(dict.fromkeys(c.key for s in scns for c in general[s]
                              if not c.key.startswith("table4_")))
    verdict = {s: {c.key: c.verdict for c in general[s]} for s in scns}
    paper = {c.key: c.paper for s in scns for c in general[s]}
    body = [[paper[k], *(verdict[s].get(k, "-") for s in scns)] for k in keys]
    t4 = []
    for s in scns:
        rows = [c for c in general[s] if c.key.startswith("table4_")]
        t4.append(f"{sum(c.verdict == 'agrees' for c in rows)}/{len(rows)} agree")
    body.append(["Table 4 (every level, every controller against cooperative)", *t4])
    out = section("across", base=base) + md_table(["claim", *scns], body)
    agrees = {s: {k for k in keys if verdict[s].get(k) == "agrees"} for s in scns}
    for s in scns[1:]:
        said = {what: "; ".join(paper[k] for k in keys if k in ks) or "none" for what, ks in (
            ("survive", agrees[base] & agrees[s]), ("Lost", agrees[base] - agrees[s]),
            ("Newly agreeing", agrees[s] - agrees[base]))}
        out += [f"- **{s}**: " + " ".join(f"{what}: {text}." for what, text in said.items())]
    return out + [""]
