"""Bounds on the work and memory a request may need, checked from its input alone before work starts.

Every estimate here is a closed formula of the scenario (or study, or stored run)
as written, costs microseconds, and is compared with a documented limit that an
environment variable overrides (a positive integer; see :data:`LIMITS`).  The
estimates are upper-bound style counts, not predictions of time:

- a **run**: memory ``8 * ((T + 1) * (2 N + 3 V + 8) + (N + 8) * Lx * Ly)`` bytes (the
  per-step record of robots and victims, and the maps each robot and the world
  keep) and work ``(T + 1) * N * Lx * Ly`` cell updates (each robot's priority map
  every step), for T steps, N robots, V victims on an Lx x Ly grid;
- a **supervisor call** (controllers that call one): ``sum_i (H + 1) * R * S_i``
  entries, with H the horizon, R = min((2H + 1)^2, Lx Ly) the cells a path of
  robot i can reach and S_i = min(pi r_i^2, Lx Ly) the cells one scan of its sensor
  touches: the size of a time-expanded program of the call (positions by time by
  scanned cells), which bounds what every backend builds or searches per robot;
  each robot's part ``(H + 1) * R * S_i`` is bounded too (the paths it enumerates and
  their sensing footprints grow with it);
- a **render**: ``(T + 1) * Lx * Ly`` cell-frames, and the sensors' radii;
- a **study plan**: the number of runs, counted before any run is planned.

The legitimate scenarios (those under ``studies/`` and ``benchmarks/scenarios/``, and
20 robots on 150 x 150 with radius up to 8 and horizon up to 10) lie at least ten
times below every default.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from saropt.errors import InputError

__all__ = ["LIMITS", "Limit", "check_render_size", "check_run_size", "check_study_size",
           "check_supervisor_size", "limit_value", "run_estimates", "supervisor_parts"]


@dataclass(frozen=True)
class Limit:
    """A bound: its environment variable, default and unit."""

    variable: str
    default: int
    unit: str


LIMITS = {
    "run_bytes": Limit("SAROPT_MAX_RUN_BYTES", 4 * 1024 ** 3, "bytes of memory for one run"),
    "run_work": Limit("SAROPT_MAX_RUN_WORK", 20_000_000_000, "cell updates of one run"),
    "supervisor_size": Limit("SAROPT_MAX_SUPERVISOR_SIZE", 300_000_000,
                             "entries of one supervisor call"),
    "robot_size": Limit("SAROPT_MAX_ROBOT_SIZE", 10_000_000,
                        "entries of one robot's part of a supervisor call"),
    "render_work": Limit("SAROPT_MAX_RENDER_WORK", 2_000_000_000, "cell-frames of one render"),
    "study_runs": Limit("SAROPT_MAX_STUDY_RUNS", 200_000, "runs of one study"),
}
"""Every bound, by name.  Raising one (``export SAROPT_MAX_SUPERVISOR_SIZE=...``) lets a
larger request through; it may then need that much memory and time."""

MAX_SENSOR_RADIUS = 50.0
"""The largest perception radius of a scenario (its schema's limit), also for stored runs."""


def limit_value(name: str) -> int:
    """The bound ``name`` of :data:`LIMITS`: its environment variable if set, else the default."""
    lim = LIMITS[name]
    text = os.environ.get(lim.variable)
    if text is None:
        return lim.default
    t = text.strip().replace("_", "")
    if not t.isdigit() or len(t) > 30 or int(t) < 1:
        raise InputError(f"{lim.variable}={text[:40]!r}: give a positive whole number of "
                         f"{lim.unit}")
    return int(t)


def _refuse(what: str, value: float, name: str, source: str) -> None:
    lim = limit_value(name)
    if value > lim:
        var = LIMITS[name].variable
        raise InputError(f"{source}: {what} needs about {value:.3g} {LIMITS[name].unit}, more than "
                         f"the limit {lim:.3g} ({var}; raise it to run this anyway)")


def _needs_solver(controller: str) -> bool:
    """Whether the named controller calls the supervisor (True if the name does not resolve
    here: the estimate then stays on the safe side; resolving problems are reported elsewhere)."""
    from saropt.registry import CONTROLLERS, RegistryError

    try:
        return bool(CONTROLLERS.get_class(controller).needs_solver)
    except RegistryError:
        return True


def run_estimates(scn, steps: int | None = None, needs_solver: bool | None = None) -> dict[str, float]:
    """The estimates of one run of the Scenario ``scn`` (``steps`` replaces its steps):
    ``run_bytes``, ``run_work`` and (0 for a controller without one) ``supervisor_size`` and
    ``robot_size`` (its largest robot's part)."""
    t = (scn.steps if steps is None else steps) + 1
    n = len(scn.robots)
    v = len(scn.victims.placed) + scn.victims.random_count
    cells = scn.grid.width * scn.grid.height
    out = {"run_bytes": 8.0 * (t * (2 * n + 3 * v + 8) + (n + 8) * cells),
           "run_work": float(t) * n * cells, "supervisor_size": 0.0, "robot_size": 0.0}
    if needs_solver is None:
        needs_solver = not isinstance(scn.controller, str) or _needs_solver(scn.controller)
    if not needs_solver:
        return out
    h = scn.horizon
    parts = supervisor_parts(h, cells, [r.perception_radius for r in scn.robots])
    out["supervisor_size"], out["robot_size"] = float(sum(parts)), float(max(parts))
    return out


def supervisor_parts(horizon: int, cells: int, radii) -> list[float]:
    """Each robot's part ``(H + 1) * R * S_i`` of a supervisor call's size (see the module)."""
    reach = min((2 * horizon + 1) ** 2, cells)
    return [float((horizon + 1) * reach * min(math.pi * float(r) ** 2, cells)) for r in radii]


def check_supervisor_size(horizon: int, cells: int, radii, source: str) -> None:
    """InputError if a supervisor call of this horizon, grid size and sensors exceeds a bound."""
    parts = supervisor_parts(horizon, cells, radii)
    what = f"one supervisor call (horizon {horizon}, radius up to {max(radii):g})"
    _refuse(what, sum(parts), "supervisor_size", source)
    _refuse(what, max(parts), "robot_size", source)


def check_run_size(scn, source: str = "scenario", steps: int | None = None,
                   needs_solver: bool | None = None) -> None:
    """InputError (one line naming the limit's variable) if one run of ``scn`` exceeds a bound
    (``needs_solver``: whether its controller calls the supervisor; None: ask the registry)."""
    est = run_estimates(scn, steps, needs_solver)
    _refuse("the run", est["run_bytes"], "run_bytes", source)
    _refuse("the run", est["run_work"], "run_work", source)
    if est["supervisor_size"]:
        check_supervisor_size(scn.horizon, scn.grid.width * scn.grid.height,
                              [r.perception_radius for r in scn.robots], source)


def check_render_size(steps: int, shape: tuple[int, int], radii, source: str = "render") -> None:
    """InputError if rendering ``steps + 1`` frames of a ``shape`` grid exceeds the bound, or a
    sensor radius is not a number in (0, MAX_SENSOR_RADIUS]."""
    for i, r in enumerate(radii):
        if not (isinstance(r, (int, float)) and math.isfinite(r) and 0 < r <= MAX_SENSOR_RADIUS):
            raise InputError(f"{source}: robots[{i}].perception_radius {r!r} is not in "
                             f"(0, {MAX_SENSOR_RADIUS:g}]")
    _refuse("the animation", float(steps + 1) * shape[0] * shape[1], "render_work", source)


def check_study_size(n_runs: int, source: str = "study") -> None:
    """InputError if a study plans more runs than the bound (counted before planning them)."""
    _refuse("the study", float(n_runs), "study_runs", source)
