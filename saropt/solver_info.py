"""What ``saropt solvers`` shows: every backend, whether its libraries are installed, and how to
install what is missing."""

from __future__ import annotations

import textwrap

from dataclasses import dataclass

from saropt.registry import SOLVERS, RegistryError

__all__ = ["SolverInfo", "solver_infos"]


@dataclass(frozen=True)
class SolverInfo:
    """What ``saropt solvers`` shows of one backend.

    ``available``: its libraries are installed; ``install``: the command that installs
    the missing ones ("" if none); ``missing_parts``: its settings whose libraries are
    not installed, each with its install line; ``error``: why the name cannot be
    loaded ("" if it can).
    """

    name: str
    available: bool
    flags: tuple[str, ...] = ()
    description: str = ""
    install: str = ""
    missing_parts: tuple[str, ...] = ()
    error: str = ""

    def line(self, width: int = 80) -> str:
        """The row of ``saropt solvers``: name, availability, flags (B bound, E exact, A
        anytime, C chance; ``-`` where not), description and what to install, wrapped to
        ``width`` columns."""
        if self.error:
            text, state, flags = f"cannot import: {self.error}", "missing", ""
        else:
            state = "available" if self.available else "not installed"
            flags = "".join(f[0].upper() if f in self.flags else "-" for f in FLAG_NAMES)
            text = self.description + (f" (install: {self.install})" if self.install else "")
            text += "".join(f"; not installed: {part}" for part in self.missing_parts)
        head = f"{self.name:8s} {state:13s}  {flags:4s}  "
        return "\n".join(textwrap.wrap(text, width, initial_indent=head,
                                        subsequent_indent=" " * len(head),
                                        break_on_hyphens=False, break_long_words=False))


FLAG_NAMES = ("bound", "exact", "anytime", "chance")
"""The capability flags, in the order of the ``flags`` column."""
FLAGS_LEGEND = "flags: B proves a bound, E exact model, A anytime, C chance constraints"


def solver_infos() -> list[SolverInfo]:
    """Every solver name that resolves without a module path, with its availability."""
    out = []
    for name in SOLVERS.names():
        try:
            cls = SOLVERS.get_class(name)
        except RegistryError as exc:
            out.append(SolverInfo(name, False, error=str(exc)))
            continue
        flags = tuple(f for f, on in (("bound", cls.gives_bound), ("exact", cls.exact),
                                      ("anytime", cls.anytime), ("chance", cls.supports_chance))
                      if on)
        out.append(SolverInfo(name, cls.is_available(), flags, cls.description,
                              cls.install_hint(), tuple(p.describe() for p in cls.missing_parts())))
    return out
