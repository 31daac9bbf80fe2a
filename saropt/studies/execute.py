"""One run of a study, stored atomically: a temporary sibling folder renamed into place.

A run is written into ``.tmp-<name>-<random>`` beside its final folder (the output
contract of ``saropt solve``, ``run.json``, then ``manifest.json`` last); the worker
returns that folder and the study's main process, which holds the output folder's
lock, renames it into place (:func:`store_run`).  So a run is stored only under the
lock, and a folder under its final name with a matching manifest is complete.  A run
that is interrupted or fails removes its temporary folder; one whose process is
killed leaves it behind, and the runner removes such stale folders when it starts.

Pool workers watch their parent: when the study's main process dies (even by
``kill -9``) they exit within a second instead of running on unsupervised.

This module is what the worker processes import; it must stay importable without
the runner (dask workers unpickle :func:`execute_run` by reference).
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import signal
import threading
import time
import traceback
import uuid
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from datetime import datetime, timezone
from pathlib import Path

from saropt.studies.spec import RunTask

__all__ = [
    "RUN_FILE",
    "THREAD_VARIABLES",
    "TMP_PREFIX",
    "RunOutcome",
    "execute_run",
    "interruptible",
    "limit_threads",
    "outcome_dict",
    "store_run",
    "watch_parent",
    "worker_init",
]

TMP_PREFIX = ".tmp-"
RUN_FILE = "run.json"
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")

_IN_POOL_WORKER = False
_RUN_SIGINT = signal.SIG_IGN  # a pool worker's SIGINT handler during a run


@dataclass(frozen=True)
class RunOutcome:
    """What a worker reports back: the run's name, success, wall time, or the error.

    ``staged`` is the complete temporary folder of a successful run, for the main
    process to store (:func:`store_run`); empty for a skipped or failed run.
    """

    name: str
    ok: bool
    wall_time_s: float = 0.0
    skipped: bool = False
    error: str = ""
    details: str = ""
    staged: str = ""


def limit_threads() -> None:
    """One thread per worker: set the BLAS/OpenMP variables (and threadpoolctl if present)."""
    for var in THREAD_VARIABLES:
        os.environ[var] = "1"
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    threadpool_limits(1)


def worker_init() -> None:
    """Initializer of a local pool worker: single-threaded, Ctrl-C only during a run.

    A worker started with SIGINT ignored (a study run in the background) keeps ignoring it.
    """
    global _IN_POOL_WORKER, _RUN_SIGINT
    _IN_POOL_WORKER = True
    _RUN_SIGINT = signal.getsignal(signal.SIGINT)
    watch_parent()
    limit_threads()
    import logging

    logging.getLogger("matplotlib").setLevel(logging.ERROR)  # its cache-folder advice: said once, by the main process
    import saropt.api
    import saropt.plots  # noqa: F401
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # idle workers ignore Ctrl-C (no noise)
    if hasattr(signal, "pthread_sigmask"):  # started with SIGINT blocked (executors)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


PARENT_POLL_S = 0.5
"""How often a pool worker checks that the study's main process is still its parent."""


def _watch(parent: int) -> None:
    while True:
        time.sleep(PARENT_POLL_S)
        if os.getppid() != parent:
            os._exit(70)  # the main process died: stop at once, store nothing


def watch_parent() -> None:
    """Start a daemon thread that ends this process as soon as its parent process is gone."""
    threading.Thread(target=_watch, args=(os.getppid(),), daemon=True,
                     name="saropt-parent-watch").start()


@contextmanager
def interruptible():
    """Inside a pool worker, let Ctrl-C (SIGINT) interrupt the enclosed work, as during a run;
    idle workers ignore it again afterwards.  Outside a pool worker it changes nothing."""
    if _IN_POOL_WORKER:
        signal.signal(signal.SIGINT, _RUN_SIGINT)
    try:
        yield
    finally:
        if _IN_POOL_WORKER:
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def _write_marker(tmp: Path, task: RunTask, wall: float, started: str) -> None:
    from saropt import __version__
    from saropt.output import atomic_write_bytes

    info = {
        "name": task.name, "scenario": task.scenario, "controller": task.controller,
        "solver": task.solver, "seed": task.seed, "steps": task.steps,
        "fingerprint": task.fingerprint, "wall_time_s": wall, "started": started,
        "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "host": platform.node(), "pid": os.getpid(), "saropt_version": __version__,
        "dump_dir": task.dump_dir, "scenario_data": task.scenario_data,
    }
    atomic_write_bytes(tmp / RUN_FILE, (json.dumps(info, indent=2) + "\n").encode())


def _simulate_into(task: RunTask, tmp: Path) -> float:
    """Simulate ``task`` and write its outputs into ``tmp``; the wall time in seconds."""
    from saropt.api import solve_to_folder
    from saropt.output import write_manifest
    from saropt.world.scenario import parse_scenario

    started = datetime.now(timezone.utc).isoformat(timespec="seconds")
    t0 = time.perf_counter()
    scn = parse_scenario(task.scenario_data, task.name)
    dump = tmp / task.dump_dir if task.dump_dir else None
    solve_to_folder(scn, tmp, dump_problems=dump, plots=task.plots, staged=False)
    wall = time.perf_counter() - t0
    _write_marker(tmp, task, wall, started)
    write_manifest(tmp)
    return wall


def execute_run(task: RunTask, out_root: str) -> RunOutcome:
    """Run ``task`` into a temporary folder beside ``out_root/task.name``, unless it is stored.

    Returns the outcome with the complete temporary folder in ``staged``; the caller
    stores it (:func:`store_run`).  Errors of the run are returned as a failed
    outcome (so a study goes on with the other runs); an interrupt removes the
    temporary folder and propagates.
    """
    final = Path(out_root) / task.name
    if final.is_dir():
        return RunOutcome(task.name, ok=True, skipped=True)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f"{TMP_PREFIX}{final.name}-{uuid.uuid4().hex[:12]}"
    done = False
    with interruptible():
        try:
            wall = _simulate_into(task, tmp)
            done = True
            return RunOutcome(task.name, ok=True, wall_time_s=wall, staged=str(tmp))
        except Exception as exc:  # noqa: BLE001 - a failed run is reported, the study goes on
            return RunOutcome(task.name, ok=False, error=f"{exc.__class__.__name__}: {exc}",
                              details=traceback.format_exc())
        finally:
            if not done:
                shutil.rmtree(tmp, ignore_errors=True)


def store_run(outcome: RunOutcome, out_root: str | Path) -> RunOutcome:
    """Rename the staged folder of ``outcome`` to its final name (call with the study's lock held).

    Returns the outcome as stored: skipped if the run was stored meanwhile (its
    temporary folder is then removed), failed if the staged folder is gone.
    """
    if not outcome.ok or not outcome.staged:
        return outcome
    final = Path(out_root) / outcome.name
    tmp = Path(outcome.staged)
    try:
        os.rename(tmp, final)
    except OSError as exc:
        if final.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)
            return RunOutcome(outcome.name, ok=True, skipped=True, wall_time_s=outcome.wall_time_s)
        if not tmp.is_dir():
            return RunOutcome(outcome.name, ok=False, error=f"the finished run's folder {tmp} is gone")
        raise OSError(exc.errno, exc.strerror, str(final)) from exc
    return RunOutcome(outcome.name, ok=True, wall_time_s=outcome.wall_time_s)


def outcome_dict(outcome: RunOutcome) -> dict:
    """``outcome`` as a plain mapping (for failures.json)."""
    return asdict(outcome)
