"""The paper's claims (section 4) beside what a study measured, with paired statistics.

A :class:`Claim` is one statement of the paper, split into parts, each a paired
per-seed :class:`~saropt.studies.stats.Comparison` (the first is the main part).
The report corrects the p-values of all comparisons of a report together (Holm)
and then gives every claim its verdict by the one rule of
:data:`saropt.studies.stats.RULE`.  How close a measured number is to the paper's
(``14.4 %``, ``half the time``) is written beside the claim, not judged.

General case (section 4.2; C cooperative, S selfish, P pure MPC, A ACS, E
exhaustive): coverage (Fig. 5), Table 4 in full (every controller against the
cooperative one at every level), victims (Fig. 6), decision times (Table 5),
conflicts (Fig. 7), the overall ranking and the robustness to a failing
supervisor.  The cases (section 4.3) are in :mod:`saropt.studies.stories`.

Readings fixed here (docs/model.md gives the reasons):

- a run that never reaches a certainty level gets the rise time ``T + 1`` (it is
  censored: it needs more than the run's T steps), so that it ranks behind every
  run that reached it;
- "victims deceased" is the count with health 0 at the end of the run; with the
  health frozen at detection (the default) this is the number of victims who
  died before any robot found them; with ``health_freezes_on_detection: false``
  it does not depend on the controller and the death claims are not tested;
- the overall ranking ranks the controllers within each seed on final
  certainty, victims found and victims deceased (1 best, ties share the mean
  rank) and averages the three ranks: the per-seed mean rank is compared;
- "comparable" is tested against a margin stated in the claim (10 % of the
  reference controller's mean, 5 % of the paper's step count for Table 4).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from saropt.studies.aggregate import Group, RunData, decision_column
from saropt.studies.stats import Comparison, compare

__all__ = [
    "PAPER_STEPS",
    "PAPER_TABLE4",
    "PAPER_TABLE5",
    "Claim",
    "general_claims",
    "robustness_claims",
]

PAPER_STEPS = 300
"""Length of the paper's general-case runs."""

LEVELS = (50, 70, 80, 85, 90)

PAPER_TABLE4: dict[str, tuple[int | None, ...]] = {
    "cooperative": (97, 157, 208, 291, None),
    "selfish": (104, 167, 238, None, None),
    "acs": (97, 159, 218, 249, 292),
    "pure_mpc": (112, 229, None, None, None),
    "exhaustive": (None, None, None, None, None),
}
"""Table 4: steps to reach 50/70/80/85/90 % total scan certainty (None: not within 300)."""

PAPER_TABLE5: dict[str, float] = {"cooperative": 4.5, "selfish": 3.2, "acs": 0.0, "pure_mpc": 8.6,
                                  "exhaustive": 0.0}
"""Table 5: mean decision time per step [s] (ACS and exhaustive "~0")."""

NAMES = {"cooperative": "C", "selfish": "S", "pure_mpc": "P", "acs": "A", "exhaustive": "E"}


@dataclass
class Claim:
    """One claim of the paper: where, what it says, its comparisons and the verdict.

    ``parts[0]`` is the main part.  ``measured`` holds descriptive numbers (means,
    the measured counterpart of the paper's number), ``note`` a remark on the
    paper's own text (an inconsistency, a reading).  ``verdict`` is set by the report
    after the Holm correction.
    """

    key: str
    where: str
    paper: str
    parts: list[Comparison] = field(default_factory=list)
    measured: str = ""
    note: str = ""
    verdict: str = ""


# --- per-seed values --------------------------------------------------------------------------


def _final(g: Group) -> dict[int, float]:
    return g.by_seed("final_certainty_percent")


def _rise(g: Group, level: int) -> dict[int, float]:
    """Rise time per seed; a run that never reaches ``level`` counts as ``T + 1``."""
    out = {}
    for r in g.runs:
        t = r.value(f"r{level}")
        out[r.seed] = t if np.isfinite(t) else float(int(r.row["steps"]) + 1)
    return out


