"""The structured cases' narratives (section 4.3) as checkable statements, run by run.

Each case's text says who detects whom at which step, which sub-area each robot
goes to, which victims are visited twice and who dies.  Here each such statement
is a :class:`StoryElement`: a predicate on one run, with what the paper says it
is under the selfish and under the cooperative controller (``None``: the paper
does not say).  A study of a case gives, per element and controller, in how many
seeds it holds ("a1 detects v2: cooperative 17/20, selfish 2/20"); where the
paper contrasts the controllers (true for one, false for the other) the per-seed
indicators are compared as any other paired claim (see
:mod:`saropt.studies.stats`), and where it does not, only the frequencies are
given.  Elements that need two runs of the same seed (``v1 is detected equally
fast with both controllers``) are :class:`PairElement`.

Robots are a1, a2 (indices 0, 1) and victims v1, v2, ... (indices 0, 1, ...), as
in the paper; sub-area E'k is the k-th region of ``initial_certainty.regions``
in the case file (the case files list them in the paper's order).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from saropt.studies.aggregate import Group, RunData
from saropt.studies.claims import Claim, _by_controller, _short
from saropt.studies.stats import compare

__all__ = [
    "CASE_CERTAINTY",
    "CASE_STEPS",
    "PAPER_TABLE6",
    "PairElement",
    "StoryElement",
    "case_claims",
    "narrative",
    "story_elements",
    "story_rows",
    "table6_rows",
]

CASE_STEPS = {1: 9, 2: 9, 3: 10, 4: 10, 5: 35}
"""Steps the paper shows for each case."""

CASE_CERTAINTY: dict[int, tuple[float, str]] = {
    1: (17.2, "+17.2 %"), 2: (300.0, "almost 4 times (+300 %)"), 3: (18.7, "+18.7 %"),
    4: (29.8, "+29.8 %"), 5: (27.6, "+27.6 %"),
}
"""case -> the paper's increase of cooperative's final total scan certainty over selfish's."""

PAPER_TABLE6: dict[str, dict[str, tuple[float, int, int | None]]] = {
    "selfish": {"v1": (6.94, 0, None), "v2": (24.9, 2, 10), "v3": (17.97, 2, 3), "v4": (0.0, 0, None),
                "v5": (6.94, 0, None), "v6": (6.94, 0, None)},
    "cooperative": {"v1": (6.94, 0, None), "v2": (17.2, 1, 22), "v3": (14.34, 2, 8), "v4": (6.03, 1, 11),
                    "v5": (21.87, 1, 15), "v6": (11.15, 1, 30)},
}
"""Table 6 (case 5): victim -> (health state at the end, number of visits, detection step)."""


# --- what a run did ---------------------------------------------------------------------------


def detections(run: RunData) -> dict[tuple[int, int], int]:
    """(victim, robot) -> the step robot first shared the victim's cell."""
    out: dict[tuple[int, int], int] = {}
    for d in run.metrics["detections"]:
        key = (int(d["victim"]), int(d["robot"]))
        out[key] = min(out.get(key, d["step"]), d["step"])
    return out


def det(run: RunData, victim: int, robot: int | None = None) -> int | None:
    """First detection step of ``victim`` (by ``robot``, or by any robot), None if never."""
    steps = [k for (v, i), k in detections(run).items() if v == victim and robot in (None, i)]
    return min(steps) if steps else None


def _victim_cells(run: RunData) -> np.ndarray | None:
    track = run.victim_track
    return None if track is None else track[0]


def visits(run: RunData) -> np.ndarray:
    """Visits per victim: robot-steps that begin a shared cell, summed over robots (as cases.py)."""
    from saropt.studies.cases import case_victims

    return np.array([cv.visits if cv.visits is not None else 0 for cv in case_victims(run)], dtype=int)


def regions(run: RunData) -> list[tuple[int, int, int, int]]:
    """The case's sub-areas E'1, E'2, ... as ``(x0, y0, x1, y1)``."""
    ic = run.scenario_data.get("initial_certainty", {}) or {}
    return [tuple(r["rectangle"]) for r in ic.get("regions", []) or []]


def steps_in(run: RunData, robot: int, region: int) -> int:
    """Steps (after step 0) robot ``robot`` spends inside sub-area E'(region + 1)."""
    regs = regions(run)
    if region >= len(regs):
        return 0
    x0, y0, x1, y1 = regs[region]
    p = run.trajectories[1:, robot]
    return int(((p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)).sum())


