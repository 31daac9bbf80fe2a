"""A context manager that runs numpy's BLAS on a given number of threads, then restores it.

The path backend's matrix products are small and many; on a shared machine a
multi-threaded OpenBLAS spends most of its time waiting for cores (measured: a
4540 x 225 by 225 x 8 product 10x slower with two threads on a loaded 2-core
machine than with one), and one thread also makes the products' rounding
independent of the machine's core count.  It uses ``threadpoolctl`` when it is
installed, else the ``*openblas_set_num_threads*`` entry points of the OpenBLAS
libraries loaded in the process (found in ``/proc/self/maps``); where neither
works it does nothing.
"""

from __future__ import annotations

import contextlib
import ctypes
import re
from collections.abc import Iterator

__all__ = ["blas_threads"]


_HANDLES: list | None = None


def _openblas_handles() -> list[tuple[ctypes.CDLL, str, str]]:
    """(library, setter, getter) of every loaded OpenBLAS exposing thread control (cached)."""
    global _HANDLES
    if _HANDLES is None:
        _HANDLES = _find_openblas()
    return _HANDLES


def _find_openblas() -> list[tuple[ctypes.CDLL, str, str]]:
    """Scan the process's loaded libraries for OpenBLAS."""
    try:
        with open("/proc/self/maps") as f:
            maps = f.read()
    except OSError:
        return []
    out = []
    for path in sorted(set(re.findall(r"(/\S*openblas\S*\.so\S*)", maps))):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix, suffix in (("scipy_openblas", "64_"), ("scipy_openblas", ""),
                               ("openblas", "64_"), ("openblas", "")):
            setter, getter = f"{prefix}_set_num_threads{suffix}", f"{prefix}_get_num_threads{suffix}"
            if hasattr(lib, setter) and hasattr(lib, getter):
                out.append((lib, setter, getter))
                break
    return out


@contextlib.contextmanager
def blas_threads(n: int) -> Iterator[None]:
    """Run the body with BLAS limited to ``n`` threads (best effort)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        threadpool_limits = None
    if threadpool_limits is not None:
        with threadpool_limits(limits=int(n), user_api="blas"):
            yield
        return
    handles = _openblas_handles()
    saved = []
    for lib, setter, getter in handles:
        saved.append((lib, setter, int(getattr(lib, getter)())))
        getattr(lib, setter)(int(n))
    try:
        yield
    finally:
        for lib, setter, old in saved:
            getattr(lib, setter)(old)
