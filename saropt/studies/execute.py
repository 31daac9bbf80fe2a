"""Where and how the runs of a study execute, each stored atomically.

A run is written into ``.tmp-<name>-<random>`` beside its final folder (``run.json``, then
``manifest.json`` last); the study's main process, holding the output folder's lock,
renames it into place (:func:`store_run`), so a folder under its final name is complete.
The executors (:func:`run_tasks`: this process, a local ``spawn`` pool or a dask cluster)
yield outcomes as the runs finish; closing the generator or an interrupt cancels the runs
not started and SIGINTs those in progress.  No worker outlives the main process.  Workers
import this module by reference, so it must not import the runner.
"""

from __future__ import annotations

import json
import logging
import os
import platform
import shutil
import signal
import sys
import threading
import time
import traceback
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime, timezone
from multiprocessing import get_context
from pathlib import Path
from unittest.mock import patch

from saropt.errors import InputError, MissingPackage
from saropt.extras import missing_modules
from saropt.studies.spec import RunTask

__all__ = ["EXECUTORS", "RUN_FILE", "THREAD_VARIABLES", "TMP_PREFIX", "RunOutcome", "WorkerDied",
           "check_executor", "execute_run", "interruptible", "map_processes", "progress_bar",
           "run_tasks", "store_run", "worker_init"]

TMP_PREFIX = ".tmp-"
RUN_FILE = "run.json"
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                    "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")

_IN_POOL_WORKER = False
_RUN_SIGINT = signal.SIG_IGN  # a pool worker's SIGINT handler during a run


@dataclass(frozen=True)
class RunOutcome:
    """What a worker reports back: the run's name, success, wall time, or the error;
    ``staged``: the complete temporary folder of a successful run, for :func:`store_run`."""

    name: str
    ok: bool
    wall_time_s: float = 0.0
    skipped: bool = False
    error: str = ""
    details: str = ""
    staged: str = ""


def worker_init() -> None:
    """Initializer of a local pool worker: single-threaded, ended when its parent is gone,
    Ctrl-C only during a run (one started with SIGINT ignored keeps ignoring it)."""
    global _IN_POOL_WORKER, _RUN_SIGINT
    _IN_POOL_WORKER = True
    _RUN_SIGINT = signal.getsignal(signal.SIGINT)
    threading.Thread(target=_watch, args=(os.getppid(),), daemon=True,
                     name="saropt-parent-watch").start()
    os.environ.update(dict.fromkeys(THREAD_VARIABLES, "1"))
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass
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
    """Run ``task`` into a temporary folder beside ``out_root/task.name`` unless it is stored;
    an error of the run is a failed outcome, an interrupt removes the folder and propagates."""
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
    """Rename the staged folder of ``outcome`` to its final name (with the study's lock held):
    the outcome as stored, skipped if stored meanwhile, failed if the staged folder is gone."""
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


EXECUTORS = ("local", "dask")


class WorkerDied(InputError):
    """A worker process ended without reporting (killed, out of memory): a problem of the
    environment, not of saropt, so an :class:`~saropt.errors.InputError` (exit 2)."""


def _single_threaded_children():
    """Children started inside inherit one-thread BLAS/OpenMP settings; restored after."""
    return patch.dict(os.environ, dict.fromkeys(THREAD_VARIABLES, "1"))


@contextmanager
def _children_start_deaf():
    """Worker processes started inside begin with SIGINT blocked (inherited through exec),
    so a Ctrl-C while they import prints nothing; :func:`worker_init` unblocks it.  Here the
    signal stays pending until the block ends."""
    if threading.current_thread() is not threading.main_thread() or \
            not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class _Processes:
    """A pool of ``jobs`` single-threaded ``spawn`` processes, at most ``jobs`` calls submitted
    at a time (nothing waits in the pool's queue; after an interrupt no further call starts);
    a call interrupted in its worker raises KeyboardInterrupt in the loop."""

    caught: tuple[type[BaseException], ...] = (KeyboardInterrupt,)

    def __init__(self, jobs: int) -> None:
        self.window = jobs
        self.pool = ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"),
                                        initializer=worker_init)

    def submit(self, fn: Callable, args: tuple, key: str) -> Future:
        with _single_threaded_children(), _children_start_deaf():  # spawn starts workers here
            return self.pool.submit(fn, *args)

    def done(self, futures: list) -> set:
        return wait(futures, return_when=FIRST_COMPLETED)[0]

    def close(self, finished: bool) -> None:
        if not finished:  # interrupted (Ctrl-C, SIGTERM, closed): stop the calls in progress
            _interrupt_workers(self.pool)
        self.pool.shutdown(wait=True, cancel_futures=True)


