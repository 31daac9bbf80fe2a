"""Run a study: every (scenario, controller, solver, seed) run, resumable, on any executor.

Runs are stored complete or not at all (:mod:`saropt.studies.execute`), by this process
only, under the output folder's lock; a damaged stored run is set aside and runs again;
``results.csv`` is rewritten after every run.  A non-empty output folder needs ``resume``,
which runs only what is missing (a run stored with other settings is an error).  An
``offline`` section runs once every planned run is stored (:mod:`saropt.studies.offline`).
"""

from __future__ import annotations

import json
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from saropt.api import check_output_dir
from saropt.errors import InputError
from saropt.output import atomic_write_bytes
from saropt.studies.execute import (RUN_FILE, RunOutcome, check_executor, progress_bar, run_tasks,
                                    store_run)
from saropt.studies.offline import (OfflineOutcome, check_offline, check_stored_offline,
                                    remove_stale_offline, run_offline)
from saropt.studies.results import (finished_runs, read_row, remove_stale, set_aside, stored_runs,
                                    write_results)
from saropt.studies.spec import RunTask, Study, plan_runs

__all__ = ["FAILURES_FILE", "LOCK_FILE", "STUDY_FILE", "StudyOutcome", "preflight", "run_study"]

STUDY_FILE = "study.json"
FAILURES_FILE = "failures.json"
LOCK_FILE = ".lock"


@dataclass
class StudyOutcome:
    """What a study invocation did."""

    out: Path
    planned: int
    already_done: int
    ran: int = 0
    failures: list[RunOutcome] = field(default_factory=list)
    elapsed_s: float = 0.0
    set_aside: list[tuple[str, str, Path]] = field(default_factory=list)
    offline: OfflineOutcome | None = None

    ok = property(lambda self: not self.failures)


