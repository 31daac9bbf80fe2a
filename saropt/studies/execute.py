"""One run of a study, stored atomically: a temporary sibling folder renamed into place.

A run folder is complete if and only if it exists under its final name: the run is
written into ``.tmp-<name>-<random>`` beside it (the output contract of
``saropt solve`` plus ``run.json``, written last), then ``os.rename``d.  A run that
is interrupted or fails removes its temporary folder; one whose process is killed
leaves it behind, and the runner removes such stale folders when it starts.

This module is what the worker processes import; it must stay importable without
the runner (dask workers unpickle :func:`execute_run` by reference).
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import signal
import time
import traceback
import uuid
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
    "limit_threads",
    "outcome_dict",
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
    """What a worker reports back: the run's name, success, wall time, or the error."""

    name: str
    ok: bool
    wall_time_s: float = 0.0
    skipped: bool = False
    error: str = ""
    details: str = ""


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
    limit_threads()
    import saropt.api
    import saropt.plots  # noqa: F401
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # idle workers ignore Ctrl-C (no noise)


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
    from saropt.api import run_scenario
    from saropt.world.scenario import parse_scenario

    started = datetime.now(timezone.utc).isoformat(timespec="seconds")
    t0 = time.perf_counter()
    scn = parse_scenario(task.scenario_data, task.name)
    dump = tmp / task.dump_dir if task.dump_dir else None
    run_scenario(scn, tmp, dump_problems=dump, plots=task.plots)
    wall = time.perf_counter() - t0
    _write_marker(tmp, task, wall, started)
    return wall


def execute_run(task: RunTask, out_root: str) -> RunOutcome:
    """Run ``task`` into ``out_root/task.name`` unless it is already there.

    Errors of the run are returned as a failed outcome (so a study goes on with the
    other runs); an interrupt removes the temporary folder and propagates.
    """
    final = Path(out_root) / task.name
    if final.is_dir():
        return RunOutcome(task.name, ok=True, skipped=True)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f"{TMP_PREFIX}{final.name}-{uuid.uuid4().hex[:12]}"
    if _IN_POOL_WORKER:
        signal.signal(signal.SIGINT, _RUN_SIGINT)
    stored = False
    try:
        wall = _simulate_into(task, tmp)
        try:
            os.rename(tmp, final)
        except OSError:
            if not final.is_dir():
                raise
            return RunOutcome(task.name, ok=True, skipped=True)  # another worker stored it first
        stored = True
        return RunOutcome(task.name, ok=True, wall_time_s=wall)
    except Exception as exc:  # noqa: BLE001 - a failed run is reported, the study goes on
        return RunOutcome(task.name, ok=False, error=f"{exc.__class__.__name__}: {exc}",
                          details=traceback.format_exc())
    finally:
        if not stored:
            shutil.rmtree(tmp, ignore_errors=True)
        if _IN_POOL_WORKER:
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def outcome_dict(outcome: RunOutcome) -> dict:
    """``outcome`` as a plain mapping (for failures.json)."""
    return asdict(outcome)
