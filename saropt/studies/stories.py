"""The structured cases' narratives (section 4.3) as predicates on a run.

Each case's text says who detects whom at which step, which sub-area each robot
goes to, which victims are visited twice and who dies.  Each such statement is a
predicate here (:data:`PREDICATES`), named by the key that ``claims/cases.yaml``
gives it beside the paper's words and its yes/no per controller; the claims module
judges how often it holds.  Statements about the selfish and the cooperative run of
one seed are :data:`PAIR_PREDICATES`.

Robots are a1, a2 (indices 0, 1) and victims v1, v2, ... (indices 0, 1, ...), as
in the paper; sub-area E'k is the k-th region of ``initial_certainty.regions``
in the case file (the case files list them in the paper's order).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from saropt.studies.aggregate import Group, RunData
from saropt.studies.claims import claims_data

__all__ = [
    "PAIR_PREDICATES",
    "PAPER_TABLE6",
    "PREDICATES",
    "narrative",
    "story_keys",
    "story_predicates",
    "story_rows",
    "table6_rows",
]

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


def _n_undetected(r: RunData) -> list[int]:
    return [v for v in range(len(final_health(r))) if det(r, v) is None]


PREDICATES: dict[str, Callable[[RunData], bool]] = {
    # case 1
    "v1_both_at_3": lambda r: det(r, 0, 0) == 3 and det(r, 0, 1) == 3,
    "a2_v1_at_3": lambda r: det(r, 0, 1) == 3,
    "a1_v2": lambda r: det(r, 1, 0) is not None,
    "a1_v2_at_5": lambda r: det(r, 1, 0) == 5,
    "v2_found": lambda r: det(r, 1) is not None,
    # case 2
    "both_v1_at_4": lambda r: det(r, 0, 0) == 4 and det(r, 0, 1) == 4,
    "a2_v1_at_4": lambda r: det(r, 0, 1) == 4,
    "a1_skips_v1": lambda r: det(r, 0, 0) is None,
    "a1_in_E": lambda r: steps_in(r, 0, 0) > 0,
    "same_paths": lambda r: _same_path_after_both_visit(r, 0),
    # case 3
    "a1_v1_at_2": lambda r: det(r, 0, 0) == 2,
    "a2_v1_at_5": lambda r: det(r, 0, 1) == 5,
    "a1_v2_at_10": lambda r: det(r, 1, 0) == 10,
    # case 4
    "a1_E1": lambda r: steps_in(r, 0, 0) > 0,
    "a2_E1": lambda r: steps_in(r, 1, 0) > 0,
    "a2_E2": lambda r: steps_in(r, 1, 1) > 0,
    "a2_mostly_E2": lambda r: steps_in(r, 1, 1) > steps_in(r, 1, 0),
    # case 5
    "both_v3": lambda r: det(r, 2, 0) is not None and det(r, 2, 1) is not None,
    "both_v2": lambda r: det(r, 1, 0) is not None and det(r, 1, 1) is not None,
    "two_double": lambda r: int((visits(r) >= 2).sum()) == 2,
    "none_double": lambda r: int((visits(r) >= 2).sum()) == 0,
    "four_undetected": lambda r: len(_n_undetected(r)) == 4,
    "only_v1_undetected": lambda r: _n_undetected(r) == [0],
    "v4_dies": lambda r: final_health(r)[3] <= 0,
    "none_dies": lambda r: bool((final_health(r) > 0).all()),
    "a1_v4": lambda r: det(r, 3, 0) is not None,
    "a2_v3": lambda r: det(r, 2, 1) is not None,
    "v5_v6_found": lambda r: det(r, 4) is not None and det(r, 5) is not None,
}
"""Story predicates by the keys of claims/cases.yaml (the paper's yes/no are there)."""

PAIR_PREDICATES: dict[str, Callable[[RunData, RunData], bool]] = {
    "v1_equally_fast": lambda s, c: det(s, 0) is not None and det(s, 0) == det(c, 0),
}
"""Statements about the selfish (first) and cooperative run of one seed."""


def story_keys(case: int) -> list[str]:
    """The story elements of ``case`` in the order of claims/cases.yaml."""
    spec = claims_data("cases")["cases"].get(case) or {}
    return [e["key"] for e in spec.get("stories", [])]


def pair_keys(case: int) -> list[str]:
    """The elements of ``case`` about a seed's selfish and cooperative run together."""
    spec = claims_data("cases")["cases"].get(case) or {}
    return [e["key"] for e in spec.get("pairs", [])]


def story_predicates(case: int, pair_with: dict[int, RunData] | None = None) -> dict:
    """key -> predicate on a run for the elements of ``case`` (pair elements need the
    selfish run of the same seed, ``pair_with``: seed -> run)."""
    out = {k: PREDICATES[k] for k in story_keys(case)}
    for k in pair_keys(case):
        fn = PAIR_PREDICATES[k]
        out[k] = (lambda r, fn=fn: r.seed in (pair_with or {}) and fn(pair_with[r.seed], r))
    return out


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


def story_rows(scenario: str, case: int, groups: list[Group]) -> list[dict]:
    """One row per (controller, seed): every element's value (a pair element: of the seed's
    selfish and cooperative runs, empty when one is missing) and the narrative."""
    keys = story_keys(case)
    runs = {g.controller: {r.seed: r for r in g.runs} for g in groups}
    rows = []
    for g in groups:
        if g.controller not in ("selfish", "cooperative"):
            continue
        for r in sorted(g.runs, key=lambda r: r.seed):
            row = {"scenario": scenario, "label": g.label, "seed": r.seed}
            for k in keys:
                row[k] = int(bool(PREDICATES[k](r)))
            s, c = (runs.get(x, {}).get(r.seed) for x in ("selfish", "cooperative"))
            for k in pair_keys(case):  # the seed's pair, the same value in both rows
                row[k] = "" if s is None or c is None else int(bool(PAIR_PREDICATES[k](s, c)))
            row["narrative"] = narrative(r)
            rows.append(row)
    return rows


def table6_rows(groups: list[Group]) -> list[dict]:
    """Case 5: Table 6 beside each seed's run (health at the end, visits, detection step)."""
    c = {g.controller: g for g in groups}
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