def final_health(run: RunData) -> np.ndarray:
    return np.asarray(run.final_state["victim_health"], dtype=float)


def _same_path_after_both_visit(run: RunData, victim: int) -> bool:
    a, b = det(run, victim, 0), det(run, victim, 1)
    if a is None or b is None:
        return False
    p = run.trajectories
    k = max(a, b)
    return bool((p[k:, 0] == p[k:, 1]).all())


# --- the elements -----------------------------------------------------------------------------


@dataclass(frozen=True)
class StoryElement:
    """A statement of a case's narrative: ``holds(run)``, and what the paper says of it."""

    key: str
    text: str
    selfish: bool | None
    cooperative: bool | None
    holds: Callable[[RunData], bool]

    @property
    def contrast(self) -> bool:
        """True where the paper says it holds for one controller and not the other."""
        return None not in (self.selfish, self.cooperative) and self.selfish != self.cooperative


@dataclass(frozen=True)
class PairElement:
    """A statement about the selfish and the cooperative run of one seed."""

    key: str
    text: str
    holds: Callable[[RunData, RunData], bool]


def _e(key, text, s, c, fn) -> StoryElement:
    return StoryElement(key, text, s, c, fn)


def story_elements(case: int) -> tuple[list[StoryElement], list[PairElement]]:
    """The narrative of ``case`` (1-5) as elements (see the module docstring)."""
    if case == 1:
        return [
            _e("v1_both_at_3", "v1 detected by both robots at step 3", True, False,
               lambda r: det(r, 0, 0) == 3 and det(r, 0, 1) == 3),
            _e("a2_v1_at_3", "a2 detects v1 at step 3", True, True, lambda r: det(r, 0, 1) == 3),
            _e("a1_v2", "a1 detects v2 (is redirected to v2)", False, True,
               lambda r: det(r, 1, 0) is not None),
            _e("a1_v2_at_5", "a1 detects v2 at step 5", False, True, lambda r: det(r, 1, 0) == 5),
            _e("v2_found", "v2 is detected", False, True, lambda r: det(r, 1) is not None),
        ], []
    if case == 2:
        return [
            _e("both_v1_at_4", "both robots visit v1 at step 4", True, False,
               lambda r: det(r, 0, 0) == 4 and det(r, 0, 1) == 4),
            _e("a2_v1_at_4", "a2 visits v1 at step 4", True, True, lambda r: det(r, 0, 1) == 4),
            _e("a1_skips_v1", "a1 never visits v1", False, True, lambda r: det(r, 0, 0) is None),
            _e("a1_in_E", "a1 enters E'", None, True, lambda r: steps_in(r, 0, 0) > 0),
            _e("same_paths", "after both visited v1 the robots follow identical paths", True, False,
               lambda r: _same_path_after_both_visit(r, 0)),
        ], [PairElement("v1_equally_fast", "v1 is first detected at the same step with both "
                        "controllers", lambda s, c: det(s, 0) is not None and det(s, 0) == det(c, 0))]
    if case == 3:
        return [
            _e("a1_v1_at_2", "a1 detects v1 at step 2", True, False, lambda r: det(r, 0, 0) == 2),
            _e("a2_v1_at_5", "a2 detects v1 at step 5", True, True, lambda r: det(r, 0, 1) == 5),
            _e("v2_found", "v2 is detected", False, True, lambda r: det(r, 1) is not None),
            _e("a1_v2_at_10", "a1 detects v2 at step 10", False, True, lambda r: det(r, 1, 0) == 10),
        ], []
    if case == 4:
        return [
            _e("a1_E1", "a1 enters E'1", True, True, lambda r: steps_in(r, 0, 0) > 0),
            _e("a2_E1", "a2 enters E'1", True, None, lambda r: steps_in(r, 1, 0) > 0),
            _e("a2_E2", "a2 enters E'2", False, True, lambda r: steps_in(r, 1, 1) > 0),
            _e("a2_mostly_E2", "a2 spends more steps in E'2 than in E'1", False, True,
               lambda r: steps_in(r, 1, 1) > steps_in(r, 1, 0)),
        ], []
    if case == 5:
        return [
            _e("both_v3", "both robots visit v3", True, False,
               lambda r: det(r, 2, 0) is not None and det(r, 2, 1) is not None),
            _e("both_v2", "both robots visit v2", True, False,
               lambda r: det(r, 1, 0) is not None and det(r, 1, 1) is not None),
            _e("two_double", "exactly 2 victims visited twice or more", True, False,
               lambda r: int((visits(r) >= 2).sum()) == 2),
            _e("none_double", "no victim visited twice", False, True,
               lambda r: int((visits(r) >= 2).sum()) == 0),
            _e("four_undetected", "exactly 4 victims undetected", True, False,
               lambda r: sum(det(r, v) is None for v in range(len(final_health(r)))) == 4),
            _e("only_v1_undetected", "v1 is the only undetected victim", False, True,
               lambda r: [v for v in range(len(final_health(r))) if det(r, v) is None] == [0]),
            _e("v4_dies", "v4 dies", True, False, lambda r: final_health(r)[3] <= 0),
            _e("none_dies", "no victim dies", False, True, lambda r: bool((final_health(r) > 0).all())),
            _e("a1_v4", "a1 detects v4", False, True, lambda r: det(r, 3, 0) is not None),
            _e("a2_v3", "a2 detects v3", True, True, lambda r: det(r, 2, 1) is not None),
            _e("v5_v6_found", "v5 and v6 are detected", False, True,
               lambda r: det(r, 4) is not None and det(r, 5) is not None),
        ], []
    return [], []


