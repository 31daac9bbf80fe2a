"""The structured cases of section 4.3: paths side by side, the detection table (Table 6) and
the paper's narratives as predicates on a run.

A scenario is a case when its name or the study's names a numbered case (``case3``,
``case-3``, ``case_3``), or when it ran with a single seed and at most two controllers.  A
*visit* is a step at which a robot comes to share a victim's cell (step 0 counts when it
starts there), summed over the robots, from trajectories.csv and victims.csv; without
victims.csv the placed positions serve when the victims cannot move, else visits are empty.

Each statement of a case's narrative (who detects whom when, which sub-area each robot goes
to, double visits, deaths) is a predicate (:data:`PREDICATES`) named by its key in
``claims/cases.yaml``; statements about a seed's selfish and cooperative runs together are
:data:`PAIR_PREDICATES`.  Robots are a1, a2, ..., victims v1, v2, ... (the files count from
0); sub-area E'k is the k-th region of ``initial_certainty.regions``.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from matplotlib.patches import Circle

from saropt.plots import ROBOT_COLOURS as _ROBOT_COLOURS
from saropt.plots import figure_png, new_figure
from saropt.studies.aggregate import Group, RunData
from saropt.studies.claims import claims_data

__all__ = ["CASE_COLUMNS", "PAIR_PREDICATES", "PAPER_TABLE6", "PREDICATES", "CaseVictim",
           "case_number", "case_paths_figure", "case_rows", "case_victims", "is_case", "narrative",
           "representative", "story_keys", "story_rows",
           "table6_rows"]

CASE_COLUMNS = ("scenario", "label", "seed", "victim", "initial_health", "health_at_end", "visits",
                "detection_step", "health_at_detection", "detected_by")
_CASE = re.compile(r"(?<![a-z])case[-_ ]?(\d+)", re.IGNORECASE)


def is_case(study_name: str, scenario: str, groups: list[Group]) -> bool:
    """Whether ``scenario`` of a study is a structured case (see the module docstring)."""
    if case_number(scenario, study_name) is not None:
        return True
    seeds = {r.seed for g in groups for r in g.runs}
    return len(seeds) == 1 and len(groups) <= 2


def case_number(*names: str) -> int | None:
    """The paper's case number named in ``names`` (``case3``, ``case-3`` ...), or None."""
    for n in names:
        m = _CASE.search(n)
        if m:
            return int(m.group(1))
    return None


def representative(g: Group) -> RunData:
    """The run a case figure shows: the smallest seed."""
    return min(g.runs, key=lambda r: r.seed)


@dataclass(frozen=True)
class CaseVictim:
    """One victim in one run: the paper's Table 6 row."""

    index: int
    initial_health: float
    health_at_end: float
    visits: int | None
    detection_step: int | None
    health_at_detection: float | None
    detected_by: str
    start: tuple[int, int]
    track: np.ndarray | None


def _static_track(run: RunData, steps: int) -> np.ndarray | None:
    vic = run.info.get("scenario_data", {}).get("victims", {}) or {}
    placed = vic.get("placed", []) or []
    if vic.get("stay_probability", 0.6) != 1.0 or vic.get("random_count", 0):
        return None
    cells = np.array([p["position"] for p in placed], dtype=int).reshape(-1, 2)
    return np.repeat(cells[None], steps, axis=0)


def _visits(robots: np.ndarray, victims: np.ndarray) -> np.ndarray:
    """Visits per victim: robot-steps that begin a shared cell, summed over robots."""
    n = min(len(robots), len(victims))
    shared = (robots[:n, :, None, :] == victims[:n, None, :, :]).all(axis=3)  # (T, N, V)
    before = np.concatenate([np.zeros_like(shared[:1]), shared[:-1]], axis=0)
    return (shared & ~before).sum(axis=(0, 1))


def case_victims(run: RunData) -> list[CaseVictim]:
    """Every victim of ``run`` with health, visits and its first detection."""
    robots = run.trajectories
    track = run.victim_track
    final_health = np.asarray(run.final_state.get("victim_health", np.zeros(0)), dtype=float)
    if track is not None:
        cells, health = track
        initial = health[0]
    else:
        cells = _static_track(run, len(robots))
        placed = run.info.get("scenario_data", {}).get("victims", {}).get("placed", []) or []
        initial = np.array([p["health"] for p in placed] + [np.nan] * (len(final_health) - len(placed)))
    visits = _visits(robots, cells) if cells is not None else None
    starts = cells[0] if cells is not None else np.asarray(run.final_state["victim_positions"])
    dets: dict[int, list[dict]] = {}
    for d in sorted(run.metrics["detections"], key=lambda d: (d["step"], d["robot"])):
        dets.setdefault(d["victim"], []).append(d)
    out = []
    for v in range(len(final_health)):
        mine = dets.get(v, [])
        out.append(CaseVictim(
            index=v, initial_health=float(initial[v]), health_at_end=float(final_health[v]),
            visits=None if visits is None else int(visits[v]),
            detection_step=mine[0]["step"] if mine else None,
            health_at_detection=mine[0]["health"] if mine else None,
            detected_by="; ".join(f"a{d['robot'] + 1}@{d['step']}" for d in mine),
            start=(int(starts[v][0]), int(starts[v][1])),
            track=None if cells is None else cells[:, v],
        ))
    return out


def case_rows(scenario: str, groups: list[Group]) -> list[dict]:
    """The detection table of a case, one row per (label, victim)."""
    return [dict(vars(cv), scenario=scenario, label=g.label, seed=run.seed, victim=f"v{cv.index + 1}")
            for g in groups for run in [representative(g)] for cv in case_victims(run)]


