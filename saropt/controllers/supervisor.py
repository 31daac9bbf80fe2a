"""Calling a supervisory solver safely: time budget, fault injection, failures counted."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from saropt.controllers.base import Controller, SupervisorCall
from saropt.errors import InputError
from saropt.formulations.evaluator import evaluate
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import repair
from saropt.scenario import Scenario
from saropt.solvers.base import SolverUnavailable
from saropt.solvers.registry import make_solver

__all__ = ["InjectedFault", "Supervisor"]


class InjectedFault(RuntimeError):
    """A solver error injected by ``faults.solver_error_rate``."""


class Supervisor:
    """The supervisory MPC level: one solver backend, the scenario's budget and faults.

    :meth:`solve` never raises for a solver problem: a solver that raises, returns no
    solution, or returns infeasible paths leaves ``fallback`` in force, and the call
    is recorded with ``failed=True``.
    """

    def __init__(self, scn: Scenario, rng: np.random.Generator) -> None:
        self.scn = scn
        self.rng = rng
        self.time_limit = scn.supervisor.time_limit_s
        self.error_rate = scn.faults.solver_error_rate
        self.down = [tuple(w) for w in scn.faults.supervisor_down]
        try:
            self.solver = make_solver(scn.solver, **scn.supervisor.solver_options)
        except SolverUnavailable as exc:
            raise InputError(f"solver: {exc}") from None
        except (TypeError, ValueError) as exc:
            raise InputError(f"supervisor.solver_options: {exc}") from None
        self.problem_sink: Callable[[SupervisorProblem, list], None] | None = None

    def is_down(self, step: int) -> bool:
        return any(k0 <= step <= k1 for k0, k1 in self.down)

    def solve(self, problem: SupervisorProblem, warm: Sequence[np.ndarray],
              fallback: Sequence[np.ndarray]) -> tuple[tuple[np.ndarray, ...], SupervisorCall]:
        """The supervisor's paths for ``problem`` (or ``fallback`` on failure) and the call record."""
        warm = repair(problem, warm)
        if self.problem_sink is not None:
            self.problem_sink(problem, warm)
        warm_j = evaluate(problem, warm).objective
        injected = self.rng.random() < self.error_rate
        t0 = time.perf_counter()
        try:
            if injected:
                raise InjectedFault("injected solver error")
            res = self.solver.solve(problem, warm_start=warm, time_limit_s=self.time_limit)
        except Exception as exc:  # noqa: BLE001 - any solver error leaves the local paths in force
            return tuple(fallback), SupervisorCall(
                step=problem.step, solver=self.scn.solver, status="error", objective=None,
                bound=None, gap=None, time_s=time.perf_counter() - t0, failed=True,
                warm_objective=warm_j, message=f"{exc.__class__.__name__}: {exc}")
        elapsed = time.perf_counter() - t0
        ok = res.status.has_solution and evaluate(problem, res.paths).feasible
        return (tuple(np.asarray(p, dtype=int).reshape(-1, 2) for p in res.paths) if ok
                else tuple(fallback)), SupervisorCall(
            step=problem.step, solver=self.scn.solver, status=res.status.value,
            objective=res.objective if ok else None, bound=res.bound, gap=res.gap if ok else None,
            time_s=elapsed, failed=not ok, warm_objective=warm_j, message=res.message)


class SupervisedController(Controller):
    """A controller that calls the supervisory solver (cooperative, pure MPC)."""

    needs_solver = True

    def __init__(self, scenario: Scenario, rng: np.random.Generator) -> None:
        super().__init__(scenario, rng)
        self.supervisor = Supervisor(scenario, rng)

    @property
    def problem_sink(self) -> Callable | None:
        """Receives every supervisor problem and its warm start (``--dump-problems``)."""
        return self.supervisor.problem_sink

    @problem_sink.setter
    def problem_sink(self, sink: Callable | None) -> None:
        self.supervisor.problem_sink = sink
