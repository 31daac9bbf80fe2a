"""The solver template: what every supervisory backend shares, and the one method a backend writes.

A backend subclasses :class:`Solver`, sets ``name`` (and the capability flags),
an options model ``Options`` (a subclass of :class:`SolverOptions`), the budget
presets ``budgets`` and, if its library raises exceptions that mean "the solver
failed" rather than "saropt has a bug", those exception classes in ``failures``.
It implements only :meth:`Solver._search`::

    class MySolver(Solver):
        name = "mine"
        Options = MyOptions                  # SolverOptions + the budget field(s)
        budgets = {"small": {"max_steps": 10}, "default": {"max_steps": 100},
                   "large": {"max_steps": 1000}}
        work_unit = "steps"

        def _search(self, problem, ctx):
            paths = ...                      # from ctx.warm, within ctx.options
            return SearchOutcome(candidates=[paths], bound=None, work=n_steps,
                                 budget_exhausted=n_steps >= ctx.options.max_steps)

:meth:`Solver.solve` does everything else: it checks the problem, repairs the
warm start (:func:`saropt.formulations.repair.repair`; the stay paths when there
is none) and scores it, turns an injected fault into FAILED, runs the search,
re-scores every candidate with :func:`saropt.formulations.evaluator.evaluate`
(infeasible candidates are dropped and counted), keeps the warm start when it is
better, checks the bound against the returned J (:class:`InvalidBound`; a bound is
never adjusted), sets the status and collects the statistics.

Failures: only :class:`SolverError` (and subclasses) and the classes a backend
lists in ``failures`` make a solve FAILED; any other exception is a bug and
propagates out of :meth:`Solver.solve`.

Budgets: every backend stops on a deterministic work budget (iterations, nodes,
evaluations, ...: option fields of its own) chosen by the presets "small",
"default" and "large"; options given explicitly override the preset (a nested
options model given as a mapping merges with the preset's key by key).  A wall-clock
limit exists only when ``time_limit_s`` is set; then ``ctx.deadline`` is the
moment the search must stop and the status TIME_LIMIT says that it did.

Progress: an anytime backend calls ``ctx.progress(stage, value, bound, work)`` as
its incumbent value or bound changes; the entries are the result's
``info["trace"]``, and a ``progress`` callback given to :meth:`Solver.solve` sees
each one as it is made.
"""

from __future__ import annotations

import difflib
import enum
import importlib
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from saropt.errors import InputError, InternalError, MissingPackage, SolverError, format_problems
from saropt.extras import install_line, missing_modules
from saropt.formulations.evaluator import evaluate
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import repair
from saropt.world.merge import deep_merge

__all__ = [
    "BOUND_TOLERANCE",
    "BUDGETS",
    "InjectedFault",
    "InvalidBound",
    "NothingFound",
    "OptionalPart",
    "Paths",
    "SearchContext",
    "SearchOutcome",
    "SolveResult",
    "SolveStatus",
    "Solver",
    "SolverError",
    "SolverOptionError",
    "SolverOptions",
    "SolverUnavailable",
    "relative_gap",
]

BUDGETS = ("small", "default", "large")

# A bound may lie below the returned J by this much (relative to 1 + |J|) before it
# counts as invalid: the libraries' feasibility and optimality tolerances.
BOUND_TOLERANCE = 1e-6

Paths = tuple[np.ndarray, ...]


class SolveStatus(enum.Enum):
    """How a solve ended."""

    OPTIMAL = "optimal"          # a bound within gap_tol of the returned J
    FEASIBLE = "feasible"        # feasible paths; the search ended by itself
    BUDGET = "budget"            # feasible paths; the work budget was used up
    TIME_LIMIT = "time_limit"    # feasible paths; the opt-in wall clock stopped the search
    INFEASIBLE = "infeasible"    # the program has no feasible point
    FAILED = "failed"            # a declared failure: the local paths stay in force

    @property
    def has_solution(self) -> bool:
        return self in (SolveStatus.OPTIMAL, SolveStatus.FEASIBLE, SolveStatus.BUDGET,
                        SolveStatus.TIME_LIMIT)


