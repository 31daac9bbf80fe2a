"""The scenario file: a strict pydantic schema of its YAML keys.

Unknown keys and out-of-range values are errors that name the key.  Cells are
0-based ``[x, y]`` with ``0 <= x < width`` and ``0 <= y < height``.  Defaults
reproduce the paper's Table 1.  Cross-checks that need the whole file (robots and
victims on free cells inside the grid, one victim per cell, enough free cells for
the random victims and obstacles) run after the fields are parsed; the random
placement itself (which also keeps every free cell reachable) happens in
:mod:`saropt.world.layout` and reports the same kind of error when it cannot succeed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from saropt.errors import InputError, format_validation_error
from saropt.world.fuzzy_terms import FuzzyConfig

__all__ = ["DEFAULT_SCENARIO_PATH", "Scenario", "default_scenario", "load_scenario", "parse_scenario"]

DEFAULT_SCENARIO_PATH = Path(__file__).parent.parent / "data" / "default.yaml"

NonNegInt = Annotated[int, Field(ge=0)]
Cell = tuple[NonNegInt, NonNegInt]
Unit = Annotated[float, Field(ge=0.0, le=1.0)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Grid(_Strict):
    width: Annotated[int, Field(ge=2, le=1000, description="Lx, cells along x")]
    height: Annotated[int, Field(ge=2, le=1000, description="Ly, cells along y")]


class Obstacles(_Strict):
    cells: list[Cell] = Field(default_factory=list, description="single obstacle cells [x, y]")
    rectangles: list[tuple[NonNegInt, NonNegInt, NonNegInt, NonNegInt]] = Field(
        default_factory=list, description="[x0, y0, x1, y1], inclusive"
    )
    random_count: NonNegInt = Field(0, description="extra obstacles at random cells (seeded), "
                                    "placed so that every free cell stays reachable")

    @field_validator("rectangles")
    @classmethod
    def _ordered(cls, rects):
        for r in rects:
            if r[0] > r[2] or r[1] > r[3]:
                raise ValueError(f"rectangle {list(r)} needs x0 <= x1 and y0 <= y1")
        return rects


class Region(_Strict):
    rectangle: tuple[NonNegInt, NonNegInt, NonNegInt, NonNegInt]
    value: Unit

    @field_validator("rectangle")
    @classmethod
    def _ordered(cls, r):
        if r[0] > r[2] or r[1] > r[3]:
            raise ValueError(f"rectangle {list(r)} needs x0 <= x1 and y0 <= y1")
        return r


class InitialCertainty(_Strict):
    default: Unit = 0.0
    regions: list[Region] = Field(default_factory=list, description="later regions override earlier")


class HealthModel(_Strict):
    alpha: Annotated[float, Field(gt=0, description="health lost per step while stable")] = 0.25
    beta: Annotated[float, Field(gt=0)] = 1.0 / 60.0
    gamma: Annotated[float, Field(gt=0)] = 1.0
    critical: Annotated[float, Field(gt=0, lt=100, description="h_crit")] = 30.0

    @model_validator(mode="after")
    def _paper_condition(self):
        if self.gamma < self.beta * self.critical - 1e-12:
            raise ValueError("gamma must be >= beta * critical (eq. 8), or health would rise")
        return self


class PlacedVictim(_Strict):
    position: Cell
    health: Annotated[float, Field(ge=0, le=100)]


class Victims(_Strict):
    stay_probability: Unit = 0.6
    health_model: HealthModel = HealthModel()
    placed: list[PlacedVictim] = Field(default_factory=list)
    random_count: NonNegInt = 0
    random_health: tuple[Annotated[float, Field(ge=0, le=100)], Annotated[float, Field(ge=0, le=100)]] = (20.0, 100.0)

    @field_validator("random_health")
    @classmethod
    def _range(cls, r):
        if r[0] > r[1]:
            raise ValueError("random_health needs low <= high")
        return r


class Robot(_Strict):
    start: Cell
    perception_radius: Annotated[float, Field(ge=1.5, le=50, description="r_p in cells; >= 1.5 so "
                                              "that a robot sees all its neighbours")]
    eta: Annotated[float, Field(gt=0, le=1, description="uncertainty reduction rate in (0, 1]; "
                                "eq. 3 makes eta near 0 the accurate sensor")]


class Planner(_Strict):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)
    lam: Annotated[float, Field(ge=0, le=1, alias="lambda", description="discount factor of eq. 5")] = 0.6
    c1: Annotated[float, Field(gt=0)] = 2.0
    c2: Annotated[float, Field(gt=0)] = 5.0
    k_paths: Annotated[int, Field(ge=1, le=50, description="Yen's k (method yen)")] = 3
    method: Literal["bnb", "yen"] = "bnb"


class Supervisor(_Strict):
    tau_int: NonNegInt = 30
    w1: Annotated[float, Field(ge=0)] = 1.0
    w2: Annotated[float, Field(ge=0)] = 0.05
    horizon: Annotated[int, Field(ge=1, le=30)] | None = Field(
        None, description="moves per path; default: the largest perception radius")
    budget: Literal["small", "default", "large"] = Field(
        "default", description="the solver's work-budget preset (iterations, nodes, ...; "
        "deterministic, so runs repeat exactly)")
    time_limit_s: Annotated[float, Field(gt=0, le=3600)] | None = Field(
        None, description="opt-in wall-clock limit per solver call, passed to the solver as its "
        "time_limit_s option; results then depend on the machine")
    chance_epsilon: Annotated[float, Field(gt=0, lt=1)] | None = None
    normalise: bool = True
    solver_options: dict[str, float | int | bool | str] = Field(
        default_factory=dict,
        description="the solver's own options; they override the budget preset")


class Faults(_Strict):
    supervisor_down: list[tuple[NonNegInt, NonNegInt]] = Field(
        default_factory=list, description="inclusive step windows [k0, k1] without supervisor")
    solver_error_rate: Unit = 0.0

    @field_validator("supervisor_down")
    @classmethod
    def _ordered(cls, wins):
        for w in wins:
            if w[0] > w[1]:
                raise ValueError(f"window {list(w)} needs k0 <= k1")
        return wins


class Scenario(_Strict):
    """A saropt scenario: the world, the robots, and the controller to run."""

    name: str = "scenario"
    seed: NonNegInt = 0
    steps: Annotated[int, Field(ge=0, le=100000)] = 300
    grid: Grid
    obstacles: Obstacles = Obstacles()
    initial_certainty: InitialCertainty = InitialCertainty()
    victims: Victims = Victims()
    robots: Annotated[list[Robot], Field(min_length=1, max_length=50)]
    controller: str = "cooperative"   # a registry name or "module:Class", resolved when a run is built
    solver: str = "search"             # likewise
    planner: Planner = Planner()
    supervisor: Supervisor = Supervisor()
    fuzzy: FuzzyConfig = FuzzyConfig()
    faults: Faults = Faults()

    @property
    def horizon(self) -> int:
        """H of the supervisor: configured, or the largest perception radius."""
        if self.supervisor.horizon is not None:
            return self.supervisor.horizon
        return int(max(r.perception_radius for r in self.robots))

    @model_validator(mode="after")
    def _cross_checks(self):
        lx, ly = self.grid.width, self.grid.height

        def inside(c) -> bool:
            return c[0] < lx and c[1] < ly

        for k, c in enumerate(self.obstacles.cells):
            if not inside(c):
                raise _located(f"obstacles.cells.{k}", f"cell {list(c)} is outside the {lx} x {ly} grid")
        for k, r in enumerate(self.obstacles.rectangles):
            if not (inside(r[:2]) and inside(r[2:])):
                raise _located(f"obstacles.rectangles.{k}", f"rectangle {list(r)} is outside the grid")
        for k, reg in enumerate(self.initial_certainty.regions):
            if not (inside(reg.rectangle[:2]) and inside(reg.rectangle[2:])):
                raise _located(f"initial_certainty.regions.{k}.rectangle",
                               f"rectangle {list(reg.rectangle)} is outside the grid")
        blocked = fixed_obstacle_cells(self)
        for k, rob in enumerate(self.robots):
            if not inside(rob.start):
                raise _located(f"robots.{k}.start", f"cell {list(rob.start)} is outside the {lx} x {ly} grid")
            if tuple(rob.start) in blocked:
                raise _located(f"robots.{k}.start", f"cell {list(rob.start)} is an obstacle")
        seen: set[tuple[int, int]] = set()
        for k, vic in enumerate(self.victims.placed):
            c = tuple(vic.position)
            if not inside(c):
                raise _located(f"victims.placed.{k}.position", f"cell {list(c)} is outside the {lx} x {ly} grid")
            if c in blocked:
                raise _located(f"victims.placed.{k}.position", f"cell {list(c)} is an obstacle")
            if c in seen:
                raise _located(f"victims.placed.{k}.position", f"cell {list(c)} already holds a victim")
            seen.add(c)
        free = lx * ly - len(blocked)
        robots = {tuple(r.start) for r in self.robots}
        if self.obstacles.random_count > free - len(robots | seen) - self.victims.random_count:
            raise _located("obstacles.random_count",
                           f"{self.obstacles.random_count} random obstacles do not fit: only "
                           f"{free - len(robots | seen)} free cells and {self.victims.random_count} random victims")
        if self.victims.random_count > free - self.obstacles.random_count - len(seen):
            raise _located("victims.random_count",
                           f"{self.victims.random_count} random victims do not fit in the free cells")
        for k, w in enumerate(self.faults.supervisor_down):
            if w[0] > self.steps:
                raise _located(f"faults.supervisor_down.{k}", f"window {list(w)} starts after the last step")
        return self


class _Located(ValueError):
    def __init__(self, loc: str, msg: str):
        super().__init__(f"{loc}: {msg}")


def _located(loc: str, msg: str) -> ValueError:
    return _Located(loc, msg)


def fixed_obstacle_cells(scn: Scenario) -> set[tuple[int, int]]:
    """The obstacle cells the file names explicitly (cells and rectangles)."""
    out = {tuple(c) for c in scn.obstacles.cells}
    for x0, y0, x1, y1 in scn.obstacles.rectangles:
        out.update((x, y) for x in range(x0, x1 + 1) for y in range(y0, y1 + 1))
    return out


def parse_scenario(data: object, source: str = "scenario") -> Scenario:
    """A validated Scenario from parsed YAML; InputError (one line) if it is invalid."""
    if data is None:
        raise InputError(f"{source}: the file is empty")
    if not isinstance(data, dict):
        raise InputError(f"{source}: the top level must be a mapping of keys, not {type(data).__name__}")
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise InputError(format_validation_error(exc, source)) from None


def read_yaml(path: str | Path) -> object:
    """Parsed YAML of ``path``; InputError (one line) for a missing, unreadable or broken file."""
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: no such file")
    if p.is_dir():
        raise InputError(f"{p}: is a directory, not a file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: cannot read the file ({exc.__class__.__name__})") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or "malformed YAML"
        raise InputError(f"{p}: broken YAML{where}: {problem}") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    return parse_scenario(read_yaml(path), str(path))


def default_scenario() -> Scenario:
    """The built-in default: the paper's general case (40 x 25 grid, 25 victims, Table 1 and 3)."""
    return load_scenario(DEFAULT_SCENARIO_PATH)
