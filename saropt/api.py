"""The public Python API: load a scenario, run it, get a typed result; solve one supervisor problem.

:func:`run_scenario` and :func:`check_output_dir` are what the command line and the
study runner share.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from saropt.errors import InputError
from saropt.output import StagedFolder, check_folder_path, prepare_output, write_manifest, write_run
from saropt.world.scenario import Scenario, default_scenario, parse_scenario
from saropt.world.scenario import load_scenario as _load_file

__all__ = ["RunResult", "SolveOutcome", "check_output_dir", "load_scenario", "run", "run_scenario",
           "solve", "solve_to_folder", "with_overrides"]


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


@dataclass(frozen=True, repr=False)
class RunResult:
    """The outcome of one run: metrics as attributes, the per-step series as read-only arrays.

    Series have ``steps + 1`` rows (row 0 is the start): ``certainty`` S(k) in cells,
    ``certainty_percent``, ``victims_found``, ``victims_deceased``, ``decision_time_s``,
    ``conflict``; ``positions`` ``(T+1, N, 2)``, ``victim_positions`` ``(T+1, V, 2)``,
    ``victim_health`` ``(T+1, V)``.  ``metrics`` is the content of metrics.json; each of
    its keys is also an attribute, e.g. ``supervisor_calls``, ``supervisor_optimal``,
    ``supervisor_share_optimal`` and ``supervisor_mean_gain`` (what the supervisor's calls
    proved and bought, see :func:`saropt.metrics.supervisor_summary`).
    :meth:`to_frame` gives the same tables as pandas DataFrames; the plot functions of
    :mod:`saropt.plots` and :mod:`saropt.render` take a RunResult as it is.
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

    def summary(self) -> str:
        """One line: what ran and how it ended."""
        m = self.metrics
        scn = self.scenario
        return (f"{scn.name}: {scn.controller} ({scn.solver}), seed {scn.seed}, {m['steps']} "
                f"steps, {m['robots']} robots on {m['grid'][0]} x {m['grid'][1]}; final "
                f"certainty {m['final_certainty_percent']:.1f} %, victims found "
                f"{m['victims_found']}/{m['victims_total']}, supervisor calls "
                f"{m['supervisor_calls']} ({m['supervisor_failures']} failed)")

    def __repr__(self) -> str:
        return f"<RunResult {self.summary()}>"

    def _repr_html_(self) -> str:
        """A small table of the headline numbers (Jupyter's rich display)."""
        import html

        m = self.metrics
        rise = ", ".join(f"{k} %: {'-' if v is None else v}" for k, v in m["rise_times"].items())
        rows = [("final certainty", f"{m['final_certainty_percent']:.1f} %"),
                ("rise times (step k)", rise),
                ("victims found", f"{m['victims_found']}/{m['victims_total']} (alive "
                                  f"{m['victims_found_alive']})"),
                ("victims deceased", str(m["victims_deceased"])),
                ("conflict steps", str(m["conflict_steps"])),
                ("supervisor calls", f"{m['supervisor_calls']} ({m['supervisor_failures']} "
                                     "failed)"),
                ("mean decision time", f"{1000 * m['mean_decision_time_s']:.1f} ms/step")]
        body = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th>"
                       f"<td style='text-align:left'>{html.escape(v)}</td></tr>" for k, v in rows)
        scn = self.scenario
        head = html.escape(f"{scn.name}: {scn.controller} ({scn.solver}), seed {scn.seed}, "
                           f"{m['steps']} steps, {m['robots']} robots")
        return f"<b>RunResult</b> {head}<table>{body}</table>"

    def to_frame(self, table: str = "steps"):
        """A pandas DataFrame (pandas is optional: MissingPackage if it is not installed).

        ``table``: ``"steps"`` (one row per step 0..T, the columns of timeseries.csv),
        ``"robots"`` (``step, robot, x, y``, as trajectories.csv) or ``"victims"``
        (``step, victim, x, y, health``, as victims.csv).
        """
        from saropt.errors import MissingPackage, ParameterError

        if table not in ("steps", "robots", "victims"):
            raise ParameterError("table", f"{table!r} is not one of steps, robots, victims")
        try:
            import pandas as pd
        except ImportError:
            raise MissingPackage("RunResult.to_frame", "pandas") from None
        if table == "steps":
            return pd.DataFrame({
                "step": np.arange(len(self.certainty)), "total_certainty": self.certainty,
                "certainty_percent": self.certainty_percent,
                "victims_found": self.victims_found_series,
                "victims_deceased": self.victims_deceased_series,
                "decision_time_s": self.decision_time_s, "conflict": self.conflict})
        cells = self.positions if table == "robots" else self.victim_positions
        steps, n = cells.shape[:2]
        data = {"step": np.repeat(np.arange(steps), n), table[:-1]: np.tile(np.arange(n), steps),
                "x": cells[..., 0].ravel(), "y": cells[..., 1].ravel()}
        if table == "victims":
            data["health"] = self.victim_health.ravel()
        return pd.DataFrame(data)

    def save(self, directory: str | Path, plots: bool = True, force: bool = False) -> Path:
        """Write the output contract of ``saropt solve`` into ``directory``, all or nothing.

        A directory that already holds files is refused (InputError) unless ``force``,
        which replaces it whole.  Returns ``directory``.
        """
        directory = Path(directory)
        prepare_output(directory, force, "directory")
        stage = StagedFolder(directory, replace=force, flag="directory")
        try:
            write_run(self.record, stage.path, plots=plots)
            stage.commit()
        finally:
            stage.discard()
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
        seed: int | None = None, progress: bool | Callable[[int], None] | None = None,
        problem_sink: Callable | None = None) -> RunResult:
    """Simulate ``scenario`` and return its :class:`RunResult`.

    ``controller`` and ``solver`` are registry names, ``"module:Class"`` strings,
    classes or instances (None: the scenario's own); ``steps`` and ``seed`` override
    the scenario's.  ``progress``: True shows a tqdm progress bar (a widget in a
    notebook), a callable is called with each finished step.
    ``problem_sink(problem, warm_start)`` receives every supervisor problem built.
    """
    from saropt.checks import check_runnable
    from saropt.metrics import run_metrics
    from saropt.simulation import simulate

    scn = load_scenario(scenario)
    scn = with_overrides(scn, controller=_spec_name(controller), solver=_spec_name(solver),
                         steps=steps, seed=seed)
    check_runnable(scn, "scenario", controller, solver)
    bar = None
    if progress is True:
        from tqdm.auto import tqdm

        bar = tqdm(total=scn.steps, desc=scn.name, unit="step")
        progress = lambda k: bar.update(1)  # noqa: E731
    elif progress is False:
        progress = None
    try:
        rec = simulate(scn, controller=controller, solver=solver, progress=progress,
                       problem_sink=problem_sink)
    finally:
        if bar is not None:
            bar.close()
    return _result(rec, run_metrics(rec))


