"""The "nlp" backend: the same smooth relaxation in CasADi + IPOPT, then rounding.

The relaxation of :class:`~saropt.formulations.relaxation.ConvexRelaxation`,
lifted so that its Hessian is diagonal, is handed to ``casadi.nlpsol("ipopt")``
with ``max_wall_time`` and ``max_cpu_time`` set to the time left, started from
the warm start's binaries (``TimeExpandedModel.encode``).  The problem is a
concave maximisation, so a converged IPOPT point is a global optimum of the
relaxation: only then is its value (plus the model's truncation error and a
``1e-6`` relative tolerance) reported as ``bound``.  The last iterate is rounded
as in the "relax" backend (:func:`~saropt.formulations.rounding.round_solution`).

Option ``minlp=True``: when the model has at most ``minlp_max_binaries``
binaries, Bonmin (``casadi.nlpsol("bonmin")``, B-BB, convex MINLP so its optimum
is global) solves the program with the binaries kept; its incumbent joins the
rounding candidates, and if Bonmin reports success its value bounds the
optimum.  Without an incumbent in time the IPOPT route is taken.

Statuses as in :mod:`saropt.solvers.relax_cvxpy`; FAILED only when something
breaks (never an exception).
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.relaxation import ConvexRelaxation
from saropt.formulations.repair import repair
from saropt.formulations.time_expanded import TimeExpandedModel
from saropt.solvers.base import Solver, SolveResult
from saropt.solvers.relax_cvxpy import RelaxOptions, finish

__all__ = ["CasadiNlpSolver"]

_RESERVE_S = 0.03  # kept back for rounding and scoring
_CONVERGED = ("Solve_Succeeded",)


@contextlib.contextmanager
def _quiet_stdout(quiet: bool):
    """Silence C-level stdout (Bonmin prints its node log whatever its log levels say)."""
    if not quiet:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            try:
                yield
            finally:
                os.dup2(saved, 1)
    finally:
        os.close(saved)


class CasadiNlpSolver(Solver):
    """Smooth relaxation (CasADi + IPOPT, optionally Bonmin) and rounding (module docstring)."""

    name: ClassVar[str] = "nlp"
    description: ClassVar[str] = "smooth relaxation (CasADi + IPOPT, optional Bonmin), rounded"
    requires: ClassVar[tuple[str, ...]] = ("casadi",)
    gives_bound: ClassVar[bool] = True
    exact: ClassVar[bool] = False
    supports_chance: ClassVar[bool] = True
    anytime: ClassVar[bool] = False

    def __init__(self, **options) -> None:
        super().__init__(**options)
        self.settings = RelaxOptions.from_dict(self.options, self.name)

    def _solve(self, problem: SupervisorProblem, warm_start: Sequence[np.ndarray] | None,
               time_limit_s: float, t0: float) -> SolveResult:
        import casadi as ca

        opt = self.settings
        warm = repair(problem, warm_start)
        model = TimeExpandedModel(problem)
        relax = ConvexRelaxation(model, opt.flow, opt.secant, opt.chain, opt.chain_cutoff)
        prog = relax.casadi_program()
        x0 = relax.casadi_start(relax.columns(model.encode(warm)))
        info: dict = {"size": relax.size()}
        deadline = t0 + time_limit_s - _RESERVE_S
        extra, msgs = [warm], []
        bound = None
        small = model.n_vars <= opt.minlp_max_binaries
        if opt.minlp and small and deadline - time.perf_counter() > 0:
            left = deadline - time.perf_counter()
            discrete = [True] * model.n_vars + [False] * (prog.n_cols - model.n_vars)
            bon = ca.nlpsol("bonmin", "bonmin", prog.nlp, {
                "discrete": discrete, "print_time": False,
                "bonmin.time_limit": max(left, 1e-3), "bonmin.print_level": 0, "bonmin.sb": "yes",
                "bonmin.algorithm": "B-BB", "bonmin.allowable_fraction_gap": 1e-6,
                "bonmin.bb_log_level": 0, "bonmin.nlp_log_level": 0,
            })
            with _quiet_stdout(not opt.verbose):
                sol = bon(x0=x0, lbx=prog.lbx, ubx=prog.ubx, lbg=prog.lbg, ubg=prog.ubg)
            st = bon.stats()
            info["bonmin_status"] = st.get("return_status")
            x = np.array(sol["x"]).ravel()
            if relax.violation(x) <= 1e-6:
                extra.append(model.decode(np.round(x[: model.n_vars])))
            if st.get("success"):
                bound = relax.bound(-float(sol["f"]), 1e-6)
            msgs.append(f"Bonmin {st.get('return_status')}")
            if bound is not None:
                return finish(self.name, problem, model, warm, x[: relax.n_y], bound, True, t0,
                              opt, "; ".join(msgs), info)
        # IPOPT checks its limits between iterations and nlpsol takes a while to build: margin
        left = 0.8 * (deadline - time.perf_counter()) - 0.01
        if left <= 0.0:
            return finish(self.name, problem, model, warm, None, None, False, t0, opt,
                          "; ".join(msgs + ["no time left for IPOPT"]), info)
        ipopt = ca.nlpsol("relaxation", "ipopt", prog.nlp, {
            "print_time": False,
            "ipopt.print_level": 5 if opt.verbose else 0,
            "ipopt.sb": "yes",
            "ipopt.tol": opt.tol,
            "ipopt.max_wall_time": max(left, 1e-3),
            "ipopt.max_cpu_time": max(left, 1e-3),
        })
        sol = ipopt(x0=x0, lbx=prog.lbx, ubx=prog.ubx, lbg=prog.lbg, ubg=prog.ubg)
        st = ipopt.stats()
        status = st.get("return_status", "unknown")
        info["ipopt_status"] = status
        info["iterations"] = st.get("iter_count")
        x = np.array(sol["x"]).ravel()
        converged = status in _CONVERGED
        if converged:
            value = max(relax.objective(x[: relax.n_lin]), -float(sol["f"]))
            bound = relax.bound(value, 1e-6)
            info["relaxation_value"] = value
        msgs.append(f"IPOPT {status} after {st.get('iter_count')} iterations")
        return finish(self.name, problem, model, warm, x[: relax.n_y], bound, converged, t0, opt,
                      "; ".join(msgs), info)