def _first_detections(run: RunData) -> tuple[np.ndarray, np.ndarray]:
    seen: dict[int, dict] = {}
    for d in sorted(run.metrics["detections"], key=lambda d: (d["step"], d["robot"])):
        seen.setdefault(d["victim"], d)
    return (np.array([d["step"] for d in seen.values()], dtype=float),
            np.array([d["health"] for d in seen.values()], dtype=float))


def _mean_detection_step(run: RunData) -> float:
    steps, _ = _first_detections(run)
    return float(steps.mean()) if len(steps) else float("nan")


def _mean_detection_health(run: RunData) -> float:
    _, health = _first_detections(run)
    return float(health.mean()) if len(health) else float("nan")


def _mean(d: dict[int, float]) -> float:
    v = np.array([x for x in d.values() if np.isfinite(x)])
    return float(v.mean()) if len(v) else float("nan")


def _var(d: dict[int, float]) -> float:
    v = np.array([x for x in d.values() if np.isfinite(x)])
    return float(v.var(ddof=1)) if len(v) > 1 else float("nan")


def mean_ranks(groups: dict[str, Group]) -> dict[str, dict[int, float]]:
    """controller -> seed -> its mean rank over final certainty, victims found, deceased.

    Only seeds that every controller ran count.  Rank 1 is best; ties share the
    mean of their ranks.
    """
    from scipy.stats import rankdata

    names = list(groups)
    seeds = set.intersection(*({r.seed for r in g.runs} for g in groups.values()))
    out: dict[str, dict[int, float]] = {n: {} for n in names}
    cols = (("final_certainty_percent", -1.0), ("victims_found", -1.0), ("victims_deceased", 1.0))
    for s in sorted(seeds):
        total = np.zeros(len(names))
        for col, sign in cols:
            vals = np.array([sign * groups[n].by_seed(col)[s] for n in names])
            total += rankdata(vals, method="average")
        for n, t in zip(names, total / len(cols)):
            out[n][s] = float(t)
    return out


# --- helpers ----------------------------------------------------------------------------------


def _by_controller(groups: list[Group]) -> dict[str, Group]:
    """controller -> its group, for controllers that ran with a single label."""
    seen: dict[str, list[Group]] = {}
    for g in groups:
        seen.setdefault(g.controller, []).append(g)
    return {c: gs[0] for c, gs in seen.items() if len(gs) == 1}


def _short(groups: list[Group], need: int) -> str:
    """Why runs of ``groups`` are too short for a claim about ``need`` steps, or ''."""
    steps = min(g.steps for g in groups)
    return f"runs of {steps} steps, the paper's are {need}" if steps < need else ""


def _freezes(groups: list[Group]) -> bool:
    """Whether the runs froze a victim's health at detection (the default)."""
    for g in groups:
        for r in g.runs:
            vic = r.scenario_data.get("victims", {}) or {}
            if vic.get("health_freezes_on_detection", True) is False:
                return False
    return True


def _rel(a: float, b: float) -> str:
    return f"{100.0 * (a / b - 1.0):+.1f} %" if b else "n/a"


Maker = Callable[..., Comparison]


def _maker(reason: str) -> Maker:
    def make(label: str, a, b, expect: int, delta: float | None = None, kind: str = "mean",
             why: str = "") -> Comparison:
        return compare(label, a, b, expect, delta=delta, kind=kind, reason=why or reason)
    return make


# --- the general case -------------------------------------------------------------------------