class SolverUnavailable(MissingPackage):
    """A library the backend (or one of its settings) needs is not installed."""


class SolverOptionError(InputError):
    """An unknown or invalid option; its message names ``supervisor.solver_options.<option>``."""


class InjectedFault(SolverError):
    """A solver error injected by ``faults.solver_error_rate``."""


class InvalidBound(SolverError):
    """A backend reported an upper bound below the exact J of the paths the solve returns."""


class NothingFound(SolverError):
    """The search returned no feasible candidate."""


@dataclass(frozen=True)
class OptionalPart:
    """A setting of a backend that needs a library the backend itself does not.

    ``option`` is the dotted option name (``"advanced.master"``), ``value`` the
    setting that needs ``modules`` (import names, e.g. ``("pyscipopt",)``).
    """

    option: str
    value: Any
    modules: tuple[str, ...]

    def missing(self) -> list[str]:
        """The modules of this part that are not installed."""
        return missing_modules(self.modules)

    def describe(self) -> str:
        """``advanced.master='scip' needs pyscipopt: pip install "saropt[scip]"``."""
        return (f"{self.option}={self.value!r} needs {', '.join(self.modules)}: "
                f"{install_line(self.modules)}")


class SolverOptions(BaseModel):
    """Options every backend has; a backend's model adds its budget fields and settings."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    gap_tol: float = Field(1e-6, ge=0.0, le=1.0, description="The solve is optimal when its "
                           "bound is within this relative gap.")
    time_limit_s: float | None = Field(None, gt=0.0, le=3600.0, description="An opt-in "
                                       "wall-clock limit in seconds (null: none).")
    threads: int = Field(1, ge=1, le=256, description="Threads the library may use (1 keeps "
                         "runs reproducible).")
    seed: int = Field(0, ge=0, le=2**31 - 1, description="Seeds every random choice of the "
                      "backend and its library.")


def relative_gap(bound: float | None, objective: float) -> float:
    """``(bound - objective) / max(|bound|, 1e-9)``, at least 0; inf without a finite pair."""
    if bound is None or not (np.isfinite(bound) and np.isfinite(objective)):
        return float("inf")
    return max(0.0, (bound - objective) / max(abs(bound), 1e-9))


@dataclass(frozen=True)
class SolveResult:
    """The outcome of one solve.

    ``objective`` is the evaluator's exact J of ``paths`` (never a backend's model
    value); ``bound`` an upper bound on the optimum where the method gives one;
    ``gap`` as a fraction.  A FAILED result carries the repaired warm start and its J.
    ``work`` counts the backend's work in ``work_unit``; ``iterations`` its outer
    iterations (rounds, restarts, kicks: see the backend).
    """

    status: SolveStatus
    paths: Paths
    objective: float
    bound: float | None = None
    wall_time_s: float = 0.0
    iterations: int = 0
    solver: str = ""
    message: str = ""
    info: dict = field(default_factory=dict)
    work: int = 0
    work_unit: str = ""
    budget: str = ""

    @property
    def gap(self) -> float | None:
        if self.bound is None or not np.isfinite(self.objective):
            return None
        return relative_gap(self.bound, self.objective)


@dataclass
class SearchContext:
    """What :meth:`Solver._search` gets besides the problem.

    ``warm`` is the repaired warm start (the stay paths if none was given) and
    ``warm_objective`` its exact J; ``warm_given`` / ``warm_repaired`` say whether a
    warm start was passed and whether repair changed it.  ``deadline`` is a
    ``time.perf_counter()`` value, set only when the user set ``time_limit_s``.
    ``trace`` holds the progress entries (:meth:`progress`), ``on_progress`` the
    caller's callback.
    """

    problem: SupervisorProblem
    warm: Paths
    warm_objective: float
    warm_given: bool
    warm_repaired: bool
    options: Any
    started: float
    deadline: float | None = None
    notes: list[str] = field(default_factory=list)
    trace: list[dict] = field(default_factory=list)
    on_progress: Callable[[dict], None] | None = None

    def elapsed(self) -> float:
        """Seconds since the solve started."""
        return time.perf_counter() - self.started

    def time_left(self) -> float:
        """Seconds to the deadline (inf without a wall-clock limit)."""
        return float("inf") if self.deadline is None else self.deadline - time.perf_counter()

    def out_of_time(self) -> bool:
        """Whether the opt-in wall clock has run out (never without ``time_limit_s``)."""
        return self.deadline is not None and time.perf_counter() >= self.deadline

    def note(self, text: str) -> None:
        """Add a line to the result's message."""
        self.notes.append(text)

    def progress(self, stage: str, value: float, bound: float | None, work: int) -> None:
        """Record the search's state after ``stage``: its best ``value`` (the backend's own
        model value), its ``bound`` (None: none yet) and the ``work`` done so far."""
        entry = {"stage": stage, "work": int(work), "time_s": self.elapsed(),
                 "value": float(value), "bound": None if bound is None else float(bound)}
        self.trace.append(entry)
        if self.on_progress is not None:
            self.on_progress(entry)


