"""The paper's claims (section 4) beside what a study measured.

Each claim is checked for its *direction* (which controller is better), the
verdict being ``agrees``, ``partly``, ``disagrees`` or ``not measurable``.  A claim
with a number (``+17.2 %``, ``14.4 % faster``, ``half the time``) agrees only when
the measured number has the same sign and lies within a factor 2 of the paper's;
the same sign alone is ``direction only``.  Both numbers are written beside it.  Coverage claims use the mean final certainty over the runs and the rise
time of the mean certainty curve (the paper's Table 4 reads its Fig. 5).  The
cases' "X % larger overall scan certainty" is read as the ratio of the final
total scan certainty S(T); the ratio of the certainty *gained*, S(T) - S(0), is
given beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from saropt.studies.aggregate import Group, first_detections, rise_of_curve
from saropt.studies.cases import case_victims, representative

__all__ = ["CASE_CERTAINTY", "CASE_DETECTED", "Claim", "case_claims", "general_claims"]


@dataclass(frozen=True)
class Claim:
    """One line of the claims table."""

    where: str
    paper: str
    measured: str
    verdict: str


# case -> (the paper's increase of cooperative's final certainty over selfish in %, as written)
CASE_CERTAINTY: dict[int, tuple[float, str]] = {
    1: (17.2, "+17.2 %"), 2: (300.0, "about 4 times (+300 %)"), 3: (18.7, "+18.7 %"),
    4: (29.8, "+29.8 %"), 5: (27.6, "+27.6 %"),
}
# case -> (victims detected by cooperative, by selfish), 1-based names, from section 4.3
CASE_DETECTED: dict[int, tuple[frozenset[str], frozenset[str], str]] = {
    1: (frozenset({"v1", "v2"}), frozenset({"v1"}),
        "selfish: both robots detect v1 at step 3, v2 never; cooperative: a2 detects v1 at 3, a1 v2 at 5"),
    2: (frozenset({"v1"}), frozenset({"v1"}),
        "v1 detected at step 4 with both controllers (selfish: both robots; cooperative: a2 only)"),
    3: (frozenset({"v1", "v2"}), frozenset({"v1"}),
        "selfish: a1 detects v1 at 2, a2 at 5, v2 never; cooperative: a2 detects v1 at 5, a1 v2 at 10"),
    5: (frozenset({"v2", "v3", "v4", "v5", "v6"}), frozenset({"v2", "v3"}),
        ("selfish: v3 at 3 and v2 at 10, each by both robots, 4 undetected, 1 deceased; cooperative: "
        "v3 at 8, v4 at 11, v5 at 15, v2 at 22, v6 at 30, none deceased")),
}


_FIXED = ("deaths do not depend on the controller here (detection does not stop the health "
          "dynamics, design.md), so this part cannot be compared")


def _deaths_fixed(groups: list[Group]) -> bool:
    """True if every seed lost the same victims with every controller."""
    per_seed: dict[int, set[str]] = {}
    for g in groups:
        for r in g.runs:
            per_seed.setdefault(r.seed, set()).add(r.row["victims_deceased"])
    return all(len(v) == 1 for v in per_seed.values())


def _by_controller(groups: list[Group]) -> dict[str, Group]:
    """controller -> its group, for controllers that ran with a single label."""
    seen: dict[str, list[Group]] = {}
    for g in groups:
        seen.setdefault(g.controller, []).append(g)
    return {c: gs[0] for c, gs in seen.items() if len(gs) == 1}


def _final(g: Group) -> float:
    return float(np.nanmean(g.values("final_certainty_percent")))


def _mean(g: Group, col: str) -> float:
    return float(np.nanmean(g.values(col)))


def _var(g: Group, col: str) -> float:
    v = g.values(col)
    return float(np.var(v, ddof=1)) if len(v) > 1 else float("nan")


def _steps(g: Group) -> int:
    return int(g.curve().shape[1] - 1)


def _magnitude(measured: float, paper: float) -> str:
    """``agrees`` within a factor 2 of ``paper`` (same sign), ``direction only``, or ``disagrees``."""
    if not np.isfinite(measured) or measured * paper <= 0:
        return "disagrees"
    return "agrees" if 0.5 <= measured / paper <= 2.0 else "direction only"


def _direction(ok: list[bool]) -> str:
    if all(ok):
        return "agrees"
    return "partly" if any(ok) else "disagrees"


def _rise_claim(c: dict[str, Group]) -> Claim | None:
    if not {"cooperative", "selfish"} <= c.keys():
        return None
    paper = "cooperative reaches 80 % certainty 14.4 % faster than selfish (208 vs 238 steps)"
    tc = rise_of_curve(c["cooperative"].curve().mean(axis=0), 80)
    ts = rise_of_curve(c["selfish"].curve().mean(axis=0), 80)
    fc, fs = _final(c["cooperative"]), _final(c["selfish"])
    if tc is None and ts is None:
        return Claim("general", paper, f"neither mean curve reaches 80 % within {_steps(c['selfish'])} "
                     f"steps (final {fc:.1f} % vs {fs:.1f} %)", "not measurable")
    if ts is None:
        return Claim("general", paper, f"cooperative at step {tc}; selfish never (final {fs:.1f} %)",
                     "agrees")
    if tc is None:
        return Claim("general", paper, f"selfish at step {ts}; cooperative never (final {fc:.1f} %)",
                     "disagrees")
    faster = 100.0 * (ts - tc) / ts
    return Claim("general", paper, f"cooperative {tc} vs selfish {ts} steps: "
                 f"{faster:+.1f} % faster", _magnitude(faster, 14.4))


def general_claims(groups: list[Group]) -> list[Claim]:
    """The claims of section 4.2 that the controllers present in ``groups`` allow to check."""
    c = _by_controller(groups)
    out: list[Claim] = []
    has = c.keys()
    rise = _rise_claim(c)
    if rise is not None:
        out.append(rise)
    if {"cooperative", "selfish"} <= has:
        fc, fs = _final(c["cooperative"]), _final(c["selfish"])
        ok = [fc > fs, fc >= 80 and fs >= 80]
        out.append(Claim("general", "selfish and cooperative end above 80 %, cooperative slightly "
                         "higher (about 85 %)", f"cooperative {fc:.1f} %, selfish {fs:.1f} % "
                         f"after {_steps(c['selfish'])} steps", _direction(ok)))
    if {"acs", "cooperative"} <= has:
        fa, fc = _final(c["acs"]), _final(c["cooperative"])
        rel = 100.0 * (fa / fc - 1.0) if fc > 0 else float("nan")
        out.append(Claim("general", "ACS reaches a 6.71 % higher final certainty than cooperative",
                         f"ACS {fa:.1f} % vs cooperative {fc:.1f} %: {rel:+.2f} %",
                         _magnitude(rel, 6.71)))
    if "pure_mpc" in has and ({"cooperative", "selfish", "acs", "exhaustive"} & has):
        fp = _final(c["pure_mpc"])
        better = [k for k in ("cooperative", "selfish", "acs") if k in has]
        ok = [_final(c[k]) > fp for k in better]
        if "exhaustive" in has:
            ok.append(fp > _final(c["exhaustive"]))
        parts = ", ".join(f"{k} {_final(c[k]):.1f} %" for k in (*better, "exhaustive") if k in has)
        out.append(Claim("general", "pure MPC covers less than cooperative, selfish and ACS, "
                         "more than exhaustive", f"pure MPC {fp:.1f} %; {parts}", _direction(ok)))
    if "exhaustive" in has and len(has) > 1:
        fe = _final(c["exhaustive"])
        worst = min(has, key=lambda k: _final(c[k]))
        out.append(Claim("general", "exhaustive has the worst coverage",
                         f"exhaustive {fe:.1f} %; lowest: {worst} {_final(c[worst]):.1f} %",
                         "agrees" if worst == "exhaustive" else "disagrees"))
    top = [k for k in ("cooperative", "selfish") if k in has]
    rest = [k for k in ("pure_mpc", "acs", "exhaustive") if k in has]
    if top and rest:
        found = {k: _mean(c[k], "victims_found") for k in (*top, *rest)}
        dead = {k: _mean(c[k], "victims_deceased") for k in (*top, *rest)}
        out.append(Claim("general", "cooperative and selfish find more victims than pure MPC, ACS "
                         "and exhaustive", ", ".join(f"{k} {v:.2f}" for k, v in found.items()),
                         _direction([found[t] > found[r] for t in top for r in rest])))
        text = ", ".join(f"{k} {v:.2f}" for k, v in dead.items())
        if _deaths_fixed(groups):
            lost = {k: _mean(c[k], "victims_deceased_before_found") for k in (*top, *rest)}
            lost_text = ", ".join(f"{k} {v:.2f}" for k, v in lost.items())
            out.append(Claim("general", "cooperative and selfish have the fewest deceased victims",
                             f"{text}; {_FIXED}; deceased before any robot found them: {lost_text}",
                             _direction([lost[t] <= lost[r] for t in top for r in rest])
                             + " (deceased before found)"))
        else:
            out.append(Claim("general", "cooperative and selfish have the fewest deceased victims",
                             text, _direction([dead[t] <= dead[r] for t in top for r in rest])))
    if {"acs", "exhaustive"} <= has:
        fa, fe = _mean(c["acs"], "victims_found"), _mean(c["exhaustive"], "victims_found")
        out.append(Claim("general", "ACS finds more victims than exhaustive",
                         f"ACS {fa:.2f}, exhaustive {fe:.2f}", "agrees" if fa > fe else "disagrees"))
    if {"cooperative", "selfish"} <= has:
        vc, vs = _var(c["cooperative"], "victims_found"), _var(c["selfish"], "victims_found")
        dc, ds = _var(c["cooperative"], "victims_deceased"), _var(c["selfish"], "victims_deceased")
        n = len(c["cooperative"].runs)
        if np.isfinite(vc) and np.isfinite(vs):
            fixed = _deaths_fixed(groups)
            out.append(Claim("general", "cooperative has a lower variance of victims found (0.134 vs "
                             "3.10) and deceased (0.345 vs 2.22) than selfish",
                             f"found {vc:.3g} vs {vs:.3g}, deceased {dc:.3g} vs {ds:.3g} ({n} runs)"
                             + (f"; {_FIXED}" if fixed else ""),
                             ("agrees (found)" if vc < vs else "disagrees (found)") if fixed
                             else _direction([vc < vs, dc < ds])))
        else:
            out.append(Claim("general", "cooperative has a lower variance of victims found and "
                             "deceased than selfish", "one run only", "not measurable"))
        sc, hc = first_detections(c["cooperative"])
        ss, hs = first_detections(c["selfish"])
        if len(sc) and len(ss):
            ok = [abs(np.mean(sc) - np.mean(ss)) <= 0.15 * max(np.mean(ss), 1.0),
                  abs(np.mean(hc) - np.mean(hs)) <= 0.15 * max(np.mean(hs), 1.0)]
            out.append(Claim("general", "cooperative and selfish detect victims equally early and "
                             "in equal health (tolerance here: 15 %)",
                             f"mean detection step {np.mean(sc):.1f} vs {np.mean(ss):.1f}, "
                             f"mean health {np.mean(hc):.1f} vs {np.mean(hs):.1f}", _direction(ok)))
    if {"cooperative", "pure_mpc"} <= has:
        tc, tp = _mean(c["cooperative"], "mean_decision_time_s"), _mean(c["pure_mpc"], "mean_decision_time_s")
        ratio = tc / tp
        out.append(Claim("general", "cooperative decides in about half the time of pure MPC "
                         "(4.5 s vs 8.6 s per step)", f"{tc:.3g} s vs {tp:.3g} s: ratio {ratio:.2f}",
                         ("agrees" if 0.25 <= ratio <= 1.0 else "direction only") if ratio < 1
                         else "disagrees"))
    if {"cooperative", "selfish"} <= has:
        tc, ts = _mean(c["cooperative"], "mean_decision_time_s"), _mean(c["selfish"], "mean_decision_time_s")
        out.append(Claim("general", "cooperative decides slower than selfish (4.5 s vs 3.2 s per step)",
                         f"{tc:.3g} s vs {ts:.3g} s: ratio {tc / ts:.2f}",
                         "agrees" if tc > ts else "disagrees"))
        kc, ks = _mean(c["cooperative"], "conflict_steps"), _mean(c["selfish"], "conflict_steps")
        out.append(Claim("general", "fewer search-conflict steps with cooperative than selfish",
                         f"{kc:.1f} vs {ks:.1f} steps (mean)", "agrees" if kc < ks else "disagrees"))
    fast = [k for k in ("acs", "exhaustive") if k in has]
    slow = [k for k in ("cooperative", "selfish", "pure_mpc") if k in has]
    if fast and slow:
        t = {k: _mean(c[k], "mean_decision_time_s") for k in (*fast, *slow)}
        out.append(Claim("general", "ACS and exhaustive decide in about 0 s, far faster than the others",
                         ", ".join(f"{k} {v:.3g} s" for k, v in t.items()),
                         _direction([t[f] < 0.1 * t[s] for f in fast for s in slow])))
    return out


def case_claims(case: int, groups: list[Group]) -> list[Claim]:
    """The claims of one structured case (section 4.3), cooperative against selfish."""
    c = _by_controller(groups)
    if not {"cooperative", "selfish"} <= c.keys():
        return []
    where = f"case {case}"
    out = []
    rc, rs = representative(c["cooperative"]), representative(c["selfish"])
    sc, ss = rc.timeseries["total_certainty"], rs.timeseries["total_certainty"]
    if case in CASE_CERTAINTY:
        target, text = CASE_CERTAINTY[case]
        rel = 100.0 * (sc[-1] / ss[-1] - 1.0)
        gain_c, gain_s = sc[-1] - sc[0], ss[-1] - ss[0]
        gain = f"{gain_c / gain_s:.2f}x" if gain_s > 0 else "n/a"
        out.append(Claim(where, f"cooperative final scan certainty {text} vs selfish",
                         f"S(T) {sc[-1]:.1f} vs {ss[-1]:.1f}: {rel:+.1f} %; certainty gained "
                         f"{gain_c:.1f} vs {gain_s:.1f}: {gain}",
                         _magnitude(rel, target)))
    if case in CASE_DETECTED:
        want_c, want_s, story = CASE_DETECTED[case]

        def got(run) -> tuple[frozenset[str], str]:
            vs = case_victims(run)
            found = frozenset(f"v{v.index + 1}" for v in vs if v.detection_step is not None)
            text = ", ".join(f"v{v.index + 1} by {v.detected_by}" for v in vs if v.detected_by) or "none"
            return found, text

        fc, tc = got(rc)
        fs, ts = got(rs)
        ok = [fc == want_c, fs == want_s]
        out.append(Claim(where, story, f"selfish: {ts}; cooperative: {tc}", _direction(ok)))
    if case == 5:
        dc = int(rc.metrics["victims_deceased"])
        ds = int(rs.metrics["victims_deceased"])
        vc = [v.visits for v in case_victims(rc)]
        twice = "n/a" if any(v is None for v in vc) else str(sum(v > 1 for v in vc))
        text = (f"deceased cooperative {dc}, selfish {ds}; victims visited more than once with "
                f"cooperative: {twice}")
        ok = [twice == "0"] if _deaths_fixed(groups) else [dc == 0, ds >= 1, twice == "0"]
        if _deaths_fixed(groups):
            text += f"; {_FIXED}"
        out.append(Claim(where, "cooperative: no victim deceased and none visited twice; selfish: "
                         "1 deceased", text, _direction(ok)))
    return out
