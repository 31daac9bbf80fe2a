"""The "relax" backend: the convex relaxation in cvxpy + Clarabel, then rounding.

Builds the time-expanded model and its exact-exponential relaxation
(:class:`~saropt.formulations.relaxation.ConvexRelaxation`) as an
exponential-cone program (:func:`cvxpy_problem`), solves it with Clarabel
(at most ``max_iter`` interior-point iterations: the work budget), and rounds the
fractional point (:func:`saropt.solvers.rounded_relaxation.rounded_candidates`).

The bound is the relaxation's optimum plus the model's truncation error and a
tolerance (``1e-6`` relative when Clarabel reports optimal, ``1e-3`` when
"almost solved"); none when Clarabel stopped early.
"""

from __future__ import annotations

import warnings
from typing import ClassVar

import numpy as np
from pydantic import Field
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.relaxation import ConvexRelaxation
from saropt.solvers.base import SearchContext, SearchOutcome, Solver, SolverOptions
from saropt.solvers.rounded_relaxation import (
    RelaxationParameters,
    build_relaxation,
    rounded_candidates,
)

__all__ = ["ConvexRelaxationSolver", "RelaxOptions", "cvxpy_problem"]

_RESERVE_S = 0.03  # kept back for rounding and scoring under a wall-clock limit


class RelaxOptions(SolverOptions, RelaxationParameters):
    """Options of "relax": the shared ones, :class:`RelaxationParameters` and Clarabel's budget."""

    max_iter: int = Field(100, ge=1, le=100_000, description="Clarabel's iteration limit (the "
                          "work budget).")


def cvxpy_problem(relax: ConvexRelaxation):
    """``(problem, v)``: the cvxpy Problem (maximise J_relax) and its variable ``[y | f]``."""
    import cvxpy as cp

    v = cp.Variable(relax.n_lin)
    n = cp.Variable(relax.n_n)
    cons = [v >= 0, v <= 1, n == relax.visit @ v]
    eq = relax.row_lower == relax.row_upper
    up = ~eq & np.isfinite(relax.row_upper)
    lo = ~eq & np.isfinite(relax.row_lower)
    if eq.any():
        cons.append(relax.A[eq] @ v == relax.row_upper[eq])
    if up.any():
        cons.append(relax.A[up] @ v <= relax.row_upper[up])
    if lo.any():
        cons.append(relax.A[lo] @ v >= relax.row_lower[lo])
    L = relax.sensing @ n
    zsum = float(relax.z.sum())
    base = relax.const + relax.linear @ v
    if relax.secant:
        t = cp.Variable(relax.n_q)
        cut = 1 - relax.secant_visit @ n
        if relax.chain:
            cut = cut + relax.chain_f @ v[relax.n_y:]
        cons += [t >= cp.exp(L), t >= cut]
        obj = base + relax.w2 * (zsum - relax.z @ t)
    else:
        obj = base + relax.w2 * (zsum - relax.z @ cp.exp(L))
    return cp.Problem(cp.Maximize(obj), cons), v


class ConvexRelaxationSolver(Solver):
    """Exponential-cone relaxation (cvxpy + Clarabel) and rounding (see the module docstring)."""

    name: ClassVar[str] = "relax"
    description: ClassVar[str] = "convex relaxation with exact exp (cvxpy + Clarabel), rounded"
    requires: ClassVar[tuple[str, ...]] = ("cvxpy", "clarabel")
    gives_bound: ClassVar[bool] = True
    Options: ClassVar[type[SolverOptions]] = RelaxOptions
    budgets: ClassVar[dict] = {"small": {"max_iter": 25, "samples": 4},
                               "default": {"max_iter": 100, "samples": 8},
                               "large": {"max_iter": 400, "samples": 32}}
    work_unit: ClassVar[str] = "iterations"
    failures: ClassVar[tuple] = ("cvxpy.error:SolverError",)

    def _search(self, problem: SupervisorProblem, ctx: SearchContext) -> SearchOutcome:
        import cvxpy as cp

        opt = ctx.options
        model, relax = build_relaxation(problem, opt)
        prob, v = cvxpy_problem(relax)
        info: dict = {"size": relax.size()}
        kwargs = {"max_iter": int(opt.max_iter)}
        if ctx.deadline is not None:
            prob.get_problem_data(cp.CLARABEL)  # compile now (cached): the limit is Clarabel's
            # Clarabel checks its limit between iterations (tens of ms here): keep a margin
            left = 0.8 * (ctx.time_left() - _RESERVE_S)
            if left <= 0.0:
                ctx.note("no time left for the relaxation")
                cands, rinfo = rounded_candidates(problem, model, None, ctx)
                return SearchOutcome(candidates=cands, timed_out=True, info=info)
            kwargs["time_limit"] = left
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            prob.solve(solver=cp.CLARABEL, verbose=opt.verbose, tol_gap_abs=opt.tol,
                       tol_gap_rel=opt.tol, tol_feas=opt.tol, **kwargs)
        status = prob.status
        iters = int(prob.solver_stats.num_iters or 0)
        info.update(clarabel_status=status, relaxation_value=prob.value)
        y = relax.y_of(v.value) if v.value is not None else None
        bound = None
        if status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            value = max(relax.objective(v.value), float(prob.value))
            bound = relax.bound(value, 1e-6 if status == cp.OPTIMAL else 1e-3)
        ctx.note(f"Clarabel {status} after {iters} iterations")
        if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE, cp.UNBOUNDED):
            ctx.note("unexpected: the stay paths are feasible")
        cands, rinfo = rounded_candidates(problem, model, y, ctx)
        limited = status == cp.USER_LIMIT
        return SearchOutcome(candidates=cands, bound=bound, work=iters, iterations=iters,
                             budget_exhausted=limited and iters >= opt.max_iter,
                             timed_out=limited and iters < opt.max_iter,
                             info={**info, **rinfo})
