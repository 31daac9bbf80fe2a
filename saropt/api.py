"""The public Python API: load a scenario, run it, get a typed result; solve one supervisor problem.

:func:`run_scenario` and :func:`check_output_dir` are what the command line and the
study runner share.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from saropt.errors import InputError
from saropt.world.scenario import Scenario, default_scenario, parse_scenario
from saropt.world.scenario import load_scenario as _load_file

__all__ = ["RunResult", "check_output_dir", "load_scenario", "run", "run_scenario", "solve",
           "with_overrides"]


def load_scenario(source: str | Path | Mapping[str, Any] | Scenario | None = None) -> Scenario:
    """A validated scenario from a YAML file path, a mapping of its keys, or None (the built-in default).

    Invalid input raises :class:`saropt.errors.InputError` naming the key.
    """
    if source is None:
        return default_scenario()
    if isinstance(source, Scenario):
        return source
    if isinstance(source, Mapping):
        return parse_scenario(dict(source), "scenario")
    if isinstance(source, (str, Path)):
        return _load_file(source)
    raise InputError(f"scenario: expected a path, a mapping or a Scenario, got {type(source).__name__}")


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class RunResult:
    """The outcome of one run: metrics as attributes, the per-step series as read-only arrays.

    Series have ``steps + 1`` rows (row 0 is the start): ``certainty`` S(k) in cells,
    ``certainty_percent``, ``victims_found``, ``victims_deceased``, ``decision_time_s``,
    ``conflict``; ``positions`` ``(T+1, N, 2)``, ``victim_positions`` ``(T+1, V, 2)``,
    ``victim_health`` ``(T+1, V)``.  ``metrics`` is the content of metrics.json.
    """

    scenario: Scenario
    metrics: Mapping[str, Any]
    certainty: np.ndarray
    certainty_percent: np.ndarray
    victims_found_series: np.ndarray
    victims_deceased_series: np.ndarray
    decision_time_s: np.ndarray
    conflict: np.ndarray
    positions: np.ndarray
    victim_positions: np.ndarray
    victim_health: np.ndarray
    record: Any = field(repr=False, compare=False)

    def __getattr__(self, name: str) -> Any:
        metrics = object.__getattribute__(self, "metrics")
        if name in metrics:
            return metrics[name]
        raise AttributeError(f"{type(self).__name__!s} has no attribute {name!r}")

    @property
    def final_certainty_percent(self) -> float:
        return float(self.metrics["final_certainty_percent"])

    @property
    def rise_times(self) -> dict[str, int | None]:
        return dict(self.metrics["rise_times"])

    def save(self, directory: str | Path, plots: bool = True) -> Path:
        """Write the output contract of ``saropt solve`` into ``directory``; returns it."""
        from saropt.output import write_run

        directory = Path(directory)
        if directory.exists() and not directory.is_dir():
            raise InputError(f"{directory}: exists and is not a directory")
        write_run(self.record, directory, plots=plots)
        return directory


def _result(rec, metrics: dict) -> RunResult:
    from saropt.metrics import certainty_percent

    return RunResult(
        scenario=rec.scenario, metrics=metrics, certainty=_frozen(rec.certainty),
        certainty_percent=_frozen(certainty_percent(rec)),
        victims_found_series=_frozen(rec.found), victims_deceased_series=_frozen(rec.deceased),
        decision_time_s=_frozen(rec.decision_time), conflict=_frozen(rec.conflict),
        positions=_frozen(rec.positions), victim_positions=_frozen(rec.victim_track),
        victim_health=_frozen(rec.health_track), record=rec)


def _spec_name(spec: Any) -> str | None:
    if spec is None or isinstance(spec, str):
        return spec
    cls = spec if isinstance(spec, type) else type(spec)
    return getattr(cls, "name", None) or f"{cls.__module__}:{cls.__qualname__}"


def run(scenario: str | Path | Mapping[str, Any] | Scenario | None = None, *,
        controller: Any = None, solver: Any = None, steps: int | None = None,
        seed: int | None = None, progress: Callable[[int], None] | None = None,
        problem_sink: Callable | None = None) -> RunResult:
    """Simulate ``scenario`` and return its :class:`RunResult`.

    ``controller`` and ``solver`` are registry names, ``"module:Class"`` strings,
    classes or instances (None: the scenario's own); ``steps`` and ``seed`` override
    the scenario's.  ``problem_sink(problem, warm_start)`` receives every supervisor
    problem built.
    """
    from saropt.metrics import run_metrics
    from saropt.registry import check_names
    from saropt.simulation import simulate

    scn = load_scenario(scenario)
    scn = with_overrides(scn, controller=_spec_name(controller), solver=_spec_name(solver),
                         steps=steps, seed=seed)
    check_names(scn, controller, solver)
    rec = simulate(scn, controller=controller, solver=solver, progress=progress,
                   problem_sink=problem_sink)
    return _result(rec, run_metrics(rec))


def with_overrides(scn: Scenario, source: str = "scenario", **overrides) -> Scenario:
    """``scn`` with top-level keys replaced (None values ignored), validated again."""
    data = scn.model_dump(by_alias=True, mode="json")
    data.update({k: v for k, v in overrides.items() if v is not None})
    return parse_scenario(data, source)


def solve(problem: Any, solver: Any = "milp", warm_start: Sequence[np.ndarray] | None = None,
          **options: Any):
    """Solve one :class:`~saropt.formulations.problem.SupervisorProblem` (or a path to a saved one)."""
    from saropt.formulations.problem import SupervisorProblem
    from saropt.registry import make_solver

    if isinstance(problem, (str, Path)):
        path = problem
        problem = SupervisorProblem.load(path)
        if warm_start is None:
            warm_start = SupervisorProblem.load_warm_start(path)
    return make_solver(solver, options).solve(problem, warm_start)


def check_output_dir(out: str | Path, label: str = "output folder") -> Path:
    """``out`` as a directory that can be written; InputError (naming ``label``) if it cannot."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"{label} {out}: exists and is not a directory")
    parent = out if out.exists() else next((p for p in out.parents if p.exists()), Path("."))
    if not parent.is_dir():
        raise InputError(f"{label} {out}: {parent} is not a directory")
    if not os.access(parent, os.W_OK):
        raise InputError(f"{label} {out}: {parent} is not writable")
    return out


def run_scenario(scn: Scenario, out: str | Path | None = None, progress=None,
                 dump_problems: str | Path | None = None, plots: bool = True) -> tuple[Any, dict]:
    """Simulate ``scn``; write the output contract to ``out`` if given. Returns (RunRecord, metrics)."""
    from saropt.output import write_run
    from saropt.registry import check_names
    from saropt.simulation import simulate

    check_names(scn)
    sink = None
    if dump_problems is not None:
        dump = check_output_dir(dump_problems, "--dump-problems")
        dump.mkdir(parents=True, exist_ok=True)
        counter = {"n": 0}

        def sink(problem, warm) -> None:
            problem.save(dump / f"problem_{problem.step:05d}_{counter['n']:03d}.npz", warm_start=warm)
            counter["n"] += 1

    if out is not None:
        out = check_output_dir(out, "--out")
    rec = simulate(scn, progress=progress, problem_sink=sink)
    metrics = write_run(rec, out, plots=plots) if out is not None else None
    if metrics is None:
        from saropt.metrics import run_metrics

        metrics = run_metrics(rec)
    return rec, metrics
