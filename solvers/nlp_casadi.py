"""The "nlp" backend: the smooth relaxation in CasADi + IPOPT, then rounding.

The relaxation of :class:`~saropt.formulations.relaxation.ConvexRelaxation`,
lifted so that its Hessian is diagonal (:func:`casadi_program`), is handed to
``casadi.nlpsol("ipopt")`` with at most ``max_iter`` iterations (the work
budget), started from the warm start's binaries.  The problem is a concave
maximisation, so a converged IPOPT point is a global optimum of the relaxation:
only then is its value (plus the model's truncation error and a ``1e-6``
relative tolerance) reported as the bound.  The last iterate is rounded as in
"relax" (:func:`saropt.solvers.rounded_relaxation.rounded_candidates`).

Option ``minlp=True``: when the model has at most ``minlp_max_binaries``
binaries, Bonmin (``casadi.nlpsol("bonmin")``, B-BB, convex MINLP so its optimum
is global; at most ``minlp_node_limit`` nodes) solves the program with the
binaries kept; its incumbent joins the rounding candidates, and if Bonmin
reports success its value bounds the optimum.  Otherwise the IPOPT route is taken.

A RuntimeError raised by a CasADi call (a plugin that does not load, a rejected
option, a failed evaluation) is a solver failure; RuntimeErrors elsewhere are bugs.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import scipy.sparse as sp
from pydantic import Field
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.relaxation import ConvexRelaxation
from saropt.formulations.time_expanded import TimeExpandedModel
from saropt.solvers.base import SearchContext, SearchOutcome, Solver, SolverError, SolverOptions
from saropt.solvers.quiet import quiet_stdout
from saropt.solvers.rounded_relaxation import (
    RelaxationParameters,
    build_relaxation,
    rounded_candidates,
)

__all__ = ["CasadiError", "CasadiNlpSolver", "CasadiProgram", "NlpOptions", "casadi_program"]

_RESERVE_S = 0.03  # kept back for rounding and scoring under a wall-clock limit
_CONVERGED = ("Solve_Succeeded",)
_ITERATION_LIMIT = ("Maximum_Iterations_Exceeded",)


class CasadiError(SolverError):
    """A CasADi call raised (its RuntimeError is the cause)."""


@contextlib.contextmanager
def _casadi_call(what: str) -> Iterator[None]:
    """Turn the RuntimeError of a CasADi call into :class:`CasadiError`."""
    try:
        yield
    except RuntimeError as exc:
        raise CasadiError(f"{what}: {str(exc).strip().splitlines()[-1]}") from exc


class NlpOptions(SolverOptions, RelaxationParameters):
    """Options of "nlp": the shared ones, :class:`RelaxationParameters`, IPOPT's budget and
    Bonmin's (see the module docstring)."""

    max_iter: int = Field(100, ge=1, le=100_000, description="IPOPT's iteration limit (the "
                          "work budget).")
    minlp: bool = Field(False, description="Solve the integer program with Bonmin when it has "
                        "at most minlp_max_binaries binaries.")
    minlp_max_binaries: int = Field(400, ge=0, description="The largest program Bonmin gets, "
                                    "in binaries.")
    minlp_node_limit: int = Field(1000, ge=1, description="Bonmin's node limit.")


@dataclass(frozen=True)
class CasadiProgram:
    """An ``nlpsol`` problem (minimising -J_relax): the dict for ``casadi.nlpsol`` and its bounds.

    ``n_cols`` columns ``[y | f | n | L | t]``; the first ``n_lin`` are ``[y | f]``.
    """

    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    n_cols: int
    n_lin: int


def _casadi_sparse(mat: sp.spmatrix):
    """A scipy sparse matrix as a casadi.DM with the same sparsity pattern."""
    import casadi as ca

    csc = sp.csc_matrix(mat)
    csc.sort_indices()
    spars = ca.Sparsity(csc.shape[0], csc.shape[1], csc.indptr.tolist(), csc.indices.tolist())
    return ca.DM(spars, csc.data.tolist())


