"""The checks a scenario must pass before it runs, beyond its schema (shared by validate and solve).

:func:`check_runnable` is the one place that asks the registries: the controller
can be loaded, the solver (for a controller that calls one) is installed and
accepts ``supervisor.solver_options``, and the random layout can be drawn.  So
``saropt validate`` refuses exactly what ``saropt solve`` would refuse before it
simulates anything.
"""

from __future__ import annotations

from saropt.errors import InputError, Problem, format_problems

__all__ = ["check_runnable", "runnable_problems", "size_problems", "uses_solver"]


def uses_solver(controller) -> bool:
    """Whether the controller ``controller`` (a name, class or instance) calls the supervisor's solver."""
    from saropt.registry import CONTROLLERS

    return bool(CONTROLLERS.get_class(controller).needs_solver)


def runnable_problems(scn, controller=None, solver=None) -> list[Problem]:
    """Every problem that would stop ``scn`` (a valid Scenario) from running, as ``(key, reason)``.

    ``controller`` and ``solver`` (names, classes or instances) replace the scenario's.
    """
    from saropt.registry import SOLVERS, RegistryError, make_solver, scenario_solver_options
    from saropt.simulation import seed_streams
    from saropt.solvers.base import Solver
    from saropt.world.layout import build_layout
    from saropt.world.merge import deep_merge

    controller = scn.controller if controller is None else controller
    solver = scn.solver if solver is None else solver
    problems: list[Problem] = []
    try:
        needs = uses_solver(controller)
    except RegistryError as exc:
        problems.append(("controller", str(exc)))
        needs = False
    if needs:
        try:
            make_solver(solver, scenario_solver_options(scn), budget=scn.supervisor.budget)
        except InputError as exc:
            problems += _solver_problems(exc)
    elif not isinstance(solver, Solver):
        try:
            cls = SOLVERS.get_class(solver)
            cls.make_options(deep_merge(cls.budgets.get(scn.supervisor.budget, {}),
                                        scenario_solver_options(scn)))
        except InputError as exc:
            problems += _solver_problems(exc)
    try:
        build_layout(scn, seed_streams(scn.seed)["layout"])
    except InputError as exc:
        key, _, reason = str(exc).partition(": ")
        problems.append((key, reason) if reason else ("", str(exc)))
    problems += size_problems(scn, controller)
    return problems


def _solver_problems(exc: InputError) -> list[Problem]:
    """The ``(key, reason)`` pairs of a solver's refusal: its own list, or its one line."""
    if exc.problems:
        return list(exc.problems)
    msg = str(exc)
    key = next((k for k in ("supervisor.solver_options", "supervisor.budget") if msg.startswith(k)),
               "solver")
    if key != "solver":  # the message names the key, maybe one option of it
        key = msg.partition(": ")[0]
    return [(key, " ".join(msg.removeprefix(f"{key}: ").split()))]


def size_problems(scn, controller=None) -> list[Problem]:
    """The bounds of :mod:`saropt.limits` that one run of ``scn`` would exceed, as ``(key, reason)``
    (the key ``supervisor`` for a supervisor call, else ``steps``).  ``controller`` replaces
    the scenario's (a controller without a supervisor has no supervisor call to bound)."""
    from saropt.limits import check_run_size

    try:
        needs = uses_solver(scn.controller if controller is None else controller)
    except InputError:
        needs = True  # a name that does not resolve is reported by runnable_problems
    try:
        check_run_size(scn, "", needs_solver=needs)
    except InputError as exc:
        reason = str(exc).removeprefix(": ")
        return [("supervisor" if "supervisor call" in reason else "steps", reason)]
    return []


def check_runnable(scn, source: str = "scenario", controller=None, solver=None) -> None:
    """InputError (one line; every problem in ``problems``) if ``scn`` cannot run."""
    problems = runnable_problems(scn, controller, solver)
    if problems:
        raise InputError(format_problems(problems, source), problems)
