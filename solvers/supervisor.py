"""The supervisory MPC level (section 3.2): builds the program, calls a backend, counts failures."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
from saropt.formulations.build import build_problem
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import repair
from saropt.solvers.base import InjectedFault, Solver
from saropt.world.scenario import MAX_HORIZON, Scenario
from saropt.world.views import MissionView, SupervisorCall

__all__ = ["Supervisor"]


class Supervisor:
    """One solver backend (built with the scenario's budget and options) and the scenario's
    faults, as a controller's supervisor.

    A call whose backend reports a failure (its declared errors, nothing found, an
    injected fault) leaves the fallback paths in force and is recorded with
    ``failed=True``; any other exception is a bug and propagates.
    """

    def __init__(self, scn: Scenario, rng: np.random.Generator, solver: Solver) -> None:
        self.scn = scn
        self.rng = rng
        self.solver = solver
        self.error_rate = scn.faults.solver_error_rate
        self.down = [tuple(w) for w in scn.faults.supervisor_down]
        self.problem_sink: Callable[[SupervisorProblem, list], None] | None = None

    def is_down(self, step: int) -> bool:
        return any(k0 <= step <= k1 for k0, k1 in self.down)

    def horizon(self, warm: Sequence[np.ndarray]) -> int | None:
        """H of a call warm-started with ``warm``: with ``supervisor.horizon: local`` the
        longest of the paths (the paper's ``N^p = max_i l(P_i)``, at least 1, at most
        ``MAX_HORIZON``); otherwise None (the scenario's fixed horizon)."""
        if self.scn.supervisor.horizon != "local":
            return None
        return min(max([len(p) - 1 for p in warm] + [1]), MAX_HORIZON)

    def repaired(self, view: MissionView, warm: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
        return tuple(repair(build_problem(view, self.scn, self.horizon(warm)), warm))

    def plan(self, view: MissionView, warm: Sequence[np.ndarray],
             fallback: Sequence[np.ndarray] | None = None
             ) -> tuple[tuple[np.ndarray, ...], SupervisorCall]:
        problem = build_problem(view, self.scn, self.horizon(warm))
        warm = repair(problem, warm)
        return self.solve(problem, warm, tuple(warm) if fallback is None else tuple(fallback))

    def solve(self, problem: SupervisorProblem, warm: Sequence[np.ndarray],
              fallback: Sequence[np.ndarray]) -> tuple[tuple[np.ndarray, ...], SupervisorCall]:
        """The backend's paths for ``problem`` (or ``fallback`` on failure) and the call record."""
        if self.problem_sink is not None:
            self.problem_sink(problem, warm)
        fault = InjectedFault("injected solver error") if self.rng.random() < self.error_rate else None
        t0 = time.perf_counter()
        res = self.solver.solve(problem, warm_start=warm, fault=fault)
        elapsed = time.perf_counter() - t0
        ok = res.status.has_solution
        return (tuple(np.asarray(p, dtype=int).reshape(-1, 2) for p in res.paths) if ok
                else tuple(fallback)), SupervisorCall(
            step=problem.step, solver=self.solver.name, status=res.status.value,
            objective=res.objective if ok else None, bound=res.bound, gap=res.gap if ok else None,
            time_s=elapsed, failed=not ok, warm_objective=res.info["warm_objective"],
            message=res.message,
            work=res.work)
