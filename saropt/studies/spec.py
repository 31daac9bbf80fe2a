"""The study file: which scenarios, controllers, solvers and seeds to cross (strict schema).

The schema is :class:`StudySpec` (with :class:`Variant` and :class:`Offline`); every key,
its type, default and meaning is in docs/study-format.md, generated from it.  A study runs
its base scenario under each variant (deep-merged overrides), for every seed and
controller; a solver only matters for controllers that call one (``needs_solver``:
cooperative and pure MPC), the other controllers run once per seed, recorded with solver
``-``.  After the runs, ``saropt study`` solves the problems the runs dumped with every
offline backend at every setting (:mod:`saropt.studies.offline`) into ``offline/``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (AfterValidator, BaseModel, ConfigDict, Field, Strict, ValidationError,
                      field_validator, model_validator)

from saropt.errors import InputError, format_problems, format_validation_error, validation_problems
from saropt.limits import check_run_size, check_study_size
from saropt.registry import CONTROLLERS, SOLVERS, RegistryError
from saropt.world.merge import deep_merge
from saropt.world.scenario import DEFAULT_SCENARIO_PATH, Scenario, parse_scenario, read_yaml

__all__ = ["BUILTIN_BASE", "NO_SOLVER", "RunTask", "Study", "StudySpec", "load_study",
           "parse_study", "plan_runs"]

NO_SOLVER = "-"
BUILTIN_BASE = "default"
_NAME = r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$"

NonNegInt = Annotated[int, Strict(), Field(ge=0)]
SafeName = Annotated[str, Strict(), Field(pattern=_NAME, max_length=80,
                                          description="letters, digits and _ . + - (used in folder names)")]
Seconds = Annotated[float, Strict(), Field(gt=0, le=3600)]


def _unique(v: list, what: str = "values") -> list:
    if len(set(v)) != len(v):
        raise InputError(f"{what} must not repeat")
    return v


Controllers = Annotated[list[str], Field(min_length=1),
                        AfterValidator(lambda v: _known_names(v, CONTROLLERS, "controller"))]
Solvers = Annotated[list[str], Field(min_length=1),
                    AfterValidator(lambda v: _known_names(v, SOLVERS, "solver"))]
SolverName = Annotated[str, AfterValidator(lambda v: _known_names([v], SOLVERS, "solver")[0])]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class SeedRange(_Strict):
    start: NonNegInt = 0
    count: Annotated[int, Strict(), Field(ge=1, le=100000)]


class Variant(_Strict):
    """One scenario of a study: the base with ``overrides``, run with ``controllers`` (default all).

    ``solvers`` (default all of the study's) are the backends its solver-calling
    controllers run with: a backend whose result does not depend on the variant's
    change (e.g. one without a work budget) need run in one variant only.

    ``borrow`` names an earlier scenario whose runs of the other controllers the report
    uses for this one: a sensitivity variant that changes only what some controllers
    use (e.g. the supervisor's backend) need not re-run the rest.
    """

    name: SafeName
    overrides: dict[str, Any] = Field(default_factory=dict, description="deep-merged into the base")
    controllers: Controllers | None = Field(
        None, description="the controllers this scenario runs (default: the study's)")
    solvers: Solvers | None = Field(
        None, description="the backends its solver-calling controllers run with (default: the study's)")
    borrow: SafeName | None = Field(None, description="an earlier scenario whose runs of the other "
                                    "controllers the report uses for this one")


Budget = Literal["small", "default", "large"]


class Offline(_Strict):
    """The offline comparison: which runs dump their supervisor problems, and what solves them.

    Every problem dumped by a run with solver ``from_solver`` (every run that calls a
    solver if None) into its ``dump_dir`` is solved by each of ``solvers`` at each
    work-budget preset of ``budgets`` (deterministic); ``max_per_run`` keeps that
    many problems of each run, evenly spaced over it; ``time_limits_s`` (opt-in)
    crosses the budgets with wall-clock limits.
    """

    dump_dir: SafeName = Field("problems", description="the folder of each run the problems go to")
    from_solver: SolverName | None = Field(None, description="the solver of the runs that dump problems "
                                    "(default: every run that calls a solver)")
    solvers: Solvers = Field(description="the backends that solve every dumped problem")
    budgets: Annotated[list[Budget], Field(min_length=1), AfterValidator(_unique)] = Field(
        ["default"], description="the work-budget presets each backend solves at")
    max_per_run: Annotated[int, Strict(), Field(ge=1, le=100000)] | None = Field(
        None, description="keep this many problems of each run, evenly spaced (default: all)")
    time_limits_s: Annotated[list[Seconds], Field(min_length=1), AfterValidator(_unique)] | None = Field(
        None, description="opt-in wall-clock limits crossed with the budgets (default: none)")

    def limits(self) -> list[float | None]:
        """The wall-clock settings: None (no clock) unless ``time_limits_s`` is given."""
        return [None] if self.time_limits_s is None else list(self.time_limits_s)


class StudySpec(_Strict):
    """The study file as written (the base scenario not yet resolved)."""

    name: SafeName
    description: str = Field("", description="one line on what the study measures")
    base: str | dict[str, Any] = Field(description="the base scenario: `default` (the built-in "
                                       "one), a scenario file (relative to the study file) or a "
                                       "scenario mapping")
    scenarios: Annotated[list[Variant], Field(min_length=1)] | None = Field(
        None, description="the variants of the base (default: the base alone)")
    seeds: Annotated[list[NonNegInt], Field(min_length=1, description="a list of seeds, or a mapping "
                                                 "{start, count} for start, start+1, ..."),
                     AfterValidator(lambda v: _unique(v, "seeds"))]
    steps: Annotated[int, Strict(), Field(ge=1, le=100000)] | None = Field(
        None, description="steps per run (default: the scenario's)")
    controllers: Controllers = Field(description="the controllers every scenario runs")
    solvers: Solvers | None = Field(
        None, description="the backends the solver-calling controllers run with, one run each "
        "(default: the scenario's solver)")
    time_limit_s: Seconds | None = Field(None, description="opt-in wall-clock limit per solver call "
                                         "(default: none, so the runs repeat exactly)")
    plots: Annotated[bool, Strict()] = Field(True, description="write each run's PNG plots")
    offline: Offline | None = Field(None, description="the offline comparison of the backends on "
                                    "the problems the runs dump")

    @field_validator("seeds", mode="before")
    @classmethod
    def _seed_range(cls, v):
        if isinstance(v, dict):
            try:
                rng = SeedRange.model_validate(v)
            except ValidationError as exc:
                raise InputError(format_validation_error(exc)) from None
            return list(range(rng.start, rng.start + rng.count))
        if not isinstance(v, list):
            # pydantic reports ValueError (not TypeError) as a validation error
            raise InputError("give a list of seeds or a mapping {start, count}")  # noqa: TRY004
        return v

    @model_validator(mode="after")
    def _unique_variants(self):
        if self.scenarios is not None:
            names = [s.name for s in self.scenarios]
            if len(set(names)) != len(names):
                raise InputError("scenarios: names must be unique")
            for k, var in enumerate(self.scenarios):
                extra = sorted(set(var.controllers or ()) - set(self.controllers))
                if extra:
                    raise InputError(f"scenarios.{k}.controllers: {', '.join(extra)} not among "
                                     "the study's controllers")
                if var.solvers is not None:
                    if self.solvers is None:
                        raise InputError(f"scenarios.{k}.solvers: needs the study's solvers list")
                    extra = sorted(set(var.solvers) - set(self.solvers))
                    if extra:
                        raise InputError(f"scenarios.{k}.solvers: {', '.join(extra)} not among "
                                         "the study's solvers")
                if var.borrow is not None and var.borrow not in names[:k]:
                    raise InputError(f"scenarios.{k}.borrow: {var.borrow!r} is not an earlier scenario")
        return self


def _known_names(values: list[str], known, what: str) -> list[str]:
    for v in values:
        try:
            known.get_class(v)
        except RegistryError as exc:
            raise InputError(str(exc)) from None
    return _unique(values, f"{what}s")


@dataclass(frozen=True)
class Study:
    """A validated study: resolved scenarios and what to cross.

    ``scenarios`` holds ``(name, Scenario, data)``, ``data`` being the mapping as
    written (base deep-merged with the variant's overrides): runs store and hash
    that, so a stored run stays comparable when the schema gains defaulted keys.
    """

    name: str
    description: str
    source: str
    scenarios: tuple[tuple[str, Scenario, dict], ...]
    seeds: tuple[int, ...]
    steps: int | None
    controllers: tuple[str, ...]
    solvers: tuple[str, ...] | None
    time_limit_s: float | None
    offline: Offline | None
    plots: bool = True
    scenario_controllers: dict[str, tuple[str, ...]] = field(default_factory=dict)
    borrow: dict[str, str] = field(default_factory=dict)
    scenario_solvers: dict[str, tuple[str, ...]] = field(default_factory=dict)

    def controllers_of(self, scenario: str) -> tuple[str, ...]:
        """The controllers run in ``scenario`` (a variant may run a subset)."""
        return self.scenario_controllers.get(scenario, self.controllers)

    def solvers_of(self, scenario: str, default: str) -> tuple[str, ...]:
        """The solvers run in ``scenario`` (a variant may run a subset; ``default``: the
        scenario's own solver when the study lists none)."""
        if scenario in self.scenario_solvers:
            return self.scenario_solvers[scenario]
        return self.solvers if self.solvers is not None else (default,)


@dataclass(frozen=True)
class RunTask:
    """One run: a pure function of its scenario data (controller, solver, seed, steps set).

    ``name`` is its folder relative to the study output, ``solver`` the label of the
    results table (``-`` for controllers without a solver), ``fingerprint`` a hash of
    ``scenario_data`` that ``--resume`` compares with the stored run.
    """

    name: str
    scenario: str
    controller: str
    solver: str
    seed: int
    steps: int
    scenario_data: dict
    fingerprint: str
    dump_dir: str | None = None
    plots: bool = True


def _base_data(spec: StudySpec, source: str, folder: Path) -> tuple[dict, str]:
    """The base scenario as a plain mapping, and the label to name it in errors."""
    if isinstance(spec.base, dict):
        return dict(spec.base), f"{source}: base"
    if spec.base == BUILTIN_BASE:
        path = DEFAULT_SCENARIO_PATH
    else:
        path = Path(spec.base)
        path = path if path.is_absolute() else folder / path
        if not path.is_file():
            raise InputError(f"{source}: base: no scenario file {spec.base!r} (relative to {folder})")
    data = read_yaml(path)
    parse_scenario(data, str(path))  # report errors against the scenario file itself
    return dict(data), str(path)


def parse_study(data: object, source: str = "study", folder: Path | None = None) -> Study:
    """A validated Study from parsed YAML; InputError (one line naming the key) if invalid."""
    if data is None:
        raise InputError(f"{source}: the file is empty")
    if not isinstance(data, dict):
        raise InputError(f"{source}: the top level must be a mapping of keys, not {type(data).__name__}")
    try:
        spec = StudySpec.model_validate(data)
    except ValidationError as exc:
        problems = validation_problems(exc, StudySpec.model_json_schema(by_alias=True))
        raise InputError(format_problems(problems, source), problems) from None
    base, base_label = _base_data(spec, source, folder or Path("."))
    base_scn = parse_scenario(base, base_label)
    variants = spec.scenarios or [Variant(name=_safe(base_scn.name))]
    check_study_size(_planned_upper(spec, variants), source)
    scenarios = []
    for k, var in enumerate(variants):
        merged = deep_merge(base, var.overrides)
        merged["name"] = var.name
        label = f"{source}: scenarios.{k}.overrides ({var.name})"
        scn = parse_scenario(merged, label)
        check_run_size(scn, label, spec.steps)
        scenarios.append((var.name, scn, merged))
    off = spec.offline
    if off is not None and off.from_solver is not None:
        run_solvers = {s for v, (_, scn, _) in zip(variants, scenarios)
                       for s in (v.solvers or spec.solvers or [scn.solver])}
        if off.from_solver not in run_solvers:
            raise InputError(f"{source}: offline.from_solver: {off.from_solver!r} is not among the "
                             "study's solvers, so no run would dump a problem")
    return Study(
        name=spec.name, description=spec.description, source=source, scenarios=tuple(scenarios),
        seeds=tuple(spec.seeds), steps=spec.steps, controllers=tuple(spec.controllers),
        solvers=None if spec.solvers is None else tuple(spec.solvers),
        time_limit_s=spec.time_limit_s, offline=spec.offline, plots=spec.plots,
        scenario_controllers={v.name: tuple(v.controllers) for v in variants if v.controllers},
        borrow={v.name: v.borrow for v in variants if v.borrow},
        scenario_solvers={v.name: tuple(v.solvers) for v in variants if v.solvers},
    )


def _planned_upper(spec: StudySpec, variants: list[Variant]) -> int:
    """An upper bound of the runs the study plans (counted, not listed)."""
    return sum(len(v.controllers or spec.controllers) * len(v.solvers or spec.solvers or [None])
               for v in variants) * len(spec.seeds)


def _safe(name: str) -> str:
    """A scenario's own name made usable as a folder name."""
    out = "".join(c if c.isalnum() or c in "_.+-" else "-" for c in name).strip("-.") or "scenario"
    return out[:80]


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (a relative ``base`` is relative to the file)."""
    p = Path(path)
    return parse_study(read_yaml(p), str(p), p.parent)


def _fingerprint(data: dict) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def plan_runs(study: Study, n_seeds: int | None = None, steps: int | None = None) -> list[RunTask]:
    """Every (scenario, controller, solver, seed) run of the study, in a fixed order.

    ``n_seeds`` keeps the first seeds, ``steps`` shortens (or sets) every run
    (the ``--seeds`` and ``--steps`` flags).
    """
    if n_seeds is not None and n_seeds < 1:
        raise InputError(f"--seeds {n_seeds}: must be at least 1")
    if steps is not None and steps < 1:
        raise InputError(f"--steps {steps}: must be at least 1")
    seeds = study.seeds[:n_seeds] if n_seeds is not None else study.seeds
    tasks: list[RunTask] = []
    for scn_name, scn, base in study.scenarios:
        n_steps = steps if steps is not None else (study.steps if study.steps is not None else scn.steps)
        solvers = study.solvers_of(scn_name, scn.solver)
        for ctrl in study.controllers_of(scn_name):
            uses_solver = CONTROLLERS.get_class(ctrl).needs_solver
            for solver in (solvers if uses_solver else (NO_SOLVER,)):
                folder = f"{ctrl}-{solver}" if uses_solver else ctrl
                dump = None
                off = study.offline
                if off is not None and uses_solver and off.from_solver in (None, solver):
                    dump = off.dump_dir
                for j, seed in enumerate(seeds):
                    data = dict(base, controller=ctrl, seed=seed, steps=n_steps,
                                solver=solver if uses_solver else scn.solver)
                    if study.time_limit_s is not None:
                        data["supervisor"] = dict(data.get("supervisor") or {},
                                                  time_limit_s=study.time_limit_s)
                    if j == 0:  # the steps can clash with the scenario (fault windows)
                        label = f"{study.source}: {scn_name}/{folder}"
                        check_run_size(parse_scenario(data, label), label, needs_solver=uses_solver)
                    tasks.append(RunTask(
                        name=f"{scn_name}/{folder}/seed{seed:03d}", scenario=scn_name,
                        controller=ctrl, solver=solver, seed=seed, steps=n_steps,
                        scenario_data=data, fingerprint=_fingerprint(data), dump_dir=dump,
                        plots=study.plots,
                    ))
    return tasks
