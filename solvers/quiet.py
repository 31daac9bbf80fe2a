"""Silencing what C libraries print on the process's standard output.

Some libraries write to file descriptor 1 directly, whatever their log options
say (the HiGHS banner in ``highspy.Highs()``, Bonmin's node log), so redirecting
``sys.stdout`` does not help.  :func:`quiet_stdout` points descriptor 1 at
``/dev/null`` for the duration of a ``with`` block.  Descriptor 1 belongs to the
whole process: a lock serialises the redirection, nested and concurrent blocks
share one redirection (it ends when the last of them ends), and anything another
thread prints to descriptor 1 meanwhile is silenced too.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from collections.abc import Iterator

__all__ = ["quiet_stdout"]

_lock = threading.Lock()
_depth = 0
_saved_fd: int | None = None


def _enter() -> None:
    global _depth, _saved_fd
    with _lock:
        if _depth == 0:
            sys.stdout.flush()
            saved = os.dup(1)
            null = os.open(os.devnull, os.O_WRONLY)
            try:
                os.dup2(null, 1)
            finally:
                os.close(null)
            _saved_fd = saved
        _depth += 1


def _leave() -> None:
    global _depth, _saved_fd
    with _lock:
        _depth -= 1
        if _depth == 0 and _saved_fd is not None:
            os.dup2(_saved_fd, 1)
            os.close(_saved_fd)
            _saved_fd = None


@contextlib.contextmanager
def quiet_stdout(enabled: bool = True) -> Iterator[None]:
    """Discard what is written to file descriptor 1 inside the block (if ``enabled``)."""
    if not enabled:
        yield
        return
    _enter()
    try:
        yield
    finally:
        _leave()
