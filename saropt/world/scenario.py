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

import re
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PlainValidator,
    Strict,
    ValidationError,
    field_validator,
    model_validator,
)

from saropt.errors import CrossCheckError, InputError, format_problems, validation_problems
from saropt.world.fuzzy_terms import FuzzyConfig
from saropt.world.names import CONTROLLER_TARGETS, DEFAULT_SOLVER
from saropt.world.profiles import DEFAULT_PROFILE, PROFILES, apply_profile

__all__ = ["DEFAULT_SCENARIO_PATH", "MAX_HORIZON", "NAME_PATTERN", "STUDY_KEYS", "Scenario", "default_scenario",
           "load_scenario", "parse_scenario", "read_yaml", "scenario_schema"]

DEFAULT_SCENARIO_PATH = Path(__file__).parent.parent / "data" / "default.yaml"

MAX_HORIZON = 30
"""The longest supervisor horizon (moves per path) a scenario may ask for."""

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$"
"""A scenario name: a label that is also a safe folder name (no separator, no leading dot)."""

STUDY_KEYS = frozenset({"base", "seeds", "controllers", "scenarios", "offline", "solvers"})
"""Top-level keys of a study file that a scenario never has (a study file given to solve)."""

# Numbers are strict (a boolean is not a number, a text is not a number) and, through
# the models' allow_inf_nan=False, finite: no key of a scenario takes nan or infinity.
NonNegInt = Annotated[int, Strict(), Field(ge=0)]
Cell = Annotated[tuple[NonNegInt, NonNegInt], Field(description="a cell [x, y], 0-based")]
Unit = Annotated[float, Strict(), Field(ge=0.0, le=1.0)]
Rect = Annotated[tuple[NonNegInt, NonNegInt, NonNegInt, NonNegInt],
                 Field(description="[x0, y0, x1, y1], inclusive, 0-based")]


def _option_value(v, depth: int = 0):
    """A solver option value: a boolean, an integer, a finite number, a text, a list of those,
    or a mapping of options (a backend's nested options model).  Its backend's options model
    checks it further (:func:`saropt.checks.runnable_problems`)."""
    if isinstance(v, (bool, int, str)):
        return v
    if isinstance(v, float):
        if v != v or v in (float("inf"), float("-inf")):
            raise ValueError(f"{v} is not a finite number")
        return v
    if depth < 4 and isinstance(v, list):
        return [_option_value(x, depth + 1) for x in v]
    if depth < 4 and isinstance(v, dict):
        if not all(isinstance(k, str) for k in v):
            raise ValueError("the keys of a mapping of solver options are texts")
        return {k: _option_value(x, depth + 1) for k, x in v.items()}
    raise ValueError("a solver option is a number, a boolean, a text, a list or a mapping of "
                     f"options, not {type(v).__name__}")


_SCALAR = bool | int | float | str
SolverOption = Annotated[_SCALAR | list[_SCALAR] | dict[str, Any],
                         PlainValidator(_option_value,
                                        json_schema_input_type=_SCALAR | list[_SCALAR] | dict[str, Any])]