class _Dask:
    """A dask.distributed ``LocalCluster`` of ``jobs`` one-thread worker processes, or the
    cluster at ``scheduler``; every call submitted at once (the cluster schedules), a call's
    exception (e.g. ``KilledWorker``) reported as its failure."""

    caught = (Exception,)

    def __init__(self, jobs: int, scheduler: str | None) -> None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise MissingPackage("--executor dask", ("distributed",)) from None
        self.window, self.cluster = 1 << 30, None
        if scheduler is None:
            with _single_threaded_children():
                self.cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                            dashboard_address=None, silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(scheduler, timeout="20s")
            except OSError as exc:
                raise InputError(f"--scheduler {scheduler}: cannot connect ({exc})") from None

    def submit(self, fn: Callable, args: tuple, key: str):
        return self.client.submit(fn, *args, key=key, pure=False)

    def done(self, futures: list) -> set:
        from dask.distributed import wait as dask_wait

        return dask_wait(futures, return_when="FIRST_COMPLETED").done

    def close(self, finished: bool) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _loop(start: Callable, fn: Callable, args: Sequence[tuple], keys: Sequence[str],
          failed: Callable[[int, BaseException], object] | None = None
          ) -> Iterator[tuple[int, object]]:
    """``(k, fn(*args[k]))`` in the order they finish, at most ``backend.window`` submitted at
    a time: the one loop of both executors.  A call raising one of ``backend.caught`` gives
    ``failed(k, exc)`` (without ``failed`` it propagates); a dead worker is :class:`WorkerDied`."""
    backend, queue, index = start(), iter(enumerate(args)), {}

    def submit_next() -> None:
        if (item := next(queue, None)) is not None:
            index[backend.submit(fn, item[1], keys[item[0]])] = item[0]

    finished = False
    try:
        for _ in range(min(backend.window, len(args))):
            submit_next()
        while index:
            for fut in backend.done(list(index)):
                k = index.pop(fut)
                try:
                    res = fut.result()
                except BrokenProcessPool:
                    raise WorkerDied("a worker process died before finishing its work") from None
                except backend.caught as exc:
                    if failed is None:
                        raise
                    res = failed(k, exc)
                submit_next()
                yield k, res
        finished = True
    finally:
        for fut in index:
            fut.cancel()
        backend.close(finished)


def map_processes(fn: Callable, args: Sequence[tuple], jobs: int) -> Iterator[tuple[int, object]]:
    """``(k, fn(*args[k]))`` for every k as they finish: in this process with one job, else in
    a pool of ``jobs`` single-threaded processes (``fn`` importable by reference, its work
    wrapped in :func:`interruptible`); an exception of ``fn`` propagates."""
    if jobs == 1 or len(args) <= 1:
        return ((k, fn(*a)) for k, a in enumerate(args))
    return _loop(lambda: _Processes(min(jobs, len(args))), fn, args, [""] * len(args))


def _interrupt_workers(pool: ProcessPoolExecutor) -> None:
    """Send SIGINT to the pool's worker processes: a run in progress stops and removes its
    temporary folder; idle workers ignore it and end at shutdown."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            if proc.is_alive():
                os.kill(proc.pid, signal.SIGINT)
        except (OSError, ValueError, AttributeError):
            continue


def progress_bar(total: int, show: bool, unit: str, desc: str, initial: int = 0
                 ) -> tuple[Callable[..., None], Callable[[], None]]:
    """(tick, close) of a tqdm bar on a terminal's stderr (``tick(name)`` counts one done, the
    name shown beside it); both do nothing when not shown, not on a terminal or for nothing."""
    if not show or not sys.stderr.isatty() or not total:
        return (lambda name="": None), (lambda: None)
    from tqdm import tqdm

    bar = tqdm(total=total, initial=initial, unit=unit, desc=desc, file=sys.stderr, leave=True)

    def tick(name: str = "") -> None:
        bar.set_postfix_str(name, refresh=False)
        bar.update(1)

    return tick, bar.close


def check_executor(jobs: int, executor: str, scheduler: str | None) -> None:
    """InputError (naming the flag) for an impossible executor choice."""
    if jobs < 1:
        raise InputError(f"--jobs {jobs}: must be at least 1")
    if executor not in EXECUTORS:
        raise InputError(f"--executor {executor}: choose one of {', '.join(EXECUTORS)}")
    if scheduler is not None and executor != "dask":
        raise InputError("--scheduler: needs --executor dask")
    if executor == "dask" and (missing := missing_modules(("dask", "distributed"))):
        raise MissingPackage("--executor dask", missing)


def run_tasks(tasks: list[RunTask], out_root: str, jobs: int = 1, executor: str = "local",
              scheduler: str | None = None) -> Iterator[RunOutcome]:
    """The outcomes of ``tasks`` as they finish: ``local`` with one job in this process, with
    more in a pool of ``jobs`` single-threaded ``spawn`` processes; ``dask`` on a
    ``LocalCluster`` of ``jobs`` one-thread workers, or at ``scheduler`` (whose workers must
    see ``out_root`` at the same path)."""
    check_executor(jobs, executor, scheduler)
    if not tasks:
        return iter(())
    if executor == "local" and jobs == 1:
        return (execute_run(t, out_root) for t in tasks)
    return _outcomes(lambda: _Dask(jobs, scheduler) if executor == "dask"
                     else _Processes(min(jobs, len(tasks))), tasks, out_root)


def _outcomes(backend: Callable, tasks: list[RunTask], out_root: str) -> Iterator[RunOutcome]:
    """The outcomes of ``tasks`` on the executor ``backend()`` (started at the first one)."""

    def failed(k: int, exc: BaseException) -> RunOutcome:
        why = "run interrupted" if isinstance(exc, KeyboardInterrupt) else str(exc)
        return RunOutcome(tasks[k].name, ok=False, error=f"{exc.__class__.__name__}: {why}")

    keys = [f"saropt-run-{t.fingerprint}-{t.name}" for t in tasks]
    for _, res in _loop(backend, execute_run, [(t, out_root) for t in tasks], keys, failed):
        yield res