def casadi_program(relax: ConvexRelaxation) -> CasadiProgram:
    """The relaxation as a ``casadi.nlpsol`` problem (minimising -J_relax), lifted columns."""
    import casadi as ca

    r = relax
    nl, nn, nq = r.n_lin, r.n_n, r.n_q
    nt = nq if r.secant else 0
    n_all = nl + nn + nq + nt
    x = ca.MX.sym("x", n_all)
    lin, n = x[:nl], x[nl:nl + nn]
    L, t = x[nl + nn:nl + nn + nq], x[nl + nn + nq:]
    g = [ca.mtimes(_casadi_sparse(r.A), lin),
         n - ca.mtimes(_casadi_sparse(r.visit), lin),
         L - ca.mtimes(_casadi_sparse(r.sensing), n)]
    lbg = [r.row_lower, np.zeros(nn), np.zeros(nq)]
    ubg = [r.row_upper, np.zeros(nn), np.zeros(nq)]
    lbx = np.concatenate([np.zeros(nl + nn), r.model.L_lower - 1e-9])
    ubx = np.concatenate([np.ones(nl + nn), np.zeros(nq)])
    zsum = float(r.z.sum())
    base = r.const + ca.dot(ca.DM(r.linear), lin)
    if r.secant:
        obj = base + r.w2 * (zsum - ca.dot(ca.DM(r.z), t))
        cut = t + ca.mtimes(_casadi_sparse(r.secant_visit), n)
        if r.chain:
            cut = cut - ca.mtimes(_casadi_sparse(r.chain_f), lin[r.n_y:])
        g += [t - ca.exp(L), cut]
        lbg += [np.zeros(nt), np.ones(nt)]
        ubg += [np.full(nt, np.inf), np.full(nt, np.inf)]
        lbx = np.concatenate([lbx, np.zeros(nt)])
        ubx = np.concatenate([ubx, np.full(nt, np.inf)])
    else:
        obj = base + r.w2 * (zsum - ca.dot(ca.DM(r.z), ca.exp(L)))
    return CasadiProgram({"x": x, "f": -obj, "g": ca.vertcat(*g)}, lbx, ubx,
                         np.concatenate(lbg), np.concatenate(ubg), n_all, nl)