MAX_RANDOM_OBSTACLE_SHARE = 0.5
"""Random obstacles may block at most this share of the free cells (denser is refused up front)."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Grid(_Strict):
    width: Annotated[int, Strict(), Field(ge=2, le=1000, description="Lx, cells along x (2..1000)")]
    height: Annotated[int, Strict(), Field(ge=2, le=1000, description="Ly, cells along y (2..1000)")]


class Obstacles(_Strict):
    cells: list[Cell] = Field(default_factory=list, description="single obstacle cells [x, y]")
    rectangles: list[Rect] = Field(
        default_factory=list, description="obstacle rectangles [x0, y0, x1, y1], inclusive"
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
    rectangle: Rect = Field(description="the cells [x0, y0, x1, y1] (inclusive) of the region")
    value: Unit = Field(description="initial scan certainty c(x, y, 0) in [0, 1] of its cells")

    @field_validator("rectangle")
    @classmethod
    def _ordered(cls, r):
        if r[0] > r[2] or r[1] > r[3]:
            raise ValueError(f"rectangle {list(r)} needs x0 <= x1 and y0 <= y1")
        return r


class InitialCertainty(_Strict):
    default: Unit = Field(0.0, description="initial scan certainty in [0, 1] of every cell")
    regions: list[Region] = Field(default_factory=list, description="rectangles of another initial "
                                  "certainty; later regions override earlier")


class HealthModel(_Strict):
    alpha: Annotated[float, Strict(), Field(gt=0, description="alpha of eq. 5: health lost per "
                                            "step while the health is above critical")] = 0.25
    beta: Annotated[float, Strict(), Field(gt=0, description="beta of eq. 5: below critical, the "
                                           "loss per step grows by beta per health point lost")] = 1.0 / 60.0
    gamma: Annotated[float, Strict(), Field(gt=0, description="gamma of eq. 5: health lost per step "
                                            "at the critical level (>= beta * critical)")] = 1.0
    critical: Annotated[float, Strict(), Field(gt=0, lt=100, description="h_crit of eq. 5: the "
                                               "health below which decay speeds up")] = 30.0

    @model_validator(mode="after")
    def _paper_condition(self):
        if self.gamma < self.beta * self.critical - 1e-12:
            raise ValueError("gamma must be >= beta * critical (eq. 5), or health would rise")
        return self


Health = Annotated[float, Strict(), Field(ge=0, le=100)]


class PlacedVictim(_Strict):
    position: Cell = Field(description="start cell [x, y] of the victim (a free cell)")
    health: Health = Field(description="initial health in [0, 100]")


class Victims(_Strict):
    stay_probability: Unit = Field(0.6, description="p_s of the random walk (section 2.3): probability that a victim stays "
                                   "in its cell at a step (else it moves to a random free neighbour)")
    health_model: HealthModel = Field(HealthModel(), description="the health decay of eq. 5")
    placed: list[PlacedVictim] = Field(default_factory=list, description="victims at given cells")
    random_count: NonNegInt = Field(0, description="extra victims at random free cells (seeded)")
    random_health: tuple[Health, Health] = Field(
        (20.0, 100.0), description="[low, high]: random victims' initial health is uniform in it")
    health_freezes_on_detection: bool = Field(
        True, strict=True, description="a victim's health stops changing at the step a robot first "
        "shares its cell (the paper's reading, which fits Table 6); false: eq. (5)-(6) go on after "
        "detection")

    @field_validator("random_health")
    @classmethod
    def _range(cls, r):
        if r[0] > r[1]:
            raise ValueError("random_health needs low <= high")
        return r


class Robot(_Strict):
    start: Cell = Field(description="start cell [x, y] (a free cell)")
    perception_radius: Annotated[float, Strict(), Field(ge=1.5, le=50, description="r_p in cells; "
                                                        ">= 1.5 so that a robot sees all its neighbours")]
    eta: Annotated[float, Strict(), Field(gt=0, le=1, description="uncertainty reduction rate in "
                                          "(0, 1]; eq. 3 makes eta near 0 the accurate sensor")]


class Planner(_Strict):
    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True, allow_inf_nan=False)
    lam: Annotated[float, Strict(), Field(ge=0, le=1, alias="lambda",
                                          description="lambda: discount factor of eq. 8")] = 0.6
    c1: Annotated[float, Strict(), Field(gt=0, description="c1 of eq. 10: cost of one move")] = 2.0
    c2: Annotated[float, Strict(), Field(gt=0, description="c2 of eq. 10: weight of the priority "
                                         "of a cell on the path")] = 5.0
    k_paths: Annotated[int, Strict(), Field(ge=1, le=50, description="Yen's k (method yen)")] = 3
    method: Literal["bnb", "yen"] = Field("bnb", description="path search of the local planner: "
                                          "exact branch-and-bound, or Yen's k shortest paths")


class Supervisor(_Strict):
    tau_int: NonNegInt = Field(30, description="tau_int: the supervisor is called when two robots' "
                               "perception fields share more than this many cells")
    w1: Annotated[float, Strict(), Field(ge=0, description="w1 of eq. 11: weight of the grade "
                                         "(priority) term")] = 1.0
    w2: Annotated[float, Strict(), Field(ge=0, description="w2 of eq. 11: weight of the certainty "
                                         "the paths add")] = 0.05
    horizon: Annotated[int, Strict(), Field(ge=1, le=MAX_HORIZON)] | Literal["local"] | None = Field(
        None, description="H: moves per path; default: the largest perception radius; 'local': "
        "the paper's N^p, the longest local path of the call (at most 30 moves; cooperative only)")
    call_on: Literal["conflict", "always"] = Field(
        "conflict", description="when the cooperative controller calls the supervisor: at search "
        "conflicts (the paper), or at every step regardless")
    call_every: Annotated[int, Strict(), Field(ge=1, le=100000)] = Field(
        1, description="the cooperative controller calls the supervisor at most once every this "
        "many steps: a step that would call (call_on) calls only if the last call was k or more "
        "steps before; 1: whenever call_on says")
    budget: Literal["small", "default", "large"] = Field(
        "default", description="the solver's work-budget preset (iterations, nodes, pairs, ...; "
        "deterministic, so runs repeat exactly on any machine)")
    time_limit_s: Annotated[float, Strict(), Field(gt=0, le=3600)] | None = Field(
        None, description="opt-in wall-clock limit per solver call, passed to the solver as its "
        "time_limit_s option; results then depend on the machine and its load")
    chance_epsilon: Annotated[float, Strict(), Field(gt=0, lt=1)] | None = Field(
        None, description="with a value, victim exclusivity holds with probability 1 - epsilon "
        "(chance constraint); null: hard exclusivity")
    normalise: Annotated[bool, Strict()] = Field(True, description="scale the two terms of eq. 11 "
                                                 "to order one (Remark 2); false: eq. 11 verbatim")
    solver_options: dict[str, SolverOption] = Field(
        default_factory=dict, description="the solver backend's own options (see `saropt solvers`); "
        "they override the budget preset; unknown options are errors")


class Faults(_Strict):
    supervisor_down: list[tuple[NonNegInt, NonNegInt]] = Field(
        default_factory=list, description="inclusive step windows [k0, k1] without supervisor")
    solver_error_rate: Unit = Field(0.0, description="probability that a supervisor call fails "
                                    "(injected), leaving the local paths in force")

    @field_validator("supervisor_down")
    @classmethod
    def _ordered(cls, wins):
        for w in wins:
            if w[0] > w[1]:
                raise ValueError(f"window {list(w)} needs k0 <= k1")
        return wins


class Scenario(_Strict):
    """A saropt scenario: the world, the robots, and the controller to run.

    ``profile`` names a set of defaults (:mod:`saropt.world.profiles`) that the keys
    written in the file override.
    """

    name: Annotated[str, Strict(), Field(max_length=80, description="label of the run: letters, "
                                         "digits and _ . + - (it names the output folder)")] = "scenario"
    profile: Literal[tuple(PROFILES)] = Field(  # type: ignore[valid-type]
        DEFAULT_PROFILE, description="defaults under the file's keys: paper | saropt (docs/profiles.md)")
    seed: NonNegInt = Field(0, description="seeds every random draw (layout, victims' walk, "
                            "controller)")
    steps: Annotated[int, Strict(), Field(ge=0, le=100000, description="simulation steps")] = 300
    grid: Grid = Field(description="the grid size")
    obstacles: Obstacles = Field(Obstacles(), description="obstacle cells: listed, rectangles, random")
    initial_certainty: InitialCertainty = Field(InitialCertainty(), description="the scan "
                                                "certainty map at step 0")
    victims: Victims = Field(Victims(), description="victims: placed and random, walk, health")
    robots: Annotated[list[Robot], Field(min_length=1, max_length=50,
                                         description="the robots (1..50): start cell and sensor")]
    controller: Annotated[str, Strict()] = Field(
        "cooperative", description=f"the controller: {' | '.join(CONTROLLER_TARGETS)}, or another "
        "registered or entry-point name; 'package.module:Class' only with "
        "--allow-plugin-imports or SAROPT_ALLOW_CODE_FROM_DATA=1 (this runs code)")
    solver: Annotated[str, Strict()] = Field(
        DEFAULT_SOLVER, description="the supervisor's solver backend: a name listed by `saropt solvers`, "
        "another registered or entry-point name; 'package.module:Class' only with --allow-plugin-imports "
        "or SAROPT_ALLOW_CODE_FROM_DATA=1 (this runs code); used by the controllers that call a supervisor")
    planner: Planner = Field(Planner(), description="the local planner (eq. 8-10)")
    supervisor: Supervisor = Field(Supervisor(), description="the supervisory MPC (eq. 11-12)")
    fuzzy: FuzzyConfig = Field(FuzzyConfig(), description="membership functions of the local fuzzy "
                               "controller (trapezoids of every term)")
    faults: Faults = Field(Faults(), description="injected faults of the supervisor")

    @model_validator(mode="before")
    @classmethod
    def _apply_profile(cls, data):
        return apply_profile(data) if isinstance(data, dict) else data

    @field_validator("name")
    @classmethod
    def _safe_name(cls, v):
        if not re.fullmatch(NAME_PATTERN.strip("^$"), v):
            raise ValueError(f"{v!r} is not a label: use letters, digits and _ . + - , starting "
                             "with a letter or digit (the name becomes the output folder)")
        return v

    @property
    def horizon(self) -> int:
        """H of the supervisor: configured, or the largest perception radius; with
        ``horizon: local`` the most a call can use (:data:`MAX_HORIZON`)."""
        if self.supervisor.horizon == "local":
            return MAX_HORIZON
        if self.supervisor.horizon is not None:
            return self.supervisor.horizon
        return int(max(r.perception_radius for r in self.robots))

    @model_validator(mode="after")
    def _cross_checks(self):
        """Checks that need the whole file; every problem found is reported (CrossCheckError)."""
        lx, ly = self.grid.width, self.grid.height
        problems: list[tuple[str, str]] = []

        def inside(c) -> bool:
            return c[0] < lx and c[1] < ly

        for k, c in enumerate(self.obstacles.cells):
            if not inside(c):
                problems.append((f"obstacles.cells.{k}", f"cell {list(c)} is outside the {lx} x {ly} grid"))
        for k, r in enumerate(self.obstacles.rectangles):
            if not (inside(r[:2]) and inside(r[2:])):
                problems.append((f"obstacles.rectangles.{k}", f"rectangle {list(r)} is outside the grid"))
        for k, reg in enumerate(self.initial_certainty.regions):
            if not (inside(reg.rectangle[:2]) and inside(reg.rectangle[2:])):
                problems.append((f"initial_certainty.regions.{k}.rectangle",
                                 f"rectangle {list(reg.rectangle)} is outside the grid"))
        blocked = fixed_obstacle_cells(self)
        robots: set[tuple[int, int]] = set()
        for k, rob in enumerate(self.robots):
            if not inside(rob.start):
                problems.append((f"robots.{k}.start", f"cell {list(rob.start)} is outside the {lx} x {ly} grid"))
            elif tuple(rob.start) in blocked:
                problems.append((f"robots.{k}.start", f"cell {list(rob.start)} is an obstacle"))
            else:
                robots.add(tuple(rob.start))
        seen: set[tuple[int, int]] = set()
        for k, vic in enumerate(self.victims.placed):
            c = tuple(vic.position)
            if not inside(c):
                problems.append((f"victims.placed.{k}.position", f"cell {list(c)} is outside the {lx} x {ly} grid"))
            elif c in blocked:
                problems.append((f"victims.placed.{k}.position", f"cell {list(c)} is an obstacle"))
            elif c in seen:
                problems.append((f"victims.placed.{k}.position", f"cell {list(c)} already holds a victim"))
            else:
                seen.add(c)
        free = lx * ly - len(blocked)
        avail = free - len(robots | seen)  # free cells the random placement may use
        n_obst, n_vic = self.obstacles.random_count, self.victims.random_count
        if n_vic > avail:
            problems.append(("victims.random_count",
                             f"{n_vic} random victims do not fit: only {avail} free cells besides "
                             "the robots and the placed victims"))
        elif n_obst + n_vic > avail:
            problems.append(("obstacles.random_count",
                             f"{n_obst} random obstacles do not fit: only {avail} free cells besides "
                             f"the robots and the placed victims, and {n_vic} random victims need "
                             "cells too"))
        elif n_obst > MAX_RANDOM_OBSTACLE_SHARE * free:
            problems.append(("obstacles.random_count",
                             f"{n_obst} random obstacles would block more than "
                             f"{MAX_RANDOM_OBSTACLE_SHARE:.0%} of the {free} free cells; random "
                             "placement keeps every free cell reachable and cannot promise that "
                             "so densely (draw walls with obstacles.rectangles instead)"))
        for k, w in enumerate(self.faults.supervisor_down):
            if w[0] > self.steps:
                problems.append((f"faults.supervisor_down.{k}", f"window {list(w)} starts after the last step"))
        if problems:
            raise CrossCheckError(problems)
        return self


def fixed_obstacle_cells(scn: Scenario) -> set[tuple[int, int]]:
    """The obstacle cells the file names explicitly (cells and rectangles)."""
    out = {tuple(c) for c in scn.obstacles.cells}
    for x0, y0, x1, y1 in scn.obstacles.rectangles:
        out.update((x, y) for x in range(x0, x1 + 1) for y in range(y0, y1 + 1))
    return out


@lru_cache(maxsize=1)
def scenario_schema() -> dict:
    """The scenario JSON Schema (by alias), as ``saropt schema`` prints it."""
    return Scenario.model_json_schema(by_alias=True)


def scenario_problems(data: object) -> list[tuple[str, str]]:
    """Every problem of parsed YAML as a scenario, ``(key, reason)``; empty if it is valid."""
    if data is None:
        return [("", "the file is empty")]
    if not isinstance(data, dict):
        return [("", f"the top level must be a mapping of keys, not {type(data).__name__}")]
    study = sorted(STUDY_KEYS & {str(k) for k in data})
    if study and "grid" not in data:
        return [("", f"this is a study file (it has {', '.join(study)}), not a scenario; run it "
                     "with `saropt study FILE`")]
    try:
        Scenario.model_validate(data)
    except ValidationError as exc:
        return validation_problems(exc, scenario_schema())
    return []


def parse_scenario(data: object, source: str = "scenario") -> Scenario:
    """A validated Scenario from parsed YAML; InputError (one line) if it is invalid.

    The error's ``problems`` list every problem (``saropt validate`` prints them all).
    """
    problems = scenario_problems(data)
    if problems:
        raise InputError(format_problems(problems, source), problems)
    return Scenario.model_validate(data)


def read_yaml(path: str | Path) -> object:
    """Parsed YAML 1.2 of ``path``; InputError (one line) for a missing, unreadable, oversized,
    non-regular or broken file, or duplicate keys (see :mod:`saropt.world.inputs`)."""
    from saropt.world.inputs import read_input_yaml

    return read_input_yaml(path)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    return parse_scenario(read_yaml(path), str(path))


def default_scenario() -> Scenario:
    """The built-in default: the paper's general case (40 x 25 grid, 25 victims, Table 1 and 3)."""
    return load_scenario(DEFAULT_SCENARIO_PATH)
