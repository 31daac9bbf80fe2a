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
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from multiprocessing import get_context

from saropt.errors import InputError, MissingPackage
from saropt.extras import missing_modules
from saropt.studies.execute import THREAD_VARIABLES, RunOutcome, execute_run, worker_init
from saropt.studies.spec import RunTask

__all__ = ["EXECUTORS", "WorkerDied", "check_executor", "map_processes", "progress_bar", "run_tasks"]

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


def _loop(backend, fn: Callable, args: Sequence[tuple], keys: Sequence[str],
          failed: Callable[[int, BaseException], object] | None = None
          ) -> Iterator[tuple[int, object]]:
    """``(k, fn(*args[k]))`` in the order they finish, at most ``backend.window`` calls
    submitted at a time: the one loop of both executors (``backend`` submits and waits).
    A call that raises one of ``backend.caught`` gives ``failed(k, exc)`` (without
    ``failed`` it propagates); a dead worker is :class:`WorkerDied`.  Closing the generator
    or an interrupt cancels the calls not started and stops those in progress."""
    queue, index = iter(enumerate(args)), {}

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
    """``(k, fn(*args[k]))`` for every k, in the order they finish: in this process with one
    job, else in a pool of ``jobs`` single-threaded ``spawn`` processes (as the runs).

    ``fn`` must be importable by reference.  Closing the generator or an interrupt cancels
    the rest and interrupts the calls in progress (``fn`` should wrap its work in
    :func:`~saropt.studies.execute.interruptible`).  An exception of ``fn`` propagates;
    a worker that dies is :class:`WorkerDied`.
    """
    if jobs == 1 or len(args) <= 1:
        return ((k, fn(*a)) for k, a in enumerate(args))
    return _lazy_loop(lambda: _Processes(min(jobs, len(args))), fn, args)


def _lazy_loop(backend: Callable, fn: Callable, args: Sequence[tuple]) -> Iterator[tuple[int, object]]:
    yield from _loop(backend(), fn, args, [""] * len(args))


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
    for _, res in _loop(backend(), execute_run, [(t, out_root) for t in tasks], keys, failed):
        yield res