@dataclass
class SearchOutcome:
    """What a backend's search returns.

    - ``candidates``: feasible-looking paths (one array per robot each), scored by
      the evaluator in :meth:`Solver.solve`; order does not matter;
    - ``bound``: an upper bound on the optimum of J (None if the method gives none);
    - ``work``: the work done, in the backend's ``work_unit``;
    - ``budget_exhausted``: the search stopped because its work budget ran out;
    - ``timed_out``: the search stopped because ``ctx.deadline`` passed;
    - ``iterations``: the backend's outer iterations; ``info``: its own statistics.
    """

    candidates: list[Sequence[np.ndarray]] = field(default_factory=list)
    bound: float | None = None
    work: int = 0
    budget_exhausted: bool = False
    timed_out: bool = False
    iterations: int = 0
    info: dict = field(default_factory=dict)


def _as_paths(paths: Sequence[np.ndarray]) -> Paths:
    return tuple(np.asarray(p, dtype=int).reshape(-1, 2) for p in paths)


def _fields_at(model: type[BaseModel], loc: Sequence[Any]) -> list[str]:
    """The option names of the (nested) options model at ``loc`` (empty if there is none)."""
    for part in loc:
        field_info = model.model_fields.get(str(part))
        sub = getattr(field_info, "annotation", None)
        if not (isinstance(sub, type) and issubclass(sub, BaseModel)):
            return []
        model = sub
    return sorted(model.model_fields)


def _option_problem(model: type[BaseModel], solver: str, err: dict) -> tuple[str, str]:
    """``(supervisor.solver_options.<option>, reason)`` of one pydantic error of ``model``."""
    loc = tuple(err.get("loc", ()))
    key = ".".join(["supervisor.solver_options", *(str(p) for p in loc)])
    if err.get("type") == "extra_forbidden":
        known = _fields_at(model, loc[:-1])
        close = difflib.get_close_matches(str(loc[-1]), known, n=1, cutoff=0.6) if loc else []
        hint = f"did you mean `{close[0]}`?" if close else f"known: {', '.join(known)}"
        return key, f"unknown option of solver {solver!r}; {hint}"
    msg = err.get("msg", "invalid value").removeprefix("Value error, ")
    given = err.get("input")
    if isinstance(given, (bool, int, float, str)) and err.get("type", "").endswith(
            ("_type", "_parsing", "literal_error")):
        text = repr(given)
        msg = f"{msg}, not {text if len(text) <= 40 else text[:37] + '...'}"
    return key, f"{msg} (solver {solver!r})"


def _option_value(options: BaseModel, dotted: str) -> Any:
    """The value of the (possibly nested) option ``dotted`` of ``options``."""
    value: Any = options
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


def _resolve_failure(entry: type[BaseException] | str) -> type[BaseException] | None:
    """An exception class, or the one ``"module:Name"`` names (None if its module is missing)."""
    if not isinstance(entry, str):
        return entry
    module, _, attr = entry.partition(":")
    try:
        obj: Any = importlib.import_module(module)
    except ImportError:
        return None
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


