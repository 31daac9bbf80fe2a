"""The structured cases of section 4.3: paths side by side and the detection table (Table 6).

A scenario is treated as a case when its name or the study's name names a
numbered case (``case3``, ``case-3``, ``case_3``), or when it was run with a
single seed and at most two controllers.
The table counts a *visit* each time a robot comes to share a cell with a victim
(a step at which it shares the cell and did not at the step before; step 0
counts when a robot starts on a victim), summed over the robots, from
trajectories.csv and the victims' track in victims.csv.  Without victims.csv it
falls back to the placed positions when the victims cannot move
(``stay_probability: 1`` and no random victims) and leaves the visits empty
otherwise.  Robots are called a1, a2, ... and victims v1, v2, ... (1-based, as
the paper); the files of a run number them from 0.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
from matplotlib.patches import Circle

from saropt.plots import ROBOT_COLOURS as _ROBOT_COLOURS
from saropt.plots import figure_png, new_figure
from saropt.studies.aggregate import Group, RunData

__all__ = [
    "CASE_COLUMNS",
    "CaseVictim",
    "case_number",
    "case_paths_figure",
    "case_rows",
    "case_victims",
    "is_case",
    "representative",
]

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
    rows = []
    for g in groups:
        run = representative(g)
        for cv in case_victims(run):
            rows.append({"scenario": scenario, "label": g.label, "seed": run.seed,
                         "victim": f"v{cv.index + 1}", "initial_health": cv.initial_health,
                         "health_at_end": cv.health_at_end, "visits": cv.visits,
                         "detection_step": cv.detection_step,
                         "health_at_detection": cv.health_at_detection, "detected_by": cv.detected_by})
    return rows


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