def _panel(ax, run: RunData, label: str) -> object:
    fs = run.final_state
    c0 = np.asarray(fs["initial_certainty"], dtype=float)
    obst = np.asarray(fs["obstacles"], dtype=bool)
    lx, ly = c0.shape
    ext = (-0.5, lx - 0.5, -0.5, ly - 0.5)
    im = ax.imshow(c0.T, origin="lower", cmap="Blues", vmin=0, vmax=1, extent=ext, alpha=0.75)
    rgba = np.zeros((ly, lx, 4))
    rgba[obst.T] = (0, 0, 0, 1)
    ax.imshow(rgba, origin="lower", extent=ext, interpolation="nearest")
    if max(lx, ly) <= 40:
        ax.set_xticks(np.arange(-0.5, lx, 1), minor=True)
        ax.set_yticks(np.arange(-0.5, ly, 1), minor=True)
        ax.grid(which="minor", color="white", lw=0.3, alpha=0.6)
    victims = case_victims(run)
    box = {"boxstyle": "round,pad=0.15", "fc": "white", "alpha": 0.8, "lw": 0}
    for cv in victims:
        colour = "limegreen" if cv.detection_step is not None else "red"
        if cv.track is not None and (cv.track != cv.track[0]).any():
            ax.plot(cv.track[:, 0], cv.track[:, 1], ":", color=colour, lw=1)
            ax.plot(*cv.track[-1], "*", mfc="none", mec=colour, ms=13)
        ax.plot(*cv.start, "*", color=colour, mec="k", mew=0.6, ms=16, zorder=9)
        left = cv.start[0] > lx - 4
        text = f"v{cv.index + 1} ({cv.initial_health:.0f})"
        if cv.detection_step is not None:
            text += f"\nk={cv.detection_step}"
        ax.annotate(text, cv.start, textcoords="offset points", xytext=(-8 if left else 8, 4),
                    ha="right" if left else "left", fontsize=7.5, weight="bold", zorder=10, bbox=box)
    paths = run.trajectories
    robots = run.info.get("scenario_data", {}).get("robots", [])
    n = paths.shape[1]
    for i in range(n):
        colour = _ROBOT_COLOURS[i % len(_ROBOT_COLOURS)]
        off = 0.14 * (i - (n - 1) / 2)
        p = paths[:, i].astype(float) + off
        ax.plot(p[:, 0], p[:, 1], "-", color=colour, lw=2.2, alpha=0.9, zorder=7,
                label=f"a{i + 1}" + (f" (r_p {robots[i]['perception_radius']}, eta {robots[i]['eta']})"
                                     if i < len(robots) else ""))
        ax.plot(p[1:, 0], p[1:, 1], ".", color=colour, ms=5, zorder=7)
        ax.plot(p[0, 0], p[0, 1], "o", color=colour, mec="k", ms=10, zorder=8)
        ax.annotate(f"a{i + 1}", (p[0, 0], p[0, 1]), textcoords="offset points", xytext=(-7, -17),
                    fontsize=8, color=colour, weight="bold", zorder=10, bbox=box)
        ax.plot(p[-1, 0], p[-1, 1], "s", color=colour, mec="k", ms=8, zorder=8)
        if i < len(robots):
            ax.add_patch(Circle(tuple(paths[0, i]), robots[i]["perception_radius"], fill=False,
                                    ls=":", color=colour, lw=1.2, zorder=4))
    m = run.metrics
    ax.set_xlim(-0.5, lx - 0.5)
    ax.set_ylim(-0.5, ly - 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(f"{label}\n{m['steps']} steps, final certainty {m['final_certainty_percent']:.1f} %, "
                 f"found {m['victims_found']}/{m['victims_total']}", fontsize=9)
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, -0.1), fontsize=7, ncol=2, frameon=False)
    return im


def case_paths_figure(scenario: str, groups: list[Group]) -> bytes:
    """The robots' paths per label, side by side, on the initial certainty map."""
    lx, ly = np.asarray(representative(groups[0]).final_state["initial_certainty"]).shape
    n = len(groups)
    tall = ly > 1.4 * lx
    w = 4.8 * lx / max(lx, ly) + 1.5 if not tall else 3.6
    h = 4.8 * ly / max(lx, ly) + 1.6
    fig = new_figure((w * n + 0.8, h))
    axes = fig.subplots(1, n, squeeze=False)
    im = None
    for ax, g in zip(axes[0], groups):
        im = _panel(ax, representative(g), g.label)
    fig.colorbar(im, ax=list(axes[0]), fraction=0.025, pad=0.02, label="initial scan certainty")
    fig.suptitle(f"{scenario}: robots' paths on the initial certainty map (black: obstacles)\n"
                 "star: victim (initial health; k = first detection; green detected, red not); "
                 "circle: start and perception field; square: end", fontsize=8.5)
    return figure_png(fig)


PAPER_TABLE6: dict[str, dict[str, tuple[float, int, int | None]]] = {
    ctrl: {v: tuple(row) for v, row in t.items()}
    for ctrl, t in claims_data("cases")["cases"][5]["table6"].items()}
"""Table 6 (case 5): victim -> (health state at the end, number of visits, detection step)."""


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


def visits(run: RunData) -> np.ndarray:
    """Visits per victim: robot-steps that begin a shared cell, summed over robots (as cases.py)."""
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


def story_keys(case: int, kind: str = "stories") -> list[str]:
    """The story elements of ``case`` in the order of claims/cases.yaml (``kind="pairs"``: those
    about a seed's selfish and cooperative run together)."""
    return [e["key"] for e in (claims_data("cases")["cases"].get(case) or {}).get(kind, [])]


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
            for k in story_keys(case, "pairs"):  # the seed's pair, the same value in both rows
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


