"""Per-seed outcomes: the numbers the claims are judged on, one row per run.

A :class:`Scene` holds, for one scenario, controller -> seed -> metric -> value (the
metrics of :data:`METRICS`, for a structured case every story element as 0/1), built from
the tables a report writes (:func:`scenes_from_tables`), so the claims are judged one way,
to those tables' precision; the report writes them to ``outcomes.csv``.  A scene whose
seeds all give the same outcomes has an effective number of seeds of 1 (:attr:`Scene.n_eff`).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.stats import rankdata

from saropt.metrics import RISE_LEVELS
from saropt.studies.results import multi_solver, read_csv

__all__ = ["METRICS", "Scene", "fold_faults", "outcome_rows", "pool_layouts", "run_values",
           "scenes_from_tables"]

METRICS = ("final", *(f"r{lvl}" for lvl in RISE_LEVELS), "found", "deceased", "conflicts",
           "decision_time", "detection_step", "detection_health", "rank")
"""The metrics a claim can name (claims/general.yaml explains each)."""

TIMING = {"decision_time"}
"""Metrics that depend on the machine: left out when asking whether runs vary."""

RANKED = ("cooperative", "selfish", "pure_mpc", "acs", "exhaustive")


def _num(text) -> float:
    return float(text) if text not in ("", None) else float("nan")


def run_values(row: dict, first_detections: Iterable[tuple[float, float]], cpu: bool) -> dict[str, float]:
    """The metrics of one run from its results.csv ``row`` and its first detections
    ``(step, health)``; ``cpu``: decision time in CPU seconds."""
    steps = int(row["steps"])
    out = {"final": _num(row["final_certainty_percent"])}
    for lvl in RISE_LEVELS:
        t = _num(row.get(f"r{lvl}"))
        out[f"r{lvl}"] = t if np.isfinite(t) else float(steps + 1)
    out["found"] = _num(row["victims_found"])
    out["deceased"] = _num(row["victims_deceased"])
    out["conflicts"] = _num(row["conflict_steps"])
    out["decision_time"] = _num(row["mean_decision_cpu_s" if cpu else "mean_decision_time_s"])
    det = np.array(list(first_detections), dtype=float).reshape(-1, 2)
    out["detection_step"] = float(det[:, 0].mean()) if len(det) else float("nan")
    out["detection_health"] = float(det[:, 1].mean()) if len(det) else float("nan")
    return out


@dataclass
class Scene:
    """One scenario's per-seed values: ``values[controller][seed][metric]``."""

    name: str
    values: dict[str, dict[int, dict[str, float]]]
    steps: int
    freezes: bool = True
    case: int | None = None
    profile: str = "saropt"
    notes: list[str] = field(default_factory=list)

    def of(self, controller: str, metric: str) -> dict[int, float]:
        return {s: v.get(metric, float("nan")) for s, v in self.values.get(controller, {}).items()}

    def varies(self, controllers: Iterable[str] | None = None) -> bool:
        """Whether any of ``controllers`` (default: all) has runs that differ between seeds."""
        for c in controllers or self.values:
            seen = {tuple(sorted((k, round(v, 9)) for k, v in row.items()
                                 if k not in TIMING and np.isfinite(v)))
                    for row in self.values.get(c, {}).values()}
            if len(seen) > 1:
                return True
        return False

    @property
    def n_seeds(self) -> int:
        return len({s for rows in self.values.values() for s in rows})

    @property
    def n_eff(self) -> int:
        """Seeds that count: 1 when no run differs from another, else the number of seeds."""
        return self.n_seeds if self.varies() or self.n_seeds <= 1 else 1


def add_ranks(values: dict[str, dict[int, dict[str, float]]]) -> None:
    """Fill metric ``rank``: per seed, the mean over final, found, deceased of each
    controller's rank among those of :data:`RANKED` present (1 best, ties share)."""
    names = [c for c in RANKED if c in values]
    if len(names) < 2:
        return
    seeds = set.intersection(*(set(values[c]) for c in names))
    for s in seeds:
        total = np.zeros(len(names))
        for metric, sign in (("final", -1.0), ("found", -1.0), ("deceased", 1.0)):
            total += rankdata([sign * values[c][s][metric] for c in names], method="average")
        for c, t in zip(names, total / 3):
            values[c][s]["rank"] = float(t)


def _first(detections: Iterable[dict]) -> list[tuple[float, float]]:
    seen: dict[int, tuple[float, float]] = {}
    for d in sorted(detections, key=lambda d: (d["step"], d["robot"])):
        seen.setdefault(int(d["victim"]), (float(d["step"]), float(d["health"])))
    return list(seen.values())


