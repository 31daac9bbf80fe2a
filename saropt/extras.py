"""The optional parts of saropt: which extra of the package installs which library.

``pip install saropt`` installs the core (numpy, scipy, networkx, scikit-fuzzy,
pydantic, ruamel.yaml, matplotlib, imageio, tqdm, HiGHS, cvxpy + Clarabel, CasADi);
the rest comes with an extra:

=========  ============================  ==============================================
extra      libraries                     what needs them
=========  ============================  ==============================================
``scip``   pyscipopt                     the ``scip`` backend, the SCIP master of ``paths``
``dask``   dask[distributed]             ``saropt study --executor dask``
``env``    gymnasium, pettingzoo         :mod:`saropt.env`
``video``  imageio-ffmpeg                MP4 animations
``fast``   numba                         ``EnvConfig(kernels="numba")``: compiled env steps
``all``    every one of the above
=========  ============================  ==============================================

A part is checked with :func:`importlib.util.find_spec`, so asking costs no import.
"""

from __future__ import annotations

import importlib.util

__all__ = ["EXTRAS", "extra_of", "install_line", "missing_modules"]

EXTRAS: dict[str, tuple[str, ...]] = {
    "scip": ("pyscipopt",),
    "dask": ("dask", "distributed"),
    "env": ("gymnasium", "pettingzoo"),
    "video": ("imageio_ffmpeg",),
    "fast": ("numba",),
}
"""extra name -> the import names of the libraries it installs."""


def missing_modules(modules: tuple[str, ...] | list[str]) -> list[str]:
    """The import names among ``modules`` that cannot be found (without importing any)."""
    out = []
    for name in modules:
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):  # a parent package missing, or a broken __spec__
            found = False
        if not found:
            out.append(name)
    return out


def extra_of(module: str) -> str | None:
    """The extra that installs the library imported as ``module`` (None: a core library)."""
    top = module.split(".", 1)[0]
    return next((extra for extra, mods in EXTRAS.items() if top in mods), None)


def install_line(modules: tuple[str, ...] | list[str]) -> str:
    """The command that installs ``modules``: ``pip install "saropt[scip]"`` for an extra's
    library, ``pip install NAME`` for any other."""
    extras = sorted({e for m in modules if (e := extra_of(m)) is not None})
    others = [m for m in modules if extra_of(m) is None]
    words = [f'"saropt[{",".join(extras)}]"'] if extras else []
    return "pip install " + " ".join(words + others)
