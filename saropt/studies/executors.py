"""Where study runs execute: in this process, a local process pool, or a dask cluster.

Each executor is a generator of :class:`~saropt.studies.execute.RunOutcome` in
the order the runs finish.  Closing the generator (or an interrupt) cancels the
runs not yet started; every run is a pure function of its task, so the executors
give the same results (timing aside).

No worker outlives the study's main process: local pool workers watch their parent
(:func:`~saropt.studies.execute.watch_parent`), and the worker processes of a dask
``LocalCluster`` exit when their parent's pipe closes (distributed's own guard).  On
an interrupt (Ctrl-C, SIGTERM) the runs in progress in the pool get SIGINT and stop.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from multiprocessing import get_context

from saropt.errors import InputError
from saropt.extras import install_line, missing_modules
from saropt.studies.execute import THREAD_VARIABLES, RunOutcome, execute_run, worker_init
from saropt.studies.spec import RunTask

__all__ = ["EXECUTORS", "WorkerDied", "check_executor", "map_processes", "run_tasks"]

EXECUTORS = ("local", "dask")


class WorkerDied(InputError):
    """A worker process ended without reporting (killed, out of memory): a problem of the
    environment, not of saropt, so an :class:`~saropt.errors.InputError` (exit 2)."""


@contextmanager
def _single_threaded_children():
    """Children started inside inherit one-thread BLAS/OpenMP settings; restored after."""
    saved = {v: os.environ.get(v) for v in THREAD_VARIABLES}
    for v in THREAD_VARIABLES:
        os.environ[v] = "1"
    try:
        yield
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


@contextmanager
def _children_start_deaf():
    """Worker processes started inside begin with SIGINT blocked (the mask is inherited
    through exec): a Ctrl-C while they import cannot print a traceback from them; their
    initializer (:func:`~saropt.studies.execute.worker_init`) ignores it, then unblocks it.
    In this process the signal stays pending and is handled when the block ends."""
    if threading.current_thread() is not threading.main_thread() or \
            not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _in_process(tasks: list[RunTask], out_root: str) -> Iterator[RunOutcome]:
    for task in tasks:
        yield execute_run(task, out_root)


def _pool(fn: Callable, args: Sequence[tuple], jobs: int,
          interrupted: Callable[[int], object] | None = None) -> Iterator[tuple[int, object]]:
    """``(k, fn(*args[k]))`` in the order they finish, in a pool of ``jobs`` single-threaded
    ``spawn`` processes, at most ``jobs`` calls submitted at a time (nothing waits in the
    pool's queue, and after an interrupt no further call starts).  A call interrupted in
    its worker gives ``interrupted(k)`` (without: the KeyboardInterrupt propagates)."""
    queue = iter(enumerate(args))
    with _single_threaded_children():  # spawn starts workers at submit time
        pool = ProcessPoolExecutor(max_workers=min(jobs, len(args)), mp_context=get_context("spawn"),
                                   initializer=worker_init)
        index: dict = {}

        def submit_next() -> None:
            item = next(queue, None)
            if item is not None:
                with _children_start_deaf():
                    index[pool.submit(fn, *item[1])] = item[0]

        for _ in range(jobs):
            submit_next()
        finished = False
        try:
            while index:
                done, _ = wait(list(index), return_when=FIRST_COMPLETED)
                for fut in done:
                    k = index.pop(fut)
                    try:
                        res = fut.result()
                    except BrokenProcessPool:
                        raise WorkerDied("a worker process died before finishing its work") from None
                    except KeyboardInterrupt:  # only that worker was interrupted
                        if interrupted is None:
                            raise
                        res = interrupted(k)
                    submit_next()
                    yield k, res
            finished = True
        finally:
            for fut in index:
                fut.cancel()
            if not finished:  # interrupted (Ctrl-C, SIGTERM, closed): stop the calls in progress
                _interrupt_workers(pool)
            pool.shutdown(wait=True, cancel_futures=True)


def _process_pool(tasks: list[RunTask], out_root: str, jobs: int) -> Iterator[RunOutcome]:
    def interrupted(k: int) -> RunOutcome:
        return RunOutcome(tasks[k].name, ok=False, error="KeyboardInterrupt: run interrupted")

    for _, res in _pool(execute_run, [(t, out_root) for t in tasks], jobs, interrupted):
        yield res


def map_processes(fn: Callable, args: Sequence[tuple], jobs: int) -> Iterator[tuple[int, object]]:
    """``(k, fn(*args[k]))`` for every k, in the order they finish: in this process with one
    job, else in a pool of ``jobs`` single-threaded ``spawn`` processes (as the runs).

    ``fn`` must be importable by reference.  Closing the generator or an interrupt cancels
    the rest and interrupts the calls in progress (``fn`` should wrap its work in
    :func:`~saropt.studies.execute.interruptible`).  An exception of ``fn`` propagates;
    a worker that dies is :class:`WorkerDied`.
    """
    if jobs == 1 or len(args) <= 1:
        for k, a in enumerate(args):
            yield k, fn(*a)
        return
    yield from _pool(fn, args, jobs)


def _interrupt_workers(pool: ProcessPoolExecutor) -> None:
    """Send SIGINT to the pool's worker processes: a run in progress stops and removes its
    temporary folder; idle workers ignore it and end at shutdown."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        try:
            if proc.is_alive():
                os.kill(proc.pid, signal.SIGINT)
        except (OSError, ValueError, AttributeError):
            continue


def _dask(tasks: list[RunTask], out_root: str, jobs: int, scheduler: str | None) -> Iterator[RunOutcome]:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise InputError("--executor dask: dask.distributed cannot be imported: "
                         f"{install_line(('distributed',))}") from None
    cluster = None
    if scheduler is None:
        with _single_threaded_children():
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="20s")
        except OSError as exc:
            raise InputError(f"--scheduler {scheduler}: cannot connect ({exc})") from None
    names = {client.submit(execute_run, t, out_root, key=f"saropt-run-{t.fingerprint}-{t.name}",
                           pure=False): t.name for t in tasks}
    futures = list(names)
    try:
        for fut in as_completed(futures):
            try:
                res = fut.result()
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: report, go on
                res = RunOutcome(names[fut], ok=False, error=f"{exc.__class__.__name__}: {exc}")
            yield res
    finally:
        client.cancel(futures)
        client.close()
        if cluster is not None:
            cluster.close()