class CasadiNlpSolver(Solver):
    """Smooth relaxation (CasADi + IPOPT, optionally Bonmin) and rounding (module docstring)."""

    name: ClassVar[str] = "nlp"
    description: ClassVar[str] = "smooth relaxation (CasADi + IPOPT, optional Bonmin), rounded"
    requires: ClassVar[tuple[str, ...]] = ("casadi",)
    gives_bound: ClassVar[bool] = True
    Options: ClassVar[type[SolverOptions]] = NlpOptions
    budgets: ClassVar[dict] = {"small": {"max_iter": 25, "samples": 4},
                               "default": {"max_iter": 100, "samples": 8},
                               "large": {"max_iter": 1000, "samples": 32}}
    work_unit: ClassVar[str] = "iterations"

    def _search(self, problem: SupervisorProblem, ctx: SearchContext) -> SearchOutcome:
        opt = ctx.options
        model, relax = build_relaxation(problem, opt)
        with _casadi_call("building the CasADi program"):
            prog = casadi_program(relax)
        x0 = relax.lifted_start(relax.columns(model.encode(ctx.warm)))
        info: dict = {"size": relax.size()}
        extra: list = []
        if opt.minlp and model.n_vars <= opt.minlp_max_binaries and ctx.time_left() > 0:
            out = self._bonmin(model, relax, prog, x0, ctx, extra, info)
            if out is not None:
                return out
        return self._ipopt(problem, model, relax, prog, x0, ctx, extra, info)

    def _bonmin(self, model: TimeExpandedModel, relax: ConvexRelaxation, prog: CasadiProgram,
                x0: np.ndarray, ctx: SearchContext, extra: list,
                info: dict) -> SearchOutcome | None:
        """Bonmin on the program with binaries; its outcome if it proved the optimum, else None
        (its incumbent, if any, goes to ``extra``)."""
        import casadi as ca

        opt = ctx.options
        settings = {
            "discrete": [True] * model.n_vars + [False] * (prog.n_cols - model.n_vars),
            "print_time": False, "bonmin.print_level": 0, "bonmin.sb": "yes",
            "bonmin.algorithm": "B-BB", "bonmin.allowable_fraction_gap": float(opt.gap_tol),
            "bonmin.bb_log_level": 0, "bonmin.nlp_log_level": 0,
            "bonmin.node_limit": int(opt.minlp_node_limit),
        }
        if ctx.deadline is not None:
            settings["bonmin.time_limit"] = max(ctx.time_left() - _RESERVE_S, 1e-3)
        with _casadi_call("Bonmin"), quiet_stdout(not opt.verbose):
            bon = ca.nlpsol("bonmin", "bonmin", prog.nlp, settings)
            sol = bon(x0=x0, lbx=prog.lbx, ubx=prog.ubx, lbg=prog.lbg, ubg=prog.ubg)
        st = bon.stats()
        info["bonmin_status"] = st.get("return_status")
        ctx.note(f"Bonmin {st.get('return_status')}")
        x = np.array(sol["x"]).ravel()
        if relax.violation(x) <= 1e-6:
            extra.append(tuple(model.decode(np.round(x[: model.n_vars]))))
        if not st.get("success"):
            return None
        cands, rinfo = rounded_candidates(model.problem, model, x[: relax.n_y], ctx, extra)
        return SearchOutcome(candidates=cands, bound=relax.bound(-float(sol["f"]), 1e-6),
                             info={**info, **rinfo})

    def _ipopt(self, problem: SupervisorProblem, model: TimeExpandedModel,
               relax: ConvexRelaxation, prog: CasadiProgram, x0: np.ndarray, ctx: SearchContext,
               extra: list, info: dict) -> SearchOutcome:
        """IPOPT on the relaxation, then rounding."""
        import casadi as ca

        opt = ctx.options
        settings = {"print_time": False, "ipopt.print_level": 5 if opt.verbose else 0,
                    "ipopt.sb": "yes", "ipopt.tol": opt.tol, "ipopt.max_iter": int(opt.max_iter)}
        if ctx.deadline is not None:
            # IPOPT checks its limits between iterations and nlpsol takes a while to build
            left = 0.8 * (ctx.time_left() - _RESERVE_S) - 0.01
            if left <= 0.0:
                ctx.note("no time left for IPOPT")
                cands, rinfo = rounded_candidates(problem, model, None, ctx, extra)
                return SearchOutcome(candidates=cands, timed_out=True, info=info)
            settings.update({"ipopt.max_wall_time": left, "ipopt.max_cpu_time": left})
        with _casadi_call("IPOPT"):
            ipopt = ca.nlpsol("relaxation", "ipopt", prog.nlp, settings)
            sol = ipopt(x0=x0, lbx=prog.lbx, ubx=prog.ubx, lbg=prog.lbg, ubg=prog.ubg)
        st = ipopt.stats()
        status = st.get("return_status", "unknown")
        iters = int(st.get("iter_count") or 0)
        info.update(ipopt_status=status, iterations=iters)
        x = np.array(sol["x"]).ravel()
        bound = None
        if status in _CONVERGED:
            value = max(relax.objective(x[: relax.n_lin]), -float(sol["f"]))
            bound = relax.bound(value, 1e-6)
            info["relaxation_value"] = value
        ctx.note(f"IPOPT {status} after {iters} iterations")
        cands, rinfo = rounded_candidates(problem, model, x[: relax.n_y], ctx, extra)
        exhausted = status in _ITERATION_LIMIT
        return SearchOutcome(candidates=cands, bound=bound, work=iters, iterations=iters,
                             budget_exhausted=exhausted,
                             timed_out=not exhausted and bound is None and ctx.out_of_time(),
                             info={**info, **rinfo})
