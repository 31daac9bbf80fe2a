"""One registry for controllers and solver backends.

A name resolves, in this order, to

- a name registered at run time (:func:`register_solver`, :func:`register_controller`);
- a built-in name (``"cooperative"``, ``"paths"``, ...);
- a name published by an installed distribution under the entry-point group
  ``saropt.solvers`` or ``saropt.controllers``;
- ``"package.module:Class"``: an importable class, **only** when importing code named
  by data was allowed (:func:`allow_plugin_imports`, the environment variable
  ``SAROPT_ALLOW_CODE_FROM_DATA=1`` or the command-line flag ``--allow-plugin-imports``).
  Importing a module runs its code, so by default such a string is refused before
  anything is imported: a scenario, study or problem file is data and never makes
  saropt run code.

A class or an instance may be given wherever a name may.  Built-ins and entry
points are imported only when used, so a missing library costs nothing until then.
An abstract class (such as ``Controller`` or ``Solver`` themselves) is refused.
"""

from __future__ import annotations

import contextlib
import difflib
import importlib
import importlib.metadata
import inspect
import os
from collections.abc import Callable
from typing import Any, Generic, TypeVar

import numpy as np
from pydantic import ValidationError

from saropt.controllers.base import Controller
from saropt.errors import InputError
from saropt.extras import missing_modules
from saropt.solvers.base import Solver, SolverUnavailable
from saropt.world.names import CONTROLLER_TARGETS, SOLVER_TARGETS
from saropt.world.scenario import Scenario

__all__ = [
    "CONTROLLERS",
    "SOLVERS",
    "Registry",
    "ALLOW_IMPORTS_VARIABLE",
    "PluginImportRefused",
    "RegistryError",
    "allow_plugin_imports",
    "plugin_imports_allowed",
    "build_controller",
    "available_solvers",
    "make_solver",
    "scenario_solver_options",
    "solver_names",
    "register_controller",
    "register_solver",
]

T = TypeVar("T")


class RegistryError(InputError):
    """A controller or solver name that resolves to nothing usable."""


class PluginImportRefused(RegistryError):
    """A ``"module:Class"`` name while importing code named by data is not allowed."""


ALLOW_IMPORTS_VARIABLE = "SAROPT_ALLOW_CODE_FROM_DATA"
"""Set to ``1`` to let ``"module:Class"`` names import (and so run) the module they name."""

_REGISTER_HINT = ("use an entry point ({group}) or saropt.{func}, or opt in: "
                  f"{ALLOW_IMPORTS_VARIABLE}=1 / --allow-plugin-imports")


def plugin_imports_allowed() -> bool:
    """Whether ``"module:Class"`` names may import their module (the opt-in is set)."""
    return os.environ.get(ALLOW_IMPORTS_VARIABLE, "").strip().lower() in {"1", "true", "yes"}


@contextlib.contextmanager
def allow_plugin_imports(allowed: bool = True):
    """Within the block, ``"module:Class"`` names import their module (``allowed``) or are
    refused.  Sets :data:`ALLOW_IMPORTS_VARIABLE`, so worker processes started inside inherit it."""
    old = os.environ.get(ALLOW_IMPORTS_VARIABLE)
    if allowed:
        os.environ[ALLOW_IMPORTS_VARIABLE] = "1"
    else:
        os.environ.pop(ALLOW_IMPORTS_VARIABLE, None)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(ALLOW_IMPORTS_VARIABLE, None)
        else:
            os.environ[ALLOW_IMPORTS_VARIABLE] = old


