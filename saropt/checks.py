"""The checks a scenario must pass before it runs, beyond its schema (shared by validate and solve).

:func:`check_runnable` is the one place that asks the registries: the controller
can be loaded, the solver (for a controller that calls one) is installed and
accepts ``supervisor.solver_options``, and the random layout can be drawn.  So
``saropt validate`` refuses exactly what ``saropt solve`` would refuse before it
simulates anything.
"""

from __future__ import annotations

from saropt.errors import InputError, Problem, format_problems

__all__ = ["check_runnable", "runnable_problems", "uses_solver"]


def uses_solver(controller: str) -> bool:
    """Whether the controller ``controller`` calls the supervisor's solver."""
    from saropt.controllers.registry import get_controller_class

    return bool(get_controller_class(controller).needs_solver)


def runnable_problems(scn) -> list[Problem]:
    """Every problem that would stop ``scn`` (a valid Scenario) from running, as ``(key, reason)``."""
    from saropt.layout import build_layout
    from saropt.simulation import seed_streams
    from saropt.solvers.base import SolverUnavailable
    from saropt.solvers.registry import make_solver

    problems: list[Problem] = []
    try:
        needs = uses_solver(scn.controller)
    except ImportError as exc:
        problems.append(("controller", f"{scn.controller!r} cannot be loaded ({exc})"))
        needs = False
    if needs:
        try:
            make_solver(scn.solver, **scn.supervisor.solver_options)
        except SolverUnavailable as exc:
            problems.append(("solver", str(exc)))
        except ImportError as exc:
            problems.append(("solver", f"{scn.solver!r} cannot be loaded ({exc})"))
        except (TypeError, ValueError) as exc:
            problems.append(("supervisor.solver_options", " ".join(str(exc).split())))
    try:
        build_layout(scn, seed_streams(scn.seed)["layout"])
    except InputError as exc:
        key, _, reason = str(exc).partition(": ")
        problems.append((key, reason) if reason else ("", str(exc)))
    return problems


def check_runnable(scn, source: str = "scenario") -> None:
    """InputError (one line; every problem in ``problems``) if ``scn`` cannot run."""
    problems = runnable_problems(scn)
    if problems:
        raise InputError(format_problems(problems, source), problems)