def solve(problem: Any, solver: Any = None, warm_start: Sequence[np.ndarray] | None = None,
          **options: Any):
    """Solve one :class:`~saropt.formulations.problem.SupervisorProblem` (or a path to a saved one).

    ``solver`` is a registry name, ``"module:Class"``, a class or an instance; None is
    the scenario default backend (:data:`saropt.world.names.DEFAULT_SOLVER`, ``paths``).
    ``options`` are the backend's own (``budget=`` picks a work-budget preset).
    """
    from saropt.formulations.problem import SupervisorProblem
    from saropt.registry import make_solver
    from saropt.world.names import DEFAULT_SOLVER

    if solver is None:
        solver = DEFAULT_SOLVER
    if isinstance(problem, (str, Path)):
        from saropt.problem_files import load_problem_file

        problem, stored_warm = load_problem_file(problem)
        if warm_start is None:
            warm_start = stored_warm
    elif not isinstance(problem, SupervisorProblem):
        raise InputError(f"problem: expected a SupervisorProblem or the path of a saved one, not "
                         f"{type(problem).__name__}")
    budget = options.pop("budget", "default")
    return make_solver(solver, options, budget=budget).solve(problem, warm_start)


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


def check_output_dir(out: str | Path, flag: str = "--out") -> Path:
    """``out`` as a directory that can be written; InputError (naming ``flag``) if it is a file,
    lies under a file, or is not writable.  An existing folder with files is accepted."""
    return check_folder_path(out, flag)


@dataclass
class SolveOutcome:
    """What :func:`solve_to_folder` did: the run, its metrics, where it wrote, how many problems."""

    record: Any
    metrics: dict
    out: Path | None
    dump: Path | None
    problems_written: int


