"""Running a native solver (HiGHS, SCIP) so that SIGINT and SIGTERM stop it within a moment.

Python runs its signal handlers only between bytecodes, so a handler cannot act while
the main thread is inside a long C++ call.  Here the native solve runs in a helper
thread (the bindings release the GIL) while the calling thread waits in short slices,
so the handler runs (Ctrl-C's KeyboardInterrupt, or the command line's SIGTERM
handler).  Then the solver is asked to stop (HiGHS through its interrupt callbacks,
SCIP through ``interruptSolve``), the helper thread is joined and the interrupt is
raised again in the caller: nothing of the interrupted solve is used.
"""

from __future__ import annotations

import threading

__all__ = ["WAIT_SLICE_S", "run_highs", "optimize_scip"]

WAIT_SLICE_S = 0.05
"""How long the waiting thread sleeps between looks at the native solve (seconds)."""


def _join(thread: threading.Thread, stop) -> None:
    """Wait for ``thread``; on an interrupt call ``stop()``, finish waiting, then re-raise."""
    try:
        while thread.is_alive():
            thread.join(WAIT_SLICE_S)
    except BaseException:
        stop()
        while thread.is_alive():
            try:
                thread.join(WAIT_SLICE_S)
            except BaseException:  # a second Ctrl-C while the solver winds down
                stop()
        raise


def _run_in_thread(target, stop):
    """``target()`` in a helper thread (see the module docstring); its return value."""
    box: dict = {}

    def work() -> None:
        try:
            box["value"] = target()
        except BaseException as exc:  # noqa: BLE001 - handed to the caller below
            box["error"] = exc

    thread = threading.Thread(target=work, name="saropt-native-solve", daemon=True)
    thread.start()
    _join(thread, stop)
    if "error" in box:
        raise box["error"]
    return box.get("value")


def run_highs(h):
    """``h.run()`` for a ``highspy.Highs`` instance, stoppable by SIGINT / SIGTERM; its status."""
    if threading.current_thread() is not threading.main_thread():
        return h.run()  # no signal reaches another thread: nothing to wait for
    flag = threading.Event()

    def on_interrupt(event) -> None:
        if flag.is_set():
            event.interrupt()

    subscribed = []
    for name in ("cbSimplexInterrupt", "cbIpmInterrupt", "cbMipInterrupt", "cbPdlpInterrupt"):
        cb = getattr(h, name, None)
        if cb is not None:
            cb += on_interrupt
            subscribed.append(cb)
    try:
        return _run_in_thread(h.run, flag.set)
    finally:
        for cb in subscribed:
            cb -= on_interrupt


def optimize_scip(model) -> None:
    """``model.optimize()`` for a PySCIPOpt model, stoppable by SIGINT / SIGTERM."""
    try:  # SCIP's own Ctrl-C handler would swallow the signal (and print to stdout)
        model.setParam("misc/catchctrlc", False)
    except (KeyError, LookupError, ValueError):  # pragma: no cover - older SCIP
        pass
    if threading.current_thread() is not threading.main_thread() or \
            not hasattr(model, "optimizeNogil"):
        model.optimize()
        return
    _run_in_thread(model.optimizeNogil, model.interruptSolve)
