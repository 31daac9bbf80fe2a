"""The "relax" backend: the convex relaxation in cvxpy + Clarabel, then rounding.

Builds the time-expanded model and its exact-exponential relaxation
(:class:`~saropt.formulations.relaxation.ConvexRelaxation`, an exponential-cone
program), solves it with Clarabel within the time left (Clarabel's
``time_limit``), and rounds the fractional solution
(:func:`~saropt.formulations.rounding.round_solution`, the warm start among the
candidates).

Result contract: ``paths`` the best rounding (never worse than the warm start);
``objective`` the evaluator's J; ``bound`` the relaxation's optimum plus the
model's truncation error and a solver tolerance (``1e-6`` relative when Clarabel
reports optimal, ``1e-3`` when "almost solved"), None if Clarabel stopped early
-- a valid upper bound on the true optimum of J.  Status OPTIMAL when the
rounding closes the gap to within ``1e-5`` (relative), FEASIBLE when the relaxation was
solved, TIME_LIMIT when Clarabel (or model building) ran out of time (the
rounding of its last iterate, or the warm start, is returned); FAILED only when
something breaks (never an exception).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np
from saropt.formulations.evaluator import evaluate
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.relaxation import ConvexRelaxation
from saropt.formulations.repair import repair
from saropt.formulations.rounding import ROUNDINGS, round_solution
from saropt.formulations.time_expanded import TimeExpandedModel
from saropt.solvers.base import Solver, SolveResult, SolveStatus

__all__ = ["ConvexRelaxationSolver", "RelaxOptions"]

_RESERVE_S = 0.03  # kept back for rounding and scoring


@dataclass(frozen=True)
class RelaxOptions:
    """Options of the relaxation backends (unknown names are an error).

    - ``flow``, ``secant``, ``chain``, ``chain_cutoff``: strengthenings of the
      relaxation (:mod:`saropt.formulations.relaxation`);
    - ``roundings``, ``samples``, ``seed``: see :mod:`saropt.formulations.rounding`;
    - ``tol``: the solver's gap and feasibility tolerances;
    - ``minlp``, ``minlp_max_binaries``: the "nlp" backend only -- solve the
      program with Bonmin (binaries kept) when it has at most that many binaries;
    - ``verbose``: the solver's log on stdout.
    """

    flow: bool = True
    secant: bool = True
    chain: bool = False
    chain_cutoff: float = 1e-2
    roundings: tuple[str, ...] = ROUNDINGS
    samples: int = 8
    seed: int = 0
    tol: float = 1e-7
    minlp: bool = False
    minlp_max_binaries: int = 400
    verbose: bool = False

    @classmethod
    def from_dict(cls, options: dict[str, Any], backend: str) -> RelaxOptions:
        known = {f.name for f in fields(cls)}
        if backend != "nlp":
            known -= {"minlp", "minlp_max_binaries"}
        unknown = sorted(set(options) - known)
        if unknown:
            raise ValueError(f"unknown {backend} option(s) {', '.join(unknown)}; "
                             f"known: {', '.join(sorted(known))}")
        opts = dict(options)
        if "roundings" in opts:
            opts["roundings"] = tuple([opts["roundings"]] if isinstance(opts["roundings"], str)
                                      else opts["roundings"])
        out = cls(**opts)
        bad = sorted(set(out.roundings) - set(ROUNDINGS))
        if bad or not out.roundings:
            raise ValueError(f"{backend} option roundings: choose from {', '.join(ROUNDINGS)}")
        return out


def finish(name: str, problem: SupervisorProblem, model: TimeExpandedModel, warm: list[np.ndarray],
           y: np.ndarray | None, bound: float | None, solved: bool, t0: float, opts: RelaxOptions,
           message: str, info: dict) -> SolveResult:
    """Round ``y`` (the warm start among the candidates) and build the result."""
    if y is not None:
        paths, j, rinfo = round_solution(problem, model, y, opts.roundings, opts.samples, opts.seed,
                                         extra=[warm])
        info = {**info, "roundings": rinfo}
    else:
        paths, j = warm, evaluate(problem, warm).objective
        message += "; no relaxed solution, warm start returned"
    if bound is not None and bound < j:
        message += f"; bound {bound:.9g} below J {j:.9g} (numerical), dropped"
        bound = None
    if not solved:
        status = SolveStatus.TIME_LIMIT
    elif bound is not None and bound - j <= 1e-5 * max(abs(bound), 1.0):
        status = SolveStatus.OPTIMAL
    else:
        status = SolveStatus.FEASIBLE
    return SolveResult(status, tuple(paths), j, bound, time.perf_counter() - t0, 0, name, message,
                       info)


class ConvexRelaxationSolver(Solver):
    """Exponential-cone relaxation (cvxpy + Clarabel) and rounding (see the module docstring)."""

    name: ClassVar[str] = "relax"
    description: ClassVar[str] = "convex relaxation with exact exp (cvxpy + Clarabel), rounded"
    requires: ClassVar[tuple[str, ...]] = ("cvxpy", "clarabel")
    gives_bound: ClassVar[bool] = True
    exact: ClassVar[bool] = False
    supports_chance: ClassVar[bool] = True
    anytime: ClassVar[bool] = False

    def __init__(self, **options) -> None:
        super().__init__(**options)
        self.settings = RelaxOptions.from_dict(self.options, self.name)

    def _solve(self, problem: SupervisorProblem, warm_start: Sequence[np.ndarray] | None,
               time_limit_s: float, t0: float) -> SolveResult:
        import cvxpy as cp

        opt = self.settings
        warm = repair(problem, warm_start)
        model = TimeExpandedModel(problem)
        relax = ConvexRelaxation(model, opt.flow, opt.secant, opt.chain, opt.chain_cutoff)
        prob, v = relax.cvxpy_problem()
        info: dict = {"size": relax.size()}
        prob.get_problem_data(cp.CLARABEL)  # compile now (cached for solve): limit = Clarabel's
        # Clarabel checks its limit between iterations (tens of ms here): keep a margin
        left = 0.8 * (time_limit_s - (time.perf_counter() - t0) - _RESERVE_S)
        if left <= 0.0:
            return finish(self.name, problem, model, warm, None, None, False, t0, opt,
                          "no time left for the relaxation", info)
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                prob.solve(solver=cp.CLARABEL, time_limit=left, verbose=opt.verbose,
                           tol_gap_abs=opt.tol, tol_gap_rel=opt.tol, tol_feas=opt.tol)
        except cp.error.SolverError as exc:
            return finish(self.name, problem, model, warm, None, None, False, t0, opt,
                          f"Clarabel: {exc}", info)
        status = prob.status
        info["clarabel_status"] = status
        info["relaxation_value"] = prob.value
        y = relax.y_of(v.value) if v.value is not None else None
        bound = None
        if status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            value = max(relax.objective(v.value), float(prob.value))
            bound = relax.bound(value, 1e-6 if status == cp.OPTIMAL else 1e-3)
        solved = status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
        msg = f"Clarabel {status} in {prob.solver_stats.solve_time or 0.0:.3f} s"
        if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE, cp.UNBOUNDED):
            msg += " (unexpected: the stay paths are feasible)"
        return finish(self.name, problem, model, warm, y, bound, solved, t0, opt, msg, info)
