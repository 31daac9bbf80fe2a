"""What ``saropt solvers`` shows: every backend, whether its libraries are installed, and how to
install what is missing."""

from __future__ import annotations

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

    def line(self) -> str:
        """One line: name, availability, flags, description, and what to install."""
        if self.error:
            return f"{self.name:8s} missing    (cannot import: {self.error})"
        state = "available" if self.available else "not installed"
        text = f"{self.name:8s} {state:13s}  {', '.join(self.flags):28s} {self.description}"
        if self.install:
            text += f" (install: {self.install})"
        for part in self.missing_parts:
            text += f"; not installed: {part}"
        return text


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