def general_claims(groups: list[Group]) -> list[Claim]:
    """The claims of section 4.2 that the controllers present in ``groups`` allow to check."""
    c = _by_controller(groups)
    if not c:
        return []
    has = set(c)
    cmp = _maker(_short(list(c.values()), PAPER_STEPS))
    out: list[Claim] = []
    fin = {k: _final(g) for k, g in c.items()}
    mf = {k: _mean(v) for k, v in fin.items()}

    # coverage (Fig. 5, section 4.2)
    if {"cooperative", "selfish"} <= has:
        out.append(Claim(
            "cov_above_80", "general", "selfish and cooperative end above 80 % total scan certainty",
            [cmp("final certainty [%]: C vs 80", fin["cooperative"], 80.0, +1),
             cmp("final certainty [%]: S vs 80", fin["selfish"], 80.0, +1)],
            f"C {mf['cooperative']:.1f} %, S {mf['selfish']:.1f} %"))
        out.append(Claim(
            "cov_coop_selfish", "general",
            "cooperative ends slightly higher than selfish (about 85 %)",
            [cmp("final certainty [%]: C vs S", fin["cooperative"], fin["selfish"], +1)],
            f"C {mf['cooperative']:.1f} %, S {mf['selfish']:.1f} %"))
        rc, rs = _rise(c["cooperative"], 80), _rise(c["selfish"], 80)
        mc, ms = _mean(rc), _mean(rs)
        out.append(Claim(
            "rise80", "general",
            "cooperative needs 14.4 % less time than selfish to reach 80 % (208 vs 238 steps)",
            [cmp("steps to 80 %: C vs S", rc, rs, -1)],
            f"mean steps C {mc:.1f}, S {ms:.1f}: C needs {100 * (1 - mc / ms):.1f} % fewer, "
            f"S {100 * (ms / mc - 1):.1f} % more",
            "the paper's 14.4 % is 30/208 (selfish needs 14.4 % more time); 'less time' would be "
            "30/238 = 12.6 %"))
    if {"acs", "cooperative"} <= has:
        out.append(Claim(
            "cov_acs", "general", "ACS reaches a 6.71 % higher final certainty than cooperative",
            [cmp("final certainty [%]: A vs C", fin["acs"], fin["cooperative"], +1)],
            f"A {mf['acs']:.1f} %, C {mf['cooperative']:.1f} %: {_rel(mf['acs'], mf['cooperative'])}"))
        r50a, r50c = _rise(c["acs"], 50), _rise(c["cooperative"], 50)
        r70a, r70c = _rise(c["acs"], 70), _rise(c["cooperative"], 70)
        out.append(Claim(
            "rise_acs_early", "general",
            "ACS has a rise time comparable to cooperative's in the earlier stages (97 vs 97 steps "
            "to 50 %, 159 vs 157 to 70 %; margin here 5 % of the paper's steps)",
            [cmp("steps to 50 %: A vs C", r50a, r50c, 0, delta=0.05 * 97),
             cmp("steps to 70 %: A vs C", r70a, r70c, 0, delta=0.05 * 157)],
            f"mean steps to 50 %: A {_mean(r50a):.1f}, C {_mean(r50c):.1f}; to 70 %: "
            f"A {_mean(r70a):.1f}, C {_mean(r70c):.1f}"))
    if "pure_mpc" in has and has & {"cooperative", "selfish", "acs", "exhaustive"}:
        parts = [cmp(f"final certainty [%]: P vs {NAMES[k]}", fin["pure_mpc"], fin[k], -1)
                 for k in ("cooperative", "selfish", "acs") if k in has]
        if "exhaustive" in has:
            parts.append(cmp("final certainty [%]: P vs E", fin["pure_mpc"], fin["exhaustive"], +1))
        out.append(Claim(
            "cov_pure", "general",
            "pure MPC covers less than cooperative, selfish and ACS, and much more than exhaustive",
            parts, ", ".join(f"{NAMES[k]} {mf[k]:.1f} %" for k in c)))
    if "exhaustive" in has and len(has) > 1:
        out.append(Claim(
            "cov_exh_worst", "general", "exhaustive has the worst coverage",
            [cmp(f"final certainty [%]: E vs {NAMES[k]}", fin["exhaustive"], fin[k], -1)
             for k in c if k != "exhaustive"],
            ", ".join(f"{NAMES[k]} {mf[k]:.1f} %" for k in c)))
    out += table4_claims(c, cmp)

    # victims (Fig. 6)
    found = {k: g.by_seed("victims_found") for k, g in c.items()}
    dead = {k: g.by_seed("victims_deceased") for k, g in c.items()}
    no_deaths = "" if _freezes(list(c.values())) else (
        "health does not freeze at detection: deaths do not depend on the controller")
    top = [k for k in ("cooperative", "selfish") if k in has]
    rest = [k for k in ("pure_mpc", "acs", "exhaustive") if k in has]
    desc_found = ", ".join(f"{NAMES[k]} {_mean(found[k]):.2f}" for k in c)
    desc_dead = ", ".join(f"{NAMES[k]} {_mean(dead[k]):.2f}" for k in c)
    if {"cooperative", "selfish"} <= has:
        out.append(Claim(
            "found_equal", "general",
            "cooperative and selfish find a similar number of victims (25 of 25; margin here: 1 victim)",
            [cmp("victims found: C vs S", found["cooperative"], found["selfish"], 0, delta=1.0)],
            f"found {desc_found}"))
    if top and rest:
        out.append(Claim(
            "found_top", "general",
            "cooperative and selfish find more victims than pure MPC, ACS and exhaustive",
            [cmp(f"victims found: {NAMES[t]} vs {NAMES[r]}", found[t], found[r], +1)
             for t in top for r in rest], f"found {desc_found}"))
        out.append(Claim(
            "dead_top", "general",
            "cooperative and selfish have the fewest deceased victims",
            [cmp(f"victims deceased: {NAMES[t]} vs {NAMES[r]}", dead[t], dead[r], -1, why=no_deaths)
             for t in top for r in rest], f"deceased {desc_dead}"))
    if {"cooperative", "selfish"} <= has:
        out.append(Claim(
            "variance", "general",
            "cooperative has lower variances of victims found (0.134 vs 3.10) and deceased "
            "(0.345 vs 2.22) than selfish",
            [cmp("variance of victims found: C vs S", found["cooperative"], found["selfish"], -1,
                 kind="variance"),
             cmp("variance of victims deceased: C vs S", dead["cooperative"], dead["selfish"], -1,
                 kind="variance", why=no_deaths)],
            f"variance found C {_var(found['cooperative']):.3g}, S {_var(found['selfish']):.3g}; "
            f"deceased C {_var(dead['cooperative']):.3g}, S {_var(dead['selfish']):.3g}"))
    if {"acs", "exhaustive"} <= has:
        out.append(Claim(
            "found_acs_exh", "general", "ACS finds more victims than exhaustive",
            [cmp("victims found: A vs E", found["acs"], found["exhaustive"], +1)], f"found {desc_found}"))
    if "pure_mpc" in has and (top or rest):
        parts = [cmp(f"victims found: P vs {NAMES[k]}", found["pure_mpc"], found[k], -1) for k in top]
        parts += [cmp(f"victims deceased: P vs {NAMES[k]}", dead["pure_mpc"], dead[k], +1, why=no_deaths)
                  for k in top]
        parts += [cmp(f"victims found: P vs {NAMES[k]}", found["pure_mpc"], found[k], +1)
                  for k in ("acs", "exhaustive") if k in has]
        out.append(Claim(
            "pure_victims", "general",
            "pure MPC finds fewer victims than cooperative and selfish and has more deceased, but "
            "finds more than ACS and exhaustive", parts, f"found {desc_found}; deceased {desc_dead}"))
    det_step = {k: g.per_seed(_mean_detection_step) for k, g in c.items()}
    det_health = {k: g.per_seed(_mean_detection_health) for k, g in c.items()}
    if {"cooperative", "selfish"} <= has:
        ds, hs = _mean(det_step["selfish"]), _mean(det_health["selfish"])
        out.append(Claim(
            "detection_equal", "general",
            "cooperative and selfish perform equally well on detection time and health at detection "
            "(margin here: 10 % of selfish's mean)",
            [cmp("mean detection step: C vs S", det_step["cooperative"], det_step["selfish"], 0,
                 delta=0.1 * ds),
             cmp("mean health at detection: C vs S", det_health["cooperative"], det_health["selfish"],
                 0, delta=0.1 * hs)],
            f"mean detection step C {_mean(det_step['cooperative']):.1f}, S {ds:.1f}; mean health at "
            f"detection C {_mean(det_health['cooperative']):.1f}, S {hs:.1f}"))
    if {"cooperative", "pure_mpc"} <= has:
        dc, hc = _mean(det_step["cooperative"]), _mean(det_health["cooperative"])
        out.append(Claim(
            "detection_pure", "general",
            "pure MPC's detection time and health at detection are comparable to (slightly worse "
            "than) cooperative's (margin here: 10 % of cooperative's mean)",
            [cmp("mean detection step: P vs C", det_step["pure_mpc"], det_step["cooperative"], 0,
                 delta=0.1 * dc),
             cmp("mean health at detection: P vs C", det_health["pure_mpc"],
                 det_health["cooperative"], 0, delta=0.1 * hc)],
            f"mean detection step P {_mean(det_step['pure_mpc']):.1f}, C {dc:.1f}; mean health P "
            f"{_mean(det_health['pure_mpc']):.1f}, C {hc:.1f}"))

    # decision time (Table 5) and conflicts (Fig. 7)
    dcol = decision_column(list(c.values()))
    unit = "CPU s/step" if dcol == "mean_decision_cpu_s" else "s/step"
    dt = {k: g.by_seed(dcol) for k, g in c.items()}
    if {"cooperative", "pure_mpc"} <= has:
        tc, tp = _mean(dt["cooperative"]), _mean(dt["pure_mpc"])
        out.append(Claim(
            "time_pure", "general",
            "cooperative decides in about half the time of pure MPC (4.5 s vs 8.6 s per step, ratio 0.52)",
            [cmp(f"decision time [{unit}]: C vs P", dt["cooperative"], dt["pure_mpc"], -1)],
            f"C {tc:.3g} s, P {tp:.3g} s: ratio {tc / tp:.2f}"))
    if {"cooperative", "selfish"} <= has:
        tc, ts = _mean(dt["cooperative"]), _mean(dt["selfish"])
        out.append(Claim(
            "time_selfish", "general",
            "cooperative decides slower than selfish (4.5 s vs 3.2 s per step, ratio 1.41)",
            [cmp(f"decision time [{unit}]: C vs S", dt["cooperative"], dt["selfish"], +1)],
            f"C {tc:.3g} s, S {ts:.3g} s: ratio {tc / ts:.2f}",
            "Table 5 gives selfish 3.2 s, the text 3.5 s"))
    fast = [k for k in ("acs", "exhaustive") if k in has]
    if fast and "selfish" in has:
        out.append(Claim(
            "time_fast", "general", "ACS and exhaustive decide in about 0 s",
            [cmp(f"decision time [{unit}]: {NAMES[k]} vs S", dt[k], dt["selfish"], -1) for k in fast],
            ", ".join(f"{NAMES[k]} {_mean(dt[k]):.3g} s" for k in c)))
    if {"cooperative", "selfish"} <= has:
        conf = {k: c[k].by_seed("conflict_steps") for k in ("cooperative", "selfish")}
        out.append(Claim(
            "conflicts", "general", "search conflicts happen less often with cooperative than selfish",
            [cmp("conflict steps: C vs S", conf["cooperative"], conf["selfish"], -1)],
            f"mean conflict steps C {_mean(conf['cooperative']):.1f}, S {_mean(conf['selfish']):.1f}"))

    # overall ranking (end of section 4.2)
    if {"cooperative", "selfish"} <= has and len(has) >= 3:
        ranks = mean_ranks(c)
        parts = [cmp("mean rank: C vs S", ranks["cooperative"], ranks["selfish"], -1)]
        parts += [cmp(f"mean rank: C vs {NAMES[k]}", ranks["cooperative"], ranks[k], -1) for k in rest]
        parts += [cmp(f"mean rank: S vs {NAMES[k]}", ranks["selfish"], ranks[k], -1) for k in rest]
        out.append(Claim(
            "ranking", "general",
            "the cooperative controller is the best of all, the selfish controller the next best",
            parts, "mean rank over final certainty, victims found and deceased (1 best): "
            + ", ".join(f"{NAMES[k]} {_mean(v):.2f}" for k, v in ranks.items())))
    return out