def scenes_from_tables(d: Path, report: Path, rows: list[dict[str, str]],
                       cases: dict[str, int | None], freezes: dict[str, bool],
                       profiles: dict[str, str]) -> dict[str, Scene]:
    """Scenes from the stored tables of ``d`` (results ``rows``) and of its report folder
    ``report`` (detections.csv, case_stories_<scenario>.csv)."""
    dets: dict[tuple[str, str, int], list[dict]] = {}
    for r in read_csv(report / "detections.csv", missing_ok=True):
        dets.setdefault((r["scenario"], r["controller"], int(r["seed"])), []).append(
            {"victim": int(r["victim"]), "robot": int(r["robot"]), "step": float(r["step"]),
             "health": float(r["health"])})
    start = {(r["scenario"], r["label"]): float(r["mean"])
             for r in read_csv(report / "certainty_over_time.csv", missing_ok=True)
             if r["step"] == "0"}
    several = multi_solver(rows)
    out: dict[str, Scene] = {}
    for scn in dict.fromkeys(r["scenario"] for r in rows):
        mine = [r for r in rows if r["scenario"] == scn and (scn, r["controller"]) not in several]
        if not mine:
            continue
        cpu = all(r.get("mean_decision_cpu_s") not in ("", None) for r in mine)
        story = {(s["label"], int(s["seed"])): s for s in read_csv(report / f"case_stories_{scn}.csv", missing_ok=True)}
        values: dict[str, dict[int, dict[str, float]]] = {}
        for r in mine:
            seed = int(r["seed"])
            row = run_values(r, _first(dets.get((scn, r["controller"], seed), [])), cpu)
            if cases.get(scn) is not None and (scn, r["controller"]) in start:
                row["gained"] = row["final"] - start[(scn, r["controller"])]
            for k, v in story.get((r["controller"], seed), {}).items():
                if k not in ("scenario", "label", "seed", "narrative") and v != "":
                    row[k] = float(v)
            values.setdefault(r["controller"], {})[seed] = row
        add_ranks(values)
        out[scn] = Scene(scn, values, min(int(r["steps"]) for r in mine), freezes.get(scn, True),
                         cases.get(scn), profiles.get(scn, "saropt"))
    return out


OUTCOME_COLUMNS = ("scenario", "controller", "seed")


def outcome_rows(scenes: Iterable[Scene]) -> tuple[list[dict], tuple[str, ...]]:
    """Every scene's per-seed values as table rows, and the columns."""
    rows, cols = [], list(OUTCOME_COLUMNS)
    for sc in scenes:
        for ctrl, seeds in sc.values.items():
            for seed, vals in sorted(seeds.items()):
                rows.append({"scenario": sc.name, "controller": ctrl, "seed": seed, **vals})
                cols += [k for k in vals if k not in cols]
    return rows, tuple(cols)


def _faulty(data: dict) -> bool:
    f = data.get("faults", {}) or {}
    return bool(f.get("supervisor_down") or f.get("solver_error_rate"))


def _core(data: dict) -> dict:
    return {k: v for k, v in data.items() if k not in ("name", "seed", "steps", "controller", "faults")}


def fold_faults(scenes: dict[str, Scene], data: dict[str, dict]) -> None:
    """A cooperative-only scenario with supervisor faults joins the scenario equal to it but for
    its faults and name (``data``: scenario -> its scenario mapping) as the controller
    ``cooperative_faults`` (robustness to a failing supervisor); in place."""
    names = list(data)
    for n in names:
        if n not in scenes or not _faulty(data[n]) or set(scenes[n].values) != {"cooperative"}:
            continue
        base = next((m for m in names if m != n and m in scenes and not _faulty(data[m])
                     and _core(data[m]) == _core(data[n])), None)
        if base is None:
            continue
        faulty, sc = scenes.pop(n), scenes[base]
        values = dict(sc.values, cooperative_faults=faulty.values["cooperative"])
        notes = [*sc.notes, f"`cooperative_faults`: the cooperative runs of scenario `{n}`"]
        scenes[base] = Scene(sc.name, values, min(sc.steps, faulty.steps), sc.freezes, sc.case,
                             sc.profile, notes)


LAYOUT = re.compile(r"^(?P<case>.+?)-L(?P<k>\d+)(?P<rest>.*)$")
"""Scenario names of one case's layouts: ``case4-L3``, ``case4-L3-paper-restarts``."""


def pool_layouts(scenes: dict[str, Scene]) -> dict[str, Scene]:
    """One scene per case and variant pooling its layouts (``<case>-L<k><rest>``), with the
    layout as the unit: a metric's value for a layout is its mean over the layout's seeds,
    a story element holds in a layout where it holds in more than half of its runs."""
    groups: dict[str, list[tuple[int, Scene]]] = {}
    for name, sc in scenes.items():
        m = LAYOUT.match(name)
        if m and sc.case is not None:
            groups.setdefault(f"{m['case']}-layouts{m['rest']}", []).append((int(m["k"]), sc))
    out = {}
    for name, members in groups.items():
        if len(members) < 2:
            continue
        values: dict[str, dict[int, dict[str, float]]] = {}
        for k, sc in members:
            for ctrl, seeds in sc.values.items():
                keys = {key for row in seeds.values() for key in row}
                row = {}
                for key in keys:
                    v = np.array([r.get(key, np.nan) for r in seeds.values()], dtype=float)
                    v = v[np.isfinite(v)]
                    mean = float(v.mean()) if len(v) else float("nan")
                    row[key] = mean if key in METRICS or key == "gained" else float(mean > 0.5)
                values.setdefault(ctrl, {})[k] = row
        first = members[0][1]
        out[name] = Scene(name, values, min(sc.steps for _, sc in members), first.freezes,
                          first.case, first.profile,
                          [f"{len(members)} layouts pooled, the layout as the unit"])
    return out
