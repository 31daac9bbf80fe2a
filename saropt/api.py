"""The library entry points the command line and the study runner share."""

from __future__ import annotations

import os
from pathlib import Path

from saropt.errors import InputError
from saropt.output import write_run
from saropt.scenario import Scenario, parse_scenario
from saropt.simulation import RunRecord, simulate

__all__ = ["check_output_dir", "run_scenario", "with_overrides"]


def with_overrides(scn: Scenario, source: str = "scenario", **overrides) -> Scenario:
    """``scn`` with top-level keys replaced (None values ignored), validated again.

    A new ``solver`` drops ``supervisor.solver_options``: they are the old backend's.
    """
    data = scn.model_dump(by_alias=True, mode="json")
    new_solver = overrides.get("solver")
    if new_solver is not None and new_solver != scn.solver:  # options belong to the old backend
        data["supervisor"] = dict(data["supervisor"], solver_options={})
    data.update({k: v for k, v in overrides.items() if v is not None})
    return parse_scenario(data, source)


def check_output_dir(out: str | Path) -> Path:
    """``out`` as a directory that can be written; InputError if it is a file or not writable."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: exists and is not a directory")
    parent = out if out.exists() else next((p for p in out.parents if p.exists()), Path("."))
    if not os.access(parent, os.W_OK):
        raise InputError(f"--out {out}: {parent} is not writable")
    return out


def run_scenario(scn: Scenario, out: str | Path | None = None, progress=None,
                 dump_problems: str | Path | None = None, plots: bool = True) -> tuple[RunRecord, dict]:
    """Simulate ``scn``; write the output contract to ``out`` if given. Returns (record, metrics)."""
    sink = None
    if dump_problems is not None:
        dump = check_output_dir(dump_problems)
        dump.mkdir(parents=True, exist_ok=True)
        counter = {"n": 0}

        def sink(problem, warm) -> None:
            problem.save(dump / f"problem_{problem.step:05d}_{counter['n']:03d}.npz", warm_start=warm)
            counter["n"] += 1

    if out is not None:
        out = check_output_dir(out)
    rec = simulate(scn, progress=progress, problem_sink=sink)
    metrics = write_run(rec, out, plots=plots) if out is not None else None
    if metrics is None:
        from saropt.metrics import run_metrics

        metrics = run_metrics(rec)
    return rec, metrics