def table4_claims(c: dict[str, Group], cmp: Maker) -> list[Claim]:
    """Table 4 in full: the cooperative controller against each other one at each level.

    The paper's relation at a level: both reached, within 2 steps -> comparable
    (margin 5 % of the paper's steps); otherwise the paper's order; one reached,
    the other not within 300 steps -> the first is faster; neither -> no claim.
    """
    if "cooperative" not in c:
        return []
    out = []
    pc = PAPER_TABLE4["cooperative"]
    for other in ("selfish", "acs", "pure_mpc", "exhaustive"):
        if other not in c:
            continue
        po = PAPER_TABLE4[other]
        for j, lvl in enumerate(LEVELS):
            a, b = pc[j], po[j]
            if a is None and b is None:
                continue
            ra, rb = _rise(c["cooperative"], lvl), _rise(c[other], lvl)
            label = f"steps to {lvl} %: C vs {NAMES[other]}"
            txt = lambda v: "-" if v is None else str(v)  # noqa: E731
            if a is not None and b is not None and abs(a - b) <= 2:
                part = cmp(label, ra, rb, 0, delta=0.05 * a)
                says = f"comparable ({txt(a)} vs {txt(b)})"
            else:
                faster = b is None or (a is not None and a < b)
                part = cmp(label, ra, rb, -1 if faster else +1)
                says = f"{'C' if faster else NAMES[other]} first ({txt(a)} vs {txt(b)})"
            reach = lambda g: sum(np.isfinite(r.value(f"r{lvl}")) for r in g.runs)  # noqa: E731
            out.append(Claim(
                f"table4_{other}_{lvl}", "general (Table 4)",
                f"{lvl} %: cooperative vs {other}: {says}", [part],
                f"mean steps C {_mean(ra):.1f} ({reach(c['cooperative'])}/{len(c['cooperative'].runs)} "
                f"reached), {NAMES[other]} {_mean(rb):.1f} ({reach(c[other])}/{len(c[other].runs)})"))
    return out