# --- narrative and tables ---------------------------------------------------------------------


def narrative(run: RunData) -> str:
    """Who detected whom when, sub-areas visited, double visits and deaths, in one line."""
    dets = sorted(detections(run).items(), key=lambda kv: (kv[1], kv[0][1]))
    who = ", ".join(f"a{i + 1} v{v + 1}@{k}" for (v, i), k in dets) or "no detections"
    n_rob = run.trajectories.shape[1]
    regs = regions(run)
    areas = []
    for i in range(n_rob):
        spent = [(f"E'{j + 1}", steps_in(run, i, j)) for j in range(len(regs))]
        spent = [f"{name} {n}" for name, n in spent if n]
        if regs:
            areas.append(f"a{i + 1}: " + (", ".join(spent) if spent else "none"))
    vis = visits(run)
    twice = [f"v{v + 1}" for v in np.flatnonzero(vis >= 2)]
    dead = [f"v{v + 1}" for v in np.flatnonzero(final_health(run) <= 0)]
    out = f"detections: {who}"
    if areas:
        out += f"; steps in sub-areas: {'; '.join(areas)}"
    out += (f"; visited twice or more: {', '.join(twice) or 'none'}; "
            f"dead at the end: {', '.join(dead) or 'none'}")
    return out


def _pairs(groups: list[Group]) -> tuple[dict[int, RunData], dict[int, RunData]] | None:
    c = _by_controller(groups)
    if not {"cooperative", "selfish"} <= c.keys():
        return None
    return ({r.seed: r for r in c["selfish"].runs}, {r.seed: r for r in c["cooperative"].runs})


def story_rows(scenario: str, case: int, groups: list[Group]) -> list[dict]:
    """One row per (controller, seed): every element's value and the narrative."""
    elements, _ = story_elements(case)
    rows = []
    for g in groups:
        if g.controller not in ("selfish", "cooperative"):
            continue
        for r in sorted(g.runs, key=lambda r: r.seed):
            row = {"scenario": scenario, "label": g.label, "seed": r.seed}
            for e in elements:
                row[e.key] = int(bool(e.holds(r)))
            row["narrative"] = narrative(r)
            rows.append(row)
    return rows


def table6_rows(groups: list[Group]) -> list[dict]:
    """Case 5: Table 6 beside each seed's run (health at the end, visits, detection step)."""
    c = _by_controller(groups)
    rows = []
    for ctrl in ("selfish", "cooperative"):
        if ctrl not in c:
            continue
        for r in sorted(c[ctrl].runs, key=lambda r: r.seed):
            vis, health = visits(r), final_health(r)
            for v, (ph, pv, pk) in PAPER_TABLE6[ctrl].items():
                idx = int(v[1:]) - 1
                if idx >= len(health):
                    continue
                k = det(r, idx)
                story = k == pk
                rows.append({"label": ctrl, "seed": r.seed, "victim": v, "paper_health": ph,
                             "health": float(health[idx]), "paper_visits": pv, "visits": int(vis[idx]),
                             "paper_detection_step": pk, "detection_step": k,
                             "story_matches": int(story),
                             "health_matches": int(story and abs(float(health[idx]) - ph) <= 0.01)})
    return rows