def _import_target(target: str) -> Any:
    """The object ``"package.module:Attr"`` names; ImportError/AttributeError if absent."""
    module, _, attr = target.partition(":")
    obj = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def _short(value: object, limit: int = 80, quote: bool = True) -> str:
    """``repr(value)`` (or ``str`` without ``quote``) cut to ``limit`` characters, so that an
    error line stays one short line."""
    text = repr(value) if quote else " ".join(str(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


class Registry(Generic[T]):
    """Names of one kind of plug-in (``kind``), each resolving to a subclass of ``base``."""

    def __init__(self, kind: str, base: type[T], builtins: dict[str, str], group: str) -> None:
        self.kind = kind
        self.base = base
        self.group = group
        self._builtins = dict(builtins)
        self._registered: dict[str, type[T] | str] = {}

    def register(self, name: str, target: type[T] | str | None = None, *,
                 override: bool = False) -> Callable[[type[T]], type[T]] | type[T]:
        """Register ``target`` (a class or ``"module:Class"``) under ``name``.

        Used without ``target`` it is a class decorator.  Registering a taken name
        needs ``override=True``.
        """
        if not isinstance(name, str) or not name or ":" in name:
            raise RegistryError(f"{self.kind} name {name!r}: must be a non-empty string without ':'")

        def add(obj: type[T] | str) -> type[T] | str:
            if not override and name in self.names():
                raise RegistryError(f"{self.kind} {name!r} is already registered")
            if not isinstance(obj, str):
                self._check_class(obj, name)
            self._registered[name] = obj
            return obj

        if target is None:
            return add  # type: ignore[return-value]
        add(target)
        return target  # type: ignore[return-value]

    def unregister(self, name: str) -> None:
        """Remove a name registered at run time."""
        self._registered.pop(name, None)

    def _entry_points(self) -> dict[str, importlib.metadata.EntryPoint]:
        return {ep.name: ep for ep in importlib.metadata.entry_points(group=self.group)}

    def names(self) -> list[str]:
        """Every name that resolves without a module path: built-in, registered, entry points."""
        out = list(self._builtins)
        out += [n for n in self._registered if n not in out]
        out += [n for n in sorted(self._entry_points()) if n not in out]
        return out

    def builtin_names(self) -> list[str]:
        return list(self._builtins)

    def _check_class(self, obj: object, spec: object) -> type[T]:
        if not (isinstance(obj, type) and issubclass(obj, self.base)):
            raise RegistryError(
                f"{self.kind} {_short(spec)} is not a subclass of {self.base.__module__}.{self.base.__name__}")
        if inspect.isabstract(obj) or obj is self.base:
            raise RegistryError(f"{self.kind} {_short(spec)} is an abstract class; name a concrete "
                                f"subclass of {self.base.__name__}")
        return obj

    def _unknown(self, spec: str) -> str:
        """The message for a name that resolves to nothing: the closest names, every name."""
        names = self.names()
        close: list[str] = []
        if len(spec) <= 80:  # a long text is no typo of a name
            close = difflib.get_close_matches(spec, names, n=1, cutoff=0.5)
            if not close and spec:
                close = [n for n in names if n.startswith(spec.lower())][:1]
        hint = f"did you mean {close[0]!r}? " if close else ""
        return f"unknown {self.kind} {_short(spec)}; {hint}known {self.kind}s: {', '.join(names)}"

    def _refuse_import(self, spec: str) -> None:
        func = "register_solver" if self.kind == "solver" else "register_controller"
        raise PluginImportRefused(f"{self.kind} {_short(spec, 60)} not imported: a module name in "
                                  "data runs code; "
                                  + _REGISTER_HINT.format(group=self.group, func=func))

    def get_class(self, spec: str | type[T] | T) -> type[T]:
        """The class ``spec`` names (or is, or is an instance of)."""
        if isinstance(spec, self.base):
            return type(spec)
        if isinstance(spec, type):
            return self._check_class(spec, spec)
        if not isinstance(spec, str):
            raise RegistryError(f"{self.kind} {spec!r}: expected a name, 'module:Class', a class or an instance")
        try:
            if spec in self._registered:
                obj = self._registered[spec]
                obj = _import_target(obj) if isinstance(obj, str) else obj
            elif spec in self._builtins:
                obj = _import_target(self._builtins[spec])
            elif spec in (eps := self._entry_points()):
                obj = eps[spec].load()
            elif ":" in spec:
                if not plugin_imports_allowed():
                    self._refuse_import(spec)
                obj = _import_target(spec)
            else:
                raise RegistryError(self._unknown(spec))
        except (ImportError, AttributeError) as exc:
            raise RegistryError(f"{self.kind} {_short(spec)} cannot be loaded: {type(exc).__name__}: "
                                f"{_short(exc, 120, quote=False)}") from None
        return self._check_class(obj, spec)


CONTROLLERS: Registry[Controller] = Registry(
    "controller", Controller, CONTROLLER_TARGETS, "saropt.controllers")

SOLVERS: Registry[Solver] = Registry("solver", Solver, SOLVER_TARGETS, "saropt.solvers")


def register_solver(name: str, target: type[Solver] | str | None = None, *, override: bool = False):
    """Register a solver backend under ``name`` (also usable as a class decorator)."""
    return SOLVERS.register(name, target, override=override)


def register_controller(name: str, target: type[Controller] | str | None = None, *,
                        override: bool = False):
    """Register a controller under ``name`` (also usable as a class decorator)."""
    return CONTROLLERS.register(name, target, override=override)


def make_solver(spec: str | type[Solver] | Solver, options: dict | None = None,
                key: str = "solver", *, budget: str = "default", **more_options) -> Solver:
    """A solver instance from a name, ``"module:Class"``, a class or an instance.

    ``budget`` picks the backend's work-budget preset ("small", "default",
    "large"); ``options`` override it.  An unknown or invalid option is a
    :class:`~saropt.solvers.base.SolverOptionError` (an :class:`InputError`)
    naming ``supervisor.solver_options.<option>``.
    """
    options = {**(options or {}), **more_options}
    if isinstance(spec, Solver):
        if options or budget != "default":
            raise InputError("supervisor.solver_options: options and budgets cannot be given "
                             "with a solver instance")
        return spec
    try:
        cls = SOLVERS.get_class(spec)
    except RegistryError as exc:
        raise RegistryError(f"{key}: {exc}") from None
    if not cls.is_available():
        raise SolverUnavailable(f"{key}: solver {cls.name!r}", missing_modules(cls.requires))
    bad = [k for k in options if not isinstance(k, str) or k == "budget"]
    if bad:
        raise InputError(f"supervisor.solver_options: {bad[0]!r} is not an option name "
                         "(the preset is supervisor.budget)")
    try:
        return cls(budget=budget, **options)
    except ValidationError as exc:  # a backend's own options model refused an option
        raise InputError(f"supervisor.solver_options: {_short(exc, 200, quote=False)}") from None
    # Any other exception of the constructor (TypeError, ValueError, ...) is the backend's
    # bug and propagates: the base class reports bad options as SolverOptionError.


def scenario_solver_options(scn: Scenario) -> dict:
    """The solver options a scenario sets: ``supervisor.time_limit_s`` (if set) under
    ``supervisor.solver_options``, which win."""
    sup = scn.supervisor
    base = {} if sup.time_limit_s is None else {"time_limit_s": sup.time_limit_s}
    return {**base, **sup.solver_options}


def build_controller(scn: Scenario, rng: np.random.Generator,
                     controller: str | type[Controller] | Controller | None = None,
                     solver: str | type[Solver] | Solver | None = None) -> Controller:
    """The controller of ``scn`` (or ``controller``), with its supervisor if it uses one.

    The supervisor's backend gets the scenario's ``supervisor.budget`` preset and
    its solver options (see :func:`scenario_solver_options`); a solver instance
    is used as it is.
    """
    spec = scn.controller if controller is None else controller
    if isinstance(spec, Controller):
        return spec
    try:
        cls = CONTROLLERS.get_class(spec)
    except RegistryError as exc:
        raise RegistryError(f"controller: {exc}") from None
    if not cls.needs_solver:
        return cls(scn, rng)
    from saropt.solvers.supervisor import Supervisor

    chosen = scn.solver if solver is None else solver
    backend = chosen if isinstance(chosen, Solver) else make_solver(
        chosen, scenario_solver_options(scn), budget=scn.supervisor.budget)
    return cls(scn, rng, supervisor=Supervisor(scn, rng, backend))


def solver_names() -> list[str]:
    """Every solver name that resolves without a module path."""
    return SOLVERS.names()


def available_solvers() -> list[str]:
    """The solver names whose libraries are installed."""
    out = []
    for name in SOLVERS.names():
        try:
            if SOLVERS.get_class(name).is_available():
                out.append(name)
        except RegistryError:
            continue
    return out