def check_executor(jobs: int, executor: str, scheduler: str | None) -> None:
    """InputError (naming the flag) for an impossible executor choice."""
    if jobs < 1:
        raise InputError(f"--jobs {jobs}: must be at least 1")
    if executor not in EXECUTORS:
        raise InputError(f"--executor {executor}: choose one of {', '.join(EXECUTORS)}")
    if scheduler is not None and executor != "dask":
        raise InputError("--scheduler: needs --executor dask")
    if executor == "dask" and (missing := missing_modules(("dask", "distributed"))):
        raise InputError(f"--executor dask: needs {', '.join(missing)} (not installed): "
                         f"{install_line(missing)}")


def run_tasks(tasks: list[RunTask], out_root: str, jobs: int = 1, executor: str = "local",
              scheduler: str | None = None) -> Iterator[RunOutcome]:
    """The outcomes of ``tasks`` as they finish, on the chosen executor.

    ``local`` with one job runs in this process; with more, in a pool of ``jobs``
    single-threaded processes started with ``spawn`` (fresh interpreters that
    inherit the one-thread BLAS/OpenMP settings, on every platform).  ``dask`` starts a
    ``LocalCluster`` of ``jobs`` one-thread worker processes, or connects to
    ``scheduler`` (its workers must see ``out_root`` at the same path).
    """
    check_executor(jobs, executor, scheduler)
    if not tasks:
        return iter(())
    if executor == "dask":
        return _dask(tasks, out_root, jobs, scheduler)
    if jobs == 1:
        return _in_process(tasks, out_root)
    return _process_pool(tasks, out_root, min(jobs, len(tasks)))
