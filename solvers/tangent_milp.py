"""The driver of the tangent-cut MILP, shared by the MILP backends.

It builds the :class:`~saropt.formulations.milp.MilpFormulation` of a problem,
hands it to a library through a :class:`MilpEngine` (HiGHS in
:mod:`saropt.solvers.highs_engine`, SCIP in :mod:`saropt.solvers.milp_scip`),
warm-starts each round with the best known paths, refines the tangent cuts at
the incumbent and re-solves, and returns every incumbent as a candidate.

Budget: at most ``node_limit`` branch-and-bound nodes per round and
``refine_rounds`` re-solves after the first; ``work`` counts the nodes of all
rounds.  Rounds stop early when the exact gap ``(bound - J) / |bound|`` is within
``gap_tol`` or the model is exact at the incumbent (no cell's tangent error
exceeds ``refine_tol``).  ``bound`` is the smallest dual bound over the rounds
plus the model's truncation error: a valid upper bound on the optimum of J.

The engine hands its library's callbacks a
:class:`~saropt.solvers.milp_trace.RoundTracer`, which scores every incumbent the
library reports by exact J; the best of them is returned when it beats the rounds'
final incumbents (the tangents' error can make the library rank it lower).  With
``trace`` (default) the incumbents and dual bounds also become ``ctx.progress`` entries
(``info["trace"]``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field
from saropt.formulations.evaluator import evaluate
from saropt.formulations.milp import MilpFormulation
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.time_expanded import TimeExpandedModel
from saropt.solvers.base import Paths, SearchContext, SearchOutcome, relative_gap
from saropt.solvers.milp_trace import RoundTracer

__all__ = ["MilpEngine", "MilpParameters", "RoundResult", "solve_tangent_milp"]


class MilpParameters(BaseModel):
    """Settings of the tangent-cut MILP (an options field group; the program's settings are
    those of :mod:`saropt.formulations.milp` and :mod:`saropt.formulations.time_expanded`)."""

    node_limit: int = Field(100, ge=1, le=10**9, description="The work budget: "
                            "branch-and-bound nodes per round.")
    refine_rounds: int = Field(4, ge=0, le=1000, description="Re-solves after the first, each "
                               "with tangents added at the incumbent (0: no refinement).")
    tangent_tol: float = Field(5e-3, gt=0.0, description="Largest under-estimation of a "
                               "cell's term by the a-priori tangents of exp, in cells.")
    refine_tol: float = Field(1e-5, gt=0.0, description="Refinement stops when no cell's "
                              "tangent error at the incumbent exceeds this.")
    sensing_cutoff: float = Field(1e-9, ge=0.0, description="Sensing entries (|log sigma|) "
                                  "and cells' largest gains below this are left out.")
    flow: bool = Field(True, description="Arc-flow variables and their conservation rows.")
    cuts: Literal["chain", "secant", "none"] = Field("chain", description="Rows that tighten "
                                                     "the LP (chain needs flow).")
    chain_cutoff: float = Field(1e-3, ge=0.0, description="Products of the chain rows below "
                                "this are dropped (the rows stay valid).")
    presolve: bool = Field(False, description="Run the library's presolve.")
    lp_bound_first: bool | None = Field(None, description="Solve the LP relaxation alone "
                                        "before the MILP, so that a bound exists even when the "
                                        "wall clock stops the MILP before its root LP (null: "
                                        "only when time_limit_s is set).")
    verbose: bool = Field(False, description="The library's log on stdout.")
    trace: bool = Field(True, description="Record the library's incumbents and dual bound "
                        "as it reports them (info['trace']; observed only, the result is the "
                        "same either way).")
    backend_options: dict[str, float | int | bool | str] = Field(
        default_factory=dict, description="Extra library parameters (HiGHS setOptionValue, "
        "SCIP setParam), set last.")


@dataclass(frozen=True)
class RoundResult:
    """What one library run returned: binaries of the incumbent (None if none), the dual
    bound on J_model (+inf if none), nodes used, whether it proved optimality (to the
    gap tolerance), hit the node limit, hit the time limit or proved infeasibility,
    and the library's status text."""

    y: np.ndarray | None
    bound: float
    nodes: int
    optimal: bool
    node_limit: bool
    timed_out: bool
    infeasible: bool
    status: str


