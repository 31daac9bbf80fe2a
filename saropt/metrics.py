"""Headline metrics of a run (section 4.1): scan certainty S(k), rise times, victims, timing."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np

from saropt.simulation import RunRecord

__all__ = ["RISE_LEVELS", "certainty_percent", "deceased_before_found", "first_detection_steps",
           "rise_times", "run_metrics", "supervisor_summary", "victim_outcomes"]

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


def first_detection_steps(rec: RunRecord) -> dict[int, int]:
    """victim -> the step at which a robot first shared its cell (detected victims only)."""
    first: dict[int, int] = {}
    for d in rec.detections:
        first[d.victim] = min(first.get(d.victim, d.step), d.step)
    return first


def victim_outcomes(rec: RunRecord) -> dict[str, int]:
    """How the run ended for the victims: found alive, found dead, deceased before found.

    - ``found_alive``: health above 0 at the first detection;
    - ``found_dead``: health 0 at the first detection;
    - ``deceased_before_found``: health 0 at the first detection, or 0 at some step of a
      victim never detected (``found_dead`` plus those who died unfound).

    With ``victims.health_freezes_on_detection`` (the default) a victim found alive
    never dies, so ``deceased_before_found`` equals the number of victims with health
    0 at the end; without it, that number depends on the seed only.
    """
    first = first_detection_steps(rec)
    track = rec.health_track
    alive = dead_found = lost = 0
    for v in range(track.shape[1]):
        if v in first:
            if track[first[v], v] > 0:
                alive += 1
            else:
                dead_found += 1
                lost += 1
        elif (track[:, v] <= 0).any():
            lost += 1
    return {"found_alive": alive, "found_dead": dead_found, "deceased_before_found": lost}


def deceased_before_found(rec: RunRecord) -> int:
    """Victims whose health was 0 when first detected, or who died and were never detected."""
    return victim_outcomes(rec)["deceased_before_found"]


def supervisor_summary(calls) -> dict[str, float | int | None]:
    """What the supervisor's calls proved and bought (``calls``: SupervisorCall records).

    - ``supervisor_optimal``: calls whose backend proved its paths optimal (status
      ``optimal``: the proven gap within the backend's tolerance);
    - ``supervisor_share_optimal``: that count over the calls (None without a call);
    - ``supervisor_mean_gain``: the mean over the calls of J(supervisor's paths) -
      J(warm start) of eq. 11, the warm start being the paths the robots would have
      followed without the call (the local controllers' paths for ``cooperative``); a
      failed call keeps the warm start and counts 0 (None without a call);
    - ``supervisor_mean_relative_gain``: the mean of that gain over |J(warm start)|,
      over the calls with a nonzero warm J (None if there is none).
    """
    calls = list(calls)
    gains, rel = [], []
    for c in calls:
        ok = not c.failed and c.objective is not None and c.warm_objective is not None
        g = float(c.objective - c.warm_objective) if ok else 0.0
        gains.append(g)
        if c.warm_objective is not None and c.warm_objective != 0.0:
            rel.append(g / abs(float(c.warm_objective)))
    n_opt = sum(c.status == "optimal" for c in calls)
    return {
        "supervisor_optimal": int(n_opt),
        "supervisor_share_optimal": n_opt / len(calls) if calls else None,
        "supervisor_mean_gain": _finite(np.mean(gains)) if gains else None,
        "supervisor_mean_relative_gain": _finite(np.mean(rel)) if rel else None,
    }


def run_metrics(rec: RunRecord) -> dict:
    """The content of metrics.json (the headline numbers of one run)."""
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
    outcomes = victim_outcomes(rec)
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
        "victims_found_alive": outcomes["found_alive"],
        "victims_found_dead": outcomes["found_dead"],
        "victims_deceased_before_found": outcomes["deceased_before_found"],
        "detections": [asdict(d) for d in rec.detections],
        "conflict_steps": int(rec.conflict.sum()),
        "supervisor_calls": len(rec.supervisor_calls),
        "supervisor_failures": int(sum(c.failed for c in rec.supervisor_calls)),
        **supervisor_summary(rec.supervisor_calls),
        "mean_decision_time_s": float(decided.mean()) if len(decided) else 0.0,
        "mean_decision_cpu_s": (float(rec.decision_cpu[1:].mean()) if rec.decision_cpu is not None
                                and len(decided) else None),
        "solver_stats": stats,
    }