# --- claims -----------------------------------------------------------------------------------


def _said(value: bool | None) -> str:
    return "not said" if value is None else "yes" if value else "no"


def case_claims(case: int, groups: list[Group]) -> list[Claim]:
    """The claims of one structured case: certainty, every story element, Table 6 (case 5)."""
    pair = _pairs(groups)
    if pair is None:
        return []
    sel, coop = pair
    seeds = sorted(set(sel) & set(coop))
    need = CASE_STEPS.get(case, 0)
    c = _by_controller(groups)
    reason = _short([c["selfish"], c["cooperative"]], need)
    where = f"case {case}"
    out: list[Claim] = []
    if case in CASE_CERTAINTY:
        target, text = CASE_CERTAINTY[case]
        fs = {s: float(sel[s].timeseries["total_certainty"][-1]) for s in seeds}
        fc = {s: float(coop[s].timeseries["total_certainty"][-1]) for s in seeds}
        gs = {s: fs[s] - float(sel[s].timeseries["total_certainty"][0]) for s in seeds}
        gc = {s: fc[s] - float(coop[s].timeseries["total_certainty"][0]) for s in seeds}
        rel = 100.0 * (np.mean(list(fc.values())) / np.mean(list(fs.values())) - 1.0)
        gain = np.mean(list(gs.values()))
        out.append(Claim(
            f"case{case}_certainty", where, f"cooperative's final total scan certainty {text} "
            "over selfish's",
            [compare("final total scan certainty S(T): C vs S", fc, fs, +1, reason=reason)],
            f"mean S(T) C {np.mean(list(fc.values())):.1f}, S {np.mean(list(fs.values())):.1f}: "
            f"{rel:+.1f} %; certainty gained C {np.mean(list(gc.values())):.1f}, S {gain:.1f}: "
            + (f"{np.mean(list(gc.values())) / gain:.2f}x" if gain > 0 else "n/a"),
            "with 200 of 225 cells certain at the start, S(T) cannot grow 4-fold: the text's "
            "'almost 4 times' fits the certainty gained, not the total" if case == 2 else ""))
    elements, pairs = story_elements(case)
    n = len(seeds)
    for e in elements:
        ks = sum(bool(e.holds(sel[s])) for s in seeds)
        kc = sum(bool(e.holds(coop[s])) for s in seeds)
        paper = f"selfish: {_said(e.selfish)}, cooperative: {_said(e.cooperative)}"
        parts = []
        if e.contrast:
            ic = {s: float(e.holds(coop[s])) for s in seeds}
            is_ = {s: float(e.holds(sel[s])) for s in seeds}
            parts = [compare(f"'{e.text}' (1/0 per seed): C vs S", ic, is_,
                             +1 if e.cooperative else -1, reason=reason)]
        note = ""
        if case == 5 and e.key == "none_double":
            note = ("Table 6 shows v3 visited twice under the cooperative controller, the text says "
                    "no victim is visited twice")
        out.append(Claim(f"case{case}_{e.key}", where, f"{e.text} ({paper})", parts,
                         f"holds in selfish {ks}/{n}, cooperative {kc}/{n}", note,
                         verdict="" if parts else "frequency only"))
    for pe in pairs:
        k = sum(bool(pe.holds(sel[s], coop[s])) for s in seeds)
        out.append(Claim(f"case{case}_{pe.key}", where, pe.text, [], f"holds in {k}/{n} seeds",
                         verdict="frequency only"))
    if case == 5:
        rows = table6_rows(groups)
        story = [r for r in rows if r["story_matches"]]
        ok = sum(r["health_matches"] for r in story)
        out.append(Claim(
            "case5_table6", where, "Table 6: health state of each victim at the end (the health at "
            "detection, frozen) where the detection step is the paper's", [],
            f"{len(story)} of {len(rows)} (victim, controller, seed) entries have the paper's "
            f"detection step (or both undetected); of these, {ok} have the paper's health state "
            "(within 0.01)", "Table 6 lists v3 with 2 visits under the cooperative controller, "
            "against 'no victim is visited twice' in the text", verdict="frequency only"))
    return out