class MilpEngine(ABC):
    """One library's handle on the program of a :class:`MilpFormulation` (with its cuts so far)."""

    def __init__(self, form: MilpFormulation, options) -> None:
        self.form = form
        self.options = options

    @abstractmethod
    def add_cuts(self, start: int) -> None:
        """Append the tangent rows ``start ..`` of the formulation to the program."""

    @abstractmethod
    def run(self, warm_cols: np.ndarray | None, time_left: float,
            tracer: RoundTracer | None = None) -> RoundResult:
        """Solve the program from MIP start ``warm_cols`` within ``time_left`` s (inf: no
        limit), telling ``tracer`` (if any) the library's incumbents and dual bounds."""

    def lp_bound(self, time_left: float) -> float:
        """An upper bound on J_model from the LP relaxation alone (+inf if not available)."""
        return np.inf


@dataclass
class _Incumbent:
    j: float
    y: np.ndarray | None


def _start(problem: SupervisorProblem, model: TimeExpandedModel, start: Paths,
           ctx: SearchContext) -> _Incumbent:
    """The MIP start of ``start`` (None if the model does not hold it)."""
    j = evaluate(problem, start).objective
    try:
        return _Incumbent(j, model.encode(start))
    except ValueError as exc:
        ctx.note(f"start not in the model: {exc}")
        return _Incumbent(j, None)


def solve_tangent_milp(problem: SupervisorProblem, ctx: SearchContext,
                       engine_cls: type[MilpEngine], start: Paths) -> SearchOutcome:
    """The MILP rounds of the module docstring, started from ``start`` (feasible paths)."""
    opt = ctx.options
    model = TimeExpandedModel(problem, sensing_cutoff=opt.sensing_cutoff)
    form = MilpFormulation(model, tangent_tol=opt.tangent_tol, refine_tol=opt.refine_tol,
                           flow=opt.flow, cuts=opt.cuts, chain_cutoff=opt.chain_cutoff)
    inc = _start(problem, model, start, ctx)
    engine = engine_cls(form, opt)
    tracer = RoundTracer(problem, model, ctx, inc.j, record=opt.trace)
    bound = np.inf
    tracer.mark("start", inc.j, bound, 0)
    lp_first = opt.lp_bound_first if opt.lp_bound_first is not None else ctx.deadline is not None
    if lp_first:
        lp = engine.lp_bound(ctx.time_left())
        if np.isfinite(lp):
            bound = lp + model.truncation_error
            tracer.mark("lp", inc.j, bound, 0)
    candidates: list[Paths] = []
    rounds = nodes = 0
    exhausted = timed_out = False
    status_text = ""
    n_cut_start = form.n_cuts
    for rnd in range(opt.refine_rounds + 1):
        if ctx.out_of_time():
            timed_out = True
            break
        if rnd > 0:
            engine.add_cuts(n_cut_start)
        n_cut_start = form.n_cuts
        tracer.start_round(rnd, nodes)
        res = engine.run(form.columns(inc.y) if inc.y is not None else None, ctx.time_left(),
                         tracer)
        tracer.check()
        rounds += 1
        nodes += res.nodes
        status_text = res.status
        if np.isfinite(res.bound):
            bound = min(bound, res.bound + model.truncation_error)
        if res.infeasible:
            ctx.note("the MILP was reported infeasible (the stay paths are feasible)")
            break
        if res.y is not None:
            _take(problem, model, res.y, rnd, inc, candidates, ctx)
        tracer.mark(f"round {rnd} end", inc.j, bound, nodes)
        if res.timed_out or res.node_limit:
            timed_out, exhausted = res.timed_out, res.node_limit
            break
        if res.y is None or not res.optimal or relative_gap(bound, inc.j) <= opt.gap_tol:
            break
        if form.refine(res.y) == 0:
            break  # the model is exact at the incumbent
    else:
        exhausted = True  # every refinement round used
    if tracer.best is not None and tracer.value > inc.j:
        candidates.append(tracer.best)  # an incumbent the library ranked below its final one
    info = {"rounds": rounds, "nodes": nodes, "model_size": model.size(), "milp_size": form.size(),
            "truncation_error": model.truncation_error, "tangent_max_error": form.max_error,
            "backend_status": status_text}
    return SearchOutcome(candidates=candidates, bound=float(bound) if np.isfinite(bound) else None,
                         work=nodes, iterations=rounds, budget_exhausted=exhausted,
                         timed_out=timed_out, info=info)


def _take(problem: SupervisorProblem, model: TimeExpandedModel, y: np.ndarray, rnd: int,
          inc: _Incumbent, candidates: list[Paths], ctx: SearchContext) -> None:
    """Decode a round's incumbent; keep it as a candidate and as the next MIP start if better."""
    paths = tuple(model.decode(y))
    ev = evaluate(problem, paths)
    if not ev.feasible:
        ctx.note(f"round {rnd}: MILP point infeasible for the evaluator: "
                 f"{'; '.join(ev.violations)}")
        return
    candidates.append(paths)
    if ev.objective > inc.j:
        inc.j, inc.y = ev.objective, model.encode(paths)