@contextmanager
def _locked(out: Path):
    """Hold an exclusive lock on ``out`` (advisory; where fcntl exists)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not on POSIX
        yield
        return
    with open(out / LOCK_FILE, "a+") as fh:  # the lock goes with the file's closing
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise InputError(f"--out {out}: another `saropt study` is writing there") from None
        yield


def _check_out(out: Path, resume: bool) -> None:
    if not out.exists() or resume:
        return
    content = [p for p in out.iterdir() if p.name != LOCK_FILE]
    if content:
        n = len(finished_runs(out))
        what = f"already holds {n} finished run{'s' if n != 1 else ''}" if n else "is not empty"
        raise InputError(f"--out {out}: {what}; pass --resume to finish that study, "
                         "or choose another --out")


def preflight(tasks: list[RunTask], source: str) -> None:
    """Fail early (InputError) on a missing solver library, solver options the backend refuses,
    or an impossible random layout (:func:`saropt.checks.check_runnable`)."""
    from saropt.checks import check_runnable
    from saropt.registry import SOLVERS, RegistryError
    from saropt.simulation import seed_streams
    from saropt.world.layout import build_layout
    from saropt.world.scenario import parse_scenario

    checked_solvers: set[str] = set()
    checked_layouts: set[tuple[str, int]] = set()
    checked_runs: set[tuple[str, str, str]] = set()
    for t in tasks:
        if t.solver not in checked_solvers and t.solver != "-":
            checked_solvers.add(t.solver)
            try:
                cls = SOLVERS.get_class(t.solver)
            except RegistryError as exc:
                raise InputError(f"{source}: solvers: {t.solver!r} cannot be loaded ({exc}); "
                                 "remove it from the study") from None
            if not cls.is_available():
                needs = ", ".join(getattr(cls, "requires", ()) or ("its library",))
                raise InputError(f"{source}: solvers: {t.solver!r} is not available here "
                                 f"(needs {needs}); remove it from the study")
        if (t.scenario, t.controller, t.solver) not in checked_runs:  # solver options too
            checked_runs.add((t.scenario, t.controller, t.solver))
            checked_layouts.add((t.scenario, t.seed))
            check_runnable(parse_scenario(t.scenario_data, t.name), f"{source}: {t.name}")
        if (t.scenario, t.seed) not in checked_layouts:
            checked_layouts.add((t.scenario, t.seed))
            scn = parse_scenario(t.scenario_data, t.name)
            build_layout(scn, seed_streams(scn.seed)["layout"])


def _check_stored(tasks: list[RunTask], stored: dict[str, dict]) -> None:
    for t in tasks:
        info = stored.get(t.name)
        if info is not None and info.get("fingerprint") != t.fingerprint:
            raise InputError(
                f"--resume: {t.name} was stored with other settings (steps {info.get('steps')}, "
                f"fingerprint {info.get('fingerprint')}) than asked now (steps {t.steps}, "
                f"fingerprint {t.fingerprint}); use the same --steps and study, or another --out")


def _set_aside_damaged(out: Path, tasks: list[RunTask], report) -> list[tuple[str, str, Path]]:
    """Move every damaged stored run (and every planned run folder without a complete run)
    aside; ``report`` receives one line for each.  Returns (name, reason, new path)."""
    _, bad = stored_runs(out)
    for t in tasks:
        folder = out / t.name
        if t.name not in bad and folder.is_dir() and not (folder / RUN_FILE).is_file():
            bad[t.name] = f"no {RUN_FILE} (the run was never completed)"
    moved = []
    for name, why in sorted(bad.items()):
        new = set_aside(out, name)
        moved.append((name, why, new))
        if report is not None:
            report(f"stored run {name} is damaged ({why}); set aside as "
                   f"{new.relative_to(out).as_posix()}, it runs again")
    return moved


def _write_plan(out: Path, study: Study, tasks: list[RunTask]) -> None:
    plan = {
        "name": study.name, "description": study.description, "source": study.source,
        "written": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "scenarios": [name for name, _, _ in study.scenarios],
        "controllers": list(study.controllers),
        "solvers": None if study.solvers is None else list(study.solvers),
        "seeds": sorted({t.seed for t in tasks}), "steps": sorted({t.steps for t in tasks}),
        "runs": [{"name": t.name, "scenario": t.scenario, "controller": t.controller,
                  "solver": t.solver, "seed": t.seed, "steps": t.steps} for t in tasks],
        "offline": None,
        "scenario_controllers": {k: list(v) for k, v in study.scenario_controllers.items()},
        "borrow": dict(study.borrow),
    }
    if study.offline is not None:
        plan["offline"] = dict(study.offline.model_dump(mode="json"),
                               problem_dirs=[f"{t.name}/{t.dump_dir}" for t in tasks if t.dump_dir])
    atomic_write_bytes(out / STUDY_FILE, (json.dumps(plan, indent=2) + "\n").encode())


class _Table:
    """The rows of results.csv, kept in plan order and rewritten from disk after each run."""

    def __init__(self, out: Path, tasks: list[RunTask]) -> None:
        self.out = out
        self.order = {t.name: k for k, t in enumerate(tasks)}
        self.rows: dict[str, dict] = {}

    def reload(self) -> None:
        self.rows = {name: read_row(self.out, name, info) for name, info in finished_runs(self.out).items()}
        self.write()

    def add(self, name: str) -> None:
        self.rows[name] = read_row(self.out, name)
        self.write()

    def write(self) -> None:
        present = [n for n in self.rows if (self.out / n).is_dir()]
        key = sorted(present, key=lambda n: (self.order.get(n, len(self.order)), n))
        write_results(self.out, [self.rows[n] for n in key])


def run_study(study: Study, out: str | Path, *, jobs: int = 1, executor: str = "local",
              scheduler: str | None = None, resume: bool = False, n_seeds: int | None = None,
              steps: int | None = None, progress: bool = True, report=None) -> StudyOutcome:
    """Run every missing run of ``study`` into ``out``; returns what was done.

    Failed runs are reported in the outcome (and ``failures.json``), not stored, so
    a later ``resume`` retries them.  Damaged stored runs are set aside and run again;
    ``report`` (a callable taking one line of text) hears of each.  When every planned
    run is stored, a study with an ``offline`` section then runs its offline comparison
    (:func:`saropt.studies.offline.run_offline`, ``jobs`` local processes), unless an
    identical one is stored.
    """
    t0 = time.perf_counter()
    check_executor(jobs, executor, scheduler)
    tasks = plan_runs(study, n_seeds=n_seeds, steps=steps)
    out = check_output_dir(out)
    _check_out(out, resume)
    out.mkdir(parents=True, exist_ok=True)
    with _locked(out):
        remove_stale(out)
        moved = _set_aside_damaged(out, tasks, report)
        stored = finished_runs(out)
        _check_stored(tasks, stored)
        check_stored_offline(out, study.offline)
        remove_stale_offline(out)
        todo = [t for t in tasks if t.name not in stored]
        preflight(todo, study.source)
        if study.offline is not None:
            check_offline(study.offline, study.source)
        _write_plan(out, study, tasks)
        table = _Table(out, tasks)
        table.reload()
        outcome = StudyOutcome(out=out, planned=len(tasks), already_done=len(tasks) - len(todo),
                               set_aside=moved)
        tick, close = progress_bar(len(tasks), progress, "run", "study", outcome.already_done)
        results = run_tasks(todo, str(out.resolve()), jobs=jobs, executor=executor, scheduler=scheduler)
        try:
            for res in results:
                res = store_run(res, out)
                if res.ok:
                    table.add(res.name)
                    outcome.ran += 0 if res.skipped else 1
                else:
                    outcome.failures.append(res)
                    _write_failures(out, outcome.failures)
                tick(res.name)
        finally:
            close()
            close_results = getattr(results, "close", None)
            if close_results is not None:
                close_results()  # cancels what did not start; waits for the workers
            remove_stale(out)
            table.reload()
        if not outcome.failures:
            (out / FAILURES_FILE).unlink(missing_ok=True)
        if study.offline is not None:
            missing = [t.name for t in tasks if not (out / t.name).is_dir()]
            if missing:
                outcome.offline = OfflineOutcome(reason=f"{len(missing)} planned runs are not "
                                                 "stored; it runs when they are (--resume)")
            else:
                outcome.offline = run_offline(out, study.offline, tasks, jobs=jobs,
                                              progress=progress, report=report)
    outcome.elapsed_s = time.perf_counter() - t0
    return outcome


def _write_failures(out: Path, failures: list[RunOutcome]) -> None:
    data = [asdict(f) for f in failures]
    atomic_write_bytes(out / FAILURES_FILE, (json.dumps(data, indent=2) + "\n").encode())