def _inside(path: Path, folder: Path) -> Path | None:
    """``path`` relative to ``folder`` if it lies inside it, else None."""
    try:
        return path.resolve().relative_to(folder.resolve())
    except ValueError:
        return None


def solve_to_folder(scn: Scenario, out: str | Path | None = None, progress=None,
                    dump_problems: str | Path | None = None, plots: bool = True,
                    force: bool = False, staged: bool = True, animate: bool = False) -> SolveOutcome:
    """Simulate ``scn``; write the output contract to ``out`` and every supervisor problem to
    ``dump_problems`` (both optional), each folder all or nothing.

    The paths are checked before the simulation starts (InputError naming ``--out`` or
    ``--dump-problems``); a folder that already holds files is refused unless ``force``,
    which replaces it whole.  With ``staged`` (the default) each folder is written into a
    temporary sibling, completed by its manifest and renamed into place
    (:class:`~saropt.output.StagedFolder`); ``staged=False`` writes straight into ``out``
    (a caller that stages the folder itself, as the study runner does) and writes no
    manifest.  A dump folder inside ``out`` is written as part of ``out``.  ``animate``
    adds ``animation.gif`` to ``out`` (as ``saropt render``) before the folder is completed.
    """
    out_p = None if out is None else Path(out)
    dump_p = None if dump_problems is None else Path(dump_problems)
    nested = None
    if out_p is not None and dump_p is not None:
        nested = _inside(dump_p, out_p)
        if nested == Path("."):
            raise InputError(f"--dump-problems {dump_p}: is the --out folder; choose a sub-folder "
                             "or another folder")
        if nested is None and _inside(out_p, dump_p) is not None:
            raise InputError(f"--out {out_p}: lies inside --dump-problems {dump_p}")
    if staged:
        if out_p is not None:
            prepare_output(out_p, force, "--out")
        if dump_p is not None and nested is None:
            prepare_output(dump_p, force, "--dump-problems")
    stages: list[StagedFolder] = []
    try:
        out_dir = dump_dir = None
        if out_p is not None:
            if staged:
                stages.append(StagedFolder(out_p, replace=force, flag="--out"))
                out_dir = stages[-1].path
            else:
                out_dir = check_output_dir(out_p)
                out_dir.mkdir(parents=True, exist_ok=True)
        if dump_p is not None:
            if nested is not None:
                dump_dir = out_dir / nested
            elif staged:
                stages.insert(0, StagedFolder(dump_p, replace=force, flag="--dump-problems"))
                dump_dir = stages[0].path
            else:
                dump_dir = check_output_dir(dump_p, "--dump-problems")
            dump_dir.mkdir(parents=True, exist_ok=True)
        sink = None
        counter = {"n": 0}
        if dump_dir is not None:
            def sink(problem, warm) -> None:
                problem.save(dump_dir / f"problem_{problem.step:05d}_{counter['n']:03d}.npz",
                             warm_start=warm)
                counter["n"] += 1

        from saropt.simulation import simulate

        rec = simulate(scn, progress=progress, problem_sink=sink)
        if out_dir is not None:
            metrics = write_run(rec, out_dir, plots=plots)
            if animate:
                from saropt.render import render_run

                render_run(out_dir)
        else:
            from saropt.metrics import run_metrics

            metrics = run_metrics(rec)
        if not staged and dump_dir is not None and nested is None:
            write_manifest(dump_dir)
        for stage in stages:  # the dump first: a complete --out implies its problems are there
            stage.commit()
    finally:
        for stage in stages:
            stage.discard()
    return SolveOutcome(record=rec, metrics=metrics, out=out_p, dump=dump_p,
                        problems_written=counter["n"])


def run_scenario(scn: Scenario, out: str | Path | None = None, progress=None,
                 dump_problems: str | Path | None = None, plots: bool = True,
                 force: bool = True) -> tuple[Any, dict]:
    """Simulate ``scn``; write the output contract to ``out`` if given. Returns (record, metrics).

    The library form of :func:`solve_to_folder`: ``out`` (and ``dump_problems``) are
    written all or nothing and replace an existing folder (``force``, the default here).
    """
    res = solve_to_folder(scn, out, progress=progress, dump_problems=dump_problems, plots=plots,
                          force=force)
    return res.record, res.metrics