# --- robustness to a failing supervisor (section 4.2, last paragraph) ---------------------------


def _fault_text(data: dict) -> str:
    f = data.get("faults", {}) or {}
    parts = []
    if f.get("supervisor_down"):
        parts.append("supervisor down in steps " + ", ".join(f"{a}-{b}" for a, b in f["supervisor_down"]))
    if f.get("solver_error_rate"):
        parts.append(f"solver error rate {f['solver_error_rate']}")
    return "; ".join(parts) or "no faults"


def robustness_claims(faulty: Group, intact: list[Group]) -> list[Claim]:
    """Cooperative runs with faults against their intact counterparts (same seeds).

    The paper: with the supervisory MPC excluded, the performance degrades, but the
    team is still better than the other methods (pure MPC, ACS, exhaustive).  The
    main part is "still better than pure MPC" (coverage), the degradation the last.
    """
    c = _by_controller(intact)
    if "cooperative" not in c:
        return []
    cmp = _maker(_short([faulty, *c.values()], PAPER_STEPS))
    ff, fv = _final(faulty), faulty.by_seed("victims_found")
    what = _fault_text(faulty.runs[0].scenario_data)
    others = [k for k in ("pure_mpc", "acs", "exhaustive") if k in c]
    parts = [cmp(f"final certainty [%]: C with faults vs {NAMES[k]}", ff, _final(c[k]), +1)
             for k in others]
    parts += [cmp(f"victims found: C with faults vs {NAMES[k]}", fv, c[k].by_seed("victims_found"), +1)
              for k in others]
    parts.append(cmp("final certainty [%]: C with faults vs C", ff, _final(c["cooperative"]), -1))
    calls = sum(int(r.value("supervisor_calls")) for r in faulty.runs)
    return [Claim(
        "robustness", f"general ({faulty.scenario})",
        "robust to a failure of the supervisory MPC: performance degrades, but the team still "
        "beats pure MPC, ACS and exhaustive", parts,
        f"{what}; all {len(faulty.runs)} runs completed ({calls} supervisor calls in all); "
        f"final certainty with faults {_mean(ff):.1f} % vs {_mean(_final(c['cooperative'])):.1f} % "
        f"intact; victims found {_mean(fv):.2f}",
        "the paper argues this from the selfish controller (the supervisor excluded throughout); "
        "here the supervisor fails during a window of the mission")]
