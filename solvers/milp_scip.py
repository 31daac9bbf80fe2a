"""The "scip" backend: the same tangent-cut MILP in SCIP (pyscipopt), to cross-check "milp".

Same program, same refinement rounds (:func:`saropt.solvers.tangent_milp.solve_tangent_milp`)
and the same result contract as "milp"; only the library differs.  The program
is built row by row from the formulation's sparse matrices.  MIP start through
``createSol`` / ``addSol``; one LP thread; fixed random seeds
(``randomization/randomseedshift``, ``permutationseed``, ``lpseed`` = ``seed``);
``limits/gap`` = ``gap_tol``; ``limits/nodes`` = ``node_limit``; presolving off
unless ``presolve``; no time limit unless ``time_limit_s`` is set.  An
event handler (:func:`trace_events`, on ``BESTSOLFOUND``, ``NODESOLVED`` and the LP
events) tells the round's tracer every new incumbent and the dual bound after every node
and every LP solved (the root's cut rounds too).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from saropt.formulations.milp import MilpFormulation
from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.interrupt import optimize_scip
from saropt.solvers.base import SearchContext, SearchOutcome, Solver, SolverOptions
from saropt.solvers.milp_trace import RoundTracer
from saropt.solvers.tangent_milp import MilpEngine, MilpParameters, RoundResult, solve_tangent_milp

__all__ = ["ScipEngine", "ScipMilpSolver", "ScipOptions", "trace_events"]

_INF = 1e19  # SCIP's infinity is 1e20


class ScipOptions(SolverOptions, MilpParameters):
    """Options of the "scip" backend: the shared ones and :class:`MilpParameters`."""


def trace_events(cols: list, n_y: int):
    """A PySCIPOpt event handler that tells its ``tracer`` (None: nobody) every new best
    solution's first ``n_y`` columns ``cols`` and the dual bound after every solved node
    and LP."""
    from pyscipopt import Eventhdlr, SCIP_EVENTTYPE

    events = SCIP_EVENTTYPE.BESTSOLFOUND | SCIP_EVENTTYPE.NODESOLVED | SCIP_EVENTTYPE.LPEVENT

    class TraceEvents(Eventhdlr):
        tracer: RoundTracer | None = None

        def eventinit(self) -> None:
            self.model.catchEvent(events, self)

        def eventexec(self, event) -> None:
            tracer, m = self.tracer, self.model
            if tracer is None:
                return
            if event.getType() == SCIP_EVENTTYPE.BESTSOLFOUND:
                sol = m.getBestSol()
                tracer.solution(np.array([m.getSolVal(sol, v) for v in cols[:n_y]]))
            else:
                dual = m.getDualbound()
                tracer.dual(-dual if abs(dual) < _INF else np.inf, int(m.getNNodes()))

    return TraceEvents()


class ScipEngine(MilpEngine):
    """A SCIP model of the formulation (see the module docstring)."""

    def __init__(self, form: MilpFormulation, options) -> None:
        import pyscipopt

        super().__init__(form, options)
        opt = options
        s = pyscipopt.Model("saropt-supervisor")
        if not opt.verbose:
            s.hideOutput()
        s.setParam("lp/threads", int(opt.threads))
        for key in ("randomization/randomseedshift", "randomization/permutationseed",
                    "randomization/lpseed"):
            s.setParam(key, int(opt.seed))
        s.setParam("limits/gap", float(opt.gap_tol))
        s.setParam("limits/nodes", int(opt.node_limit))
        if not opt.presolve:
            s.setPresolve(pyscipopt.SCIP_PARAMSETTING.OFF)
        for key, value in opt.backend_options.items():
            s.setParam(key, value)
        self.cols = []
        for k in range(form.n_cols):
            lo, up = float(form.col_lower[k]), float(form.col_upper[k])
            self.cols.append(s.addVar(name=f"c{k}", vtype="B" if form.integrality[k] else "C",
                                      lb=lo if np.isfinite(lo) else None,
                                      ub=up if np.isfinite(up) else None, obj=float(form.cost[k])))
        s.addObjoffset(float(form.offset))
        self.model: Any = s
        self._add_rows(form.A, form.row_lower, form.row_upper)
        self.events = trace_events(self.cols, form.n_y)
        s.includeEventhdlr(self.events, "saropt-trace", "the incumbents and dual bounds")

    def _add_rows(self, mat, lower: np.ndarray, upper: np.ndarray) -> None:
        from pyscipopt.scip import Expr, ExprCons, Term

        mat = mat.tocsr()
        cols = self.cols
        ind, dat, ptr = mat.indices.tolist(), mat.data.tolist(), mat.indptr.tolist()
        for r in range(mat.shape[0]):
            a, b = ptr[r], ptr[r + 1]
            expr = Expr({Term(cols[c]): v for c, v in zip(ind[a:b], dat[a:b])})
            lo = float(lower[r]) if np.isfinite(lower[r]) else None
            up = float(upper[r]) if np.isfinite(upper[r]) else None
            self.model.addCons(ExprCons(expr, lhs=lo, rhs=up), name=f"r{r}")

    def add_cuts(self, start: int) -> None:
        mat, lower, upper = self.form.cut_rows(start)
        if mat.shape[0] == 0:
            return
        self.model.freeTransform()
        self._add_rows(mat, lower, upper)

    def run(self, warm_cols: np.ndarray | None, time_left: float,
            tracer: RoundTracer | None = None) -> RoundResult:
        s = self.model
        s.setParam("limits/time", float(max(time_left, 1e-3)) if np.isfinite(time_left) else 1e20)
        if warm_cols is not None:
            sol = s.createSol()
            for var, val in zip(self.cols, warm_cols.tolist()):
                s.setSolVal(sol, var, val)
            s.addSol(sol, free=True)
        self.events.tracer = tracer
        try:
            optimize_scip(s)
        finally:
            self.events.tracer = None
        status = s.getStatus()
        y = None
        if s.getNSols() > 0:
            best = s.getBestSol()
            y = np.round([s.getSolVal(best, v) for v in self.cols[: self.form.n_y]])
        dual = s.getDualbound()
        bound = -dual if abs(dual) < _INF else np.inf
        return RoundResult(
            y=y, bound=float(bound), nodes=int(s.getNNodes()),
            optimal=status in ("optimal", "gaplimit"),
            node_limit=status in ("nodelimit", "totalnodelimit"),
            timed_out=status == "timelimit", infeasible=status == "infeasible", status=status)


class ScipMilpSolver(Solver):
    """The supervisory MILP in SCIP, built from the same matrices as "milp"."""

    name: ClassVar[str] = "scip"
    description: ClassVar[str] = "time-expanded MILP with tangent cuts of exp, SCIP (cross-check)"
    requires: ClassVar[tuple[str, ...]] = ("pyscipopt",)
    gives_bound: ClassVar[bool] = True
    exact: ClassVar[bool] = True
    anytime: ClassVar[bool] = True
    Options: ClassVar[type[SolverOptions]] = ScipOptions
    budgets: ClassVar[dict] = {
        "small": {"node_limit": 1, "refine_rounds": 0},
        "default": {"node_limit": 1, "refine_rounds": 1},
        "large": {"node_limit": 100, "refine_rounds": 3},
    }
    work_unit: ClassVar[str] = "nodes"

    def _search(self, problem: SupervisorProblem, ctx: SearchContext) -> SearchOutcome:
        return solve_tangent_milp(problem, ctx, ScipEngine, ctx.warm)