class Solver(ABC):
    """A supervisory solver backend (see the module docstring for what a subclass writes).

    Class attributes: ``name``; ``description``; ``requires`` (import names checked
    with :func:`importlib.util.find_spec`, without importing them); the flags
    ``gives_bound``, ``exact`` (proves optimality of the program it solves),
    ``supports_chance``, ``anytime``; ``Options``; ``budgets``; ``work_unit``;
    ``failures`` (exception classes, or ``"module:Name"`` strings imported on
    first use, that count as solver failures); ``optional_parts`` (settings that
    need a library of an extra, :class:`OptionalPart`: choosing one without its
    library is a :class:`SolverUnavailable` naming the install line).
    """

    name: ClassVar[str]
    description: ClassVar[str] = ""
    requires: ClassVar[tuple[str, ...]] = ()
    gives_bound: ClassVar[bool] = False
    exact: ClassVar[bool] = False
    supports_chance: ClassVar[bool] = True
    anytime: ClassVar[bool] = False
    Options: ClassVar[type[SolverOptions]] = SolverOptions
    budgets: ClassVar[dict[str, dict[str, Any]]] = {b: {} for b in BUDGETS}
    work_unit: ClassVar[str] = ""
    failures: ClassVar[tuple[type[BaseException] | str, ...]] = ()
    optional_parts: ClassVar[tuple[OptionalPart, ...]] = ()

    def __init__(self, *, budget: str = "default", **options: Any) -> None:
        if budget not in self.budgets:
            raise SolverOptionError(f"supervisor.budget: {budget!r} is not one of "
                                    f"{', '.join(self.budgets)} (solver {self.name!r})")
        self.budget = budget
        self.options = self.make_options(deep_merge(self.budgets[budget], options))
        for part in self.optional_parts:
            if _option_value(self.options, part.option) == part.value and part.missing():
                raise SolverUnavailable(f"supervisor.solver_options.{part.option}: "
                                        f"{part.value!r} (solver {self.name!r})", part.missing())

    @classmethod
    def make_options(cls, values: dict[str, Any]) -> SolverOptions:
        """``cls.Options(**values)``; :class:`SolverOptionError` naming every invalid option
        (``supervisor.solver_options.<option>``, nested ones dotted) in its ``problems``."""
        try:
            return cls.Options(**values)
        except ValidationError as exc:
            problems = [_option_problem(cls.Options, cls.name, err) for err in exc.errors()]
            raise SolverOptionError(format_problems(problems), problems) from None

    @classmethod
    def is_available(cls) -> bool:
        """Whether every library of ``requires`` is installed."""
        return not missing_modules(cls.requires)

    @classmethod
    def install_hint(cls) -> str:
        """The command that installs the missing libraries of ``requires`` ("" if none)."""
        missing = missing_modules(cls.requires)
        return install_line(missing) if missing else ""

    @classmethod
    def missing_parts(cls) -> list[OptionalPart]:
        """The optional parts whose libraries are not installed."""
        return [p for p in cls.optional_parts if p.missing()]

    @classmethod
    def declared_failures(cls) -> tuple[type[BaseException], ...]:
        """:class:`SolverError` and the backend's ``failures``, imported."""
        found = (_resolve_failure(f) for f in cls.failures)
        return (SolverError, *(f for f in found if f is not None))

    # ------------------------------------------------------------------ the template
    def solve(self, problem: SupervisorProblem, warm_start: Sequence[np.ndarray] | None = None,
              *, fault: SolverError | None = None,
              progress: Callable[[dict], None] | None = None) -> SolveResult:
        """Solve ``problem`` from ``warm_start`` (one path per robot, repaired if needed).

        Returns FAILED for a declared failure (``fault``, the backend's declared
        errors, nothing feasible found, an invalid bound); raises for anything else.
        ``progress`` receives every progress entry of an anytime backend as it is made.
        """
        t0 = time.perf_counter()
        if not isinstance(problem, SupervisorProblem):
            raise TypeError(f"solve() needs a SupervisorProblem, not {type(problem).__name__}")
        if fault is not None and not isinstance(fault, SolverError):
            raise TypeError(f"fault must be a SolverError, not {type(fault).__name__}")
        given = None if warm_start is None else _as_paths(warm_start)
        warm = _as_paths(repair(problem, given))
        ev = evaluate(problem, warm)
        if ev.violations:
            raise InternalError(f"repair left violations: {'; '.join(ev.violations)}")
        repaired = given is not None and (len(given) != len(warm) or any(
            a.shape != b.shape or (a != b).any() for a, b in zip(given, warm)))
        limit = self.options.time_limit_s
        ctx = SearchContext(problem, warm, ev.objective, given is not None, repaired,
                            self.options, t0,
                            None if limit is None else t0 + 0.97 * limit - 0.002,
                            on_progress=progress)
        if fault is not None:
            return self._failed(ctx, fault)
        if problem.chance_epsilon is not None and not self.supports_chance:
            return self._failed(ctx, SolverError(f"{self.name} does not support chance "
                                                 "constraints"))
        try:
            outcome = self._search(problem, ctx)
        except self.declared_failures() as exc:
            return self._failed(ctx, exc)
        return self._finish(ctx, outcome)

    @abstractmethod
    def _search(self, problem: SupervisorProblem, ctx: SearchContext) -> SearchOutcome:
        """The backend's search: candidates, a bound, the work done (see :class:`SearchOutcome`)."""

    # ------------------------------------------------------------------ bookkeeping
    def _result(self, ctx: SearchContext, status: SolveStatus, paths: Paths, objective: float,
                message: str, outcome: SearchOutcome | None = None, bound: float | None = None,
                info: dict | None = None) -> SolveResult:
        out = outcome if outcome is not None else SearchOutcome()
        return SolveResult(status=status, paths=paths, objective=float(objective), bound=bound,
                           wall_time_s=ctx.elapsed(), iterations=int(out.iterations),
                           solver=self.name, message=message,
                           info={**out.info, **(info or {}), "warm_objective": ctx.warm_objective,
                                 **({"trace": ctx.trace} if ctx.trace else {})},
                           work=int(out.work), work_unit=self.work_unit, budget=self.budget)

    def _failed(self, ctx: SearchContext, exc: BaseException,
                outcome: SearchOutcome | None = None) -> SolveResult:
        """FAILED with the repaired warm start (the paths that stay in force)."""
        msg = "; ".join([*ctx.notes, f"{type(exc).__name__}: {exc}"])
        return self._result(ctx, SolveStatus.FAILED, ctx.warm, ctx.warm_objective, msg, outcome,
                            info={"error": type(exc).__name__})

    def _finish(self, ctx: SearchContext, outcome: SearchOutcome) -> SolveResult:
        """Score the candidates, keep the warm start if better, check the bound, set the status."""
        problem = ctx.problem
        best: Paths | None = None
        best_j = -np.inf
        dropped = 0
        for cand in outcome.candidates:
            paths = _as_paths(cand)
            ev = evaluate(problem, paths)
            if ev.violations:
                if dropped == 0:
                    ctx.note(f"infeasible candidate dropped ({'; '.join(ev.violations)})")
                dropped += 1
            elif best is None or ev.objective > best_j:
                best, best_j = paths, ev.objective
        info = {"dropped_candidates": dropped}
        if best is None:
            return self._failed(ctx, NothingFound(
                f"nothing found ({len(outcome.candidates)} candidates, {dropped} infeasible)"),
                outcome)
        source = "search"
        if ctx.warm_objective > best_j:
            best, best_j, source = ctx.warm, ctx.warm_objective, "warm_start"
        info["source"] = source
        bound = outcome.bound
        if bound is not None:
            bound = float(bound)
            if not np.isfinite(bound) or bound < best_j - BOUND_TOLERANCE * (1.0 + abs(best_j)):
                return self._failed(ctx, InvalidBound(
                    f"bound {bound!r} is below the exact J {best_j!r} of the returned paths"),
                    outcome)
        if bound is not None and relative_gap(bound, best_j) <= self.options.gap_tol:
            status = SolveStatus.OPTIMAL
        elif outcome.timed_out:
            status = SolveStatus.TIME_LIMIT
        elif outcome.budget_exhausted:
            status = SolveStatus.BUDGET
        else:
            status = SolveStatus.FEASIBLE
        return self._result(ctx, status, best, best_j, "; ".join(ctx.notes), outcome, bound, info)
