"""Headline metrics of a run (section 4.1): scan certainty S(k), rise times, victims, timing."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from saropt.simulation import RunRecord

__all__ = ["RISE_LEVELS", "certainty_percent", "rise_times", "run_metrics"]

RISE_LEVELS = (50, 70, 80, 85, 90)


def certainty_percent(rec: RunRecord) -> np.ndarray:
    """S(k) as a percentage of the largest total certainty, one per cell (obstacles are seen too)."""
    return 100.0 * rec.certainty / rec.n_cells


def rise_times(percent: np.ndarray, levels=RISE_LEVELS) -> dict[str, int | None]:
    """First step at which the certainty percentage reaches each level (None if never)."""
    out: dict[str, int | None] = {}
    for lvl in levels:
        hit = np.flatnonzero(percent >= lvl - 1e-9)
        out[str(lvl)] = int(hit[0]) if len(hit) else None
    return out


def _finite(x):
    if x is None:
        return None
    x = float(x)
    return x if np.isfinite(x) else None


def deceased_before_found(rec: RunRecord) -> int:
    """Victims whose health reached 0 before any robot detected them (or who were never found).

    Detection does not stop the health dynamics (design.md), so the plain count of
    deceased victims depends on the seed only; this one depends on the controller.
    """
    first = {}
    for d in rec.detections:
        first[d.victim] = min(first.get(d.victim, d.step), d.step)
    count = 0
    for v in range(rec.health_track.shape[1]):
        dead = np.flatnonzero(rec.health_track[:, v] <= 0)
        if len(dead) and (v not in first or dead[0] < first[v]):
            count += 1
    return count


def run_metrics(rec: RunRecord) -> dict:
    """The content of metrics.json (design.md's output contract)."""
    scn = rec.scenario
    pct = certainty_percent(rec)
    steps = scn.steps
    stats = []
    for c in rec.supervisor_calls:
        d = asdict(c)
        for key in ("objective", "bound", "gap", "warm_objective"):
            d[key] = _finite(d[key])
        stats.append(d)
    decided = rec.decision_time[1:]
    return {
        "scenario": scn.name,
        "controller": scn.controller,
        "solver": scn.solver,
        "seed": scn.seed,
        "steps": steps,
        "grid": [scn.grid.width, scn.grid.height],
        "robots": len(scn.robots),
        "victims_total": len(rec.final_health),
        "final_certainty": float(rec.certainty[-1]),
        "final_certainty_percent": float(pct[-1]),
        "rise_times": rise_times(pct),
        "victims_found": int(rec.found[-1]),
        "victims_deceased": int(rec.deceased[-1]),
        "victims_deceased_before_found": deceased_before_found(rec),
        "detections": [asdict(d) for d in rec.detections],
        "conflict_steps": int(rec.conflict.sum()),
        "supervisor_calls": len(rec.supervisor_calls),
        "supervisor_failures": int(sum(c.failed for c in rec.supervisor_calls)),
        "mean_decision_time_s": float(decided.mean()) if len(decided) else 0.0,
        "solver_stats": stats,
    }
