"""The supervisory MILP solved by SCIP (pyscipopt), to cross-check the HiGHS backend.

Same program, same refinement loop and the same result contract as
:mod:`saropt.solvers.milp_highs` ("milp"); only the backend differs.  The
program is built row by row from the formulation's sparse matrices (about 0.5 s
at horizon 6, counted in the time limit).  Warm start through ``createSol`` /
``addSol``; one LP thread; ``limits/gap`` = ``mip_rel_gap``; ``presolve`` off by
default as for HiGHS (the option switches SCIP's presolving to its default).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from saropt.formulations.milp import MilpFormulation
from saropt.solvers.milp_highs import RoundResult, TangentMilpSolver

__all__ = ["ScipMilpSolver"]

_INF = 1e19  # SCIP's infinity is 1e20


@dataclass
class _ScipHandle:
    model: Any
    cols: list


class ScipMilpSolver(TangentMilpSolver):
    """The supervisory MILP in SCIP, built from the same matrices as "milp"."""

    name: ClassVar[str] = "scip"
    description: ClassVar[str] = "time-expanded MILP with tangent cuts of exp, SCIP (cross-check)"
    requires: ClassVar[tuple[str, ...]] = ("pyscipopt",)

    def _open(self, form: MilpFormulation) -> _ScipHandle:
        import pyscipopt

        opt = self.settings
        s = pyscipopt.Model("saropt-supervisor")
        if not opt.verbose:
            s.hideOutput()
        s.setParam("lp/threads", int(opt.threads))
        s.setParam("limits/gap", float(opt.mip_rel_gap))
        if not opt.presolve:
            s.setPresolve(pyscipopt.SCIP_PARAMSETTING.OFF)
        cols = []
        for k in range(form.n_cols):
            lo, up = float(form.col_lower[k]), float(form.col_upper[k])
            cols.append(s.addVar(name=f"c{k}", vtype="B" if form.integrality[k] else "C",
                                 lb=lo if np.isfinite(lo) else None,
                                 ub=up if np.isfinite(up) else None, obj=float(form.cost[k])))
        s.addObjoffset(float(form.offset))
        handle = _ScipHandle(s, cols)
        self._add_rows(handle, form.A, form.row_lower, form.row_upper)
        return handle

    @staticmethod
    def _add_rows(handle: _ScipHandle, mat, lower: np.ndarray, upper: np.ndarray) -> None:
        from pyscipopt.scip import Expr, ExprCons, Term

        mat = mat.tocsr()
        cols = handle.cols
        ind, dat, ptr = mat.indices.tolist(), mat.data.tolist(), mat.indptr.tolist()
        for r in range(mat.shape[0]):
            a, b = ptr[r], ptr[r + 1]
            expr = Expr({Term(cols[c]): v for c, v in zip(ind[a:b], dat[a:b])})
            lo = float(lower[r]) if np.isfinite(lower[r]) else None
            up = float(upper[r]) if np.isfinite(upper[r]) else None
            handle.model.addCons(ExprCons(expr, lhs=lo, rhs=up), name=f"r{r}")

    def _add_cuts(self, handle: _ScipHandle, form: MilpFormulation, start: int) -> None:
        mat, lower, upper = form.cut_rows(start)
        if mat.shape[0] == 0:
            return
        handle.model.freeTransform()
        self._add_rows(handle, mat, lower, upper)

    def _run(self, handle: _ScipHandle, form: MilpFormulation, warm_cols: np.ndarray | None,
             time_left: float) -> RoundResult:
        s = handle.model
        s.setParam("limits/time", float(max(time_left, 1e-3)))
        if warm_cols is not None:
            sol = s.createSol()
            for var, val in zip(handle.cols, warm_cols.tolist()):
                s.setSolVal(sol, var, val)
            s.addSol(sol, free=True)
        s.optimize()
        status = s.getStatus()
        y = None
        if s.getNSols() > 0:
            best = s.getBestSol()
            y = np.round([s.getSolVal(best, v) for v in handle.cols[: form.n_y]])
        dual = s.getDualbound()
        bound = -dual if abs(dual) < _INF else np.inf
        return RoundResult(
            y=y, bound=float(bound), optimal=status in ("optimal", "gaplimit"),
            timed_out=status == "timelimit", infeasible=status == "infeasible", status=status,
        )
