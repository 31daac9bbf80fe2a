"""The tangent-cut MILP in HiGHS (highspy): matrices passed directly, deterministic settings.

One thread and ``random_seed = seed`` by default, no time limit unless the caller
has a deadline, and ``mip_max_nodes = node_limit``: with these HiGHS does the
same work on every machine.  ``sub_mips`` switches HiGHS's sub-MIP heuristics
(RINS, RENS, root reduced cost; the most expensive part of the root node on
supervisor problems) on or off.  A tracer sees every improving solution
(``cbMipImprovingSolution``) and the dual bound whenever HiGHS checks its limits
(``cbMipInterrupt``; it never interrupts).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from pydantic import Field
from saropt.formulations.milp import MilpFormulation
from saropt.solvers.base import SolverError
from saropt.solvers.interrupt import run_highs
from saropt.solvers.quiet import quiet_stdout
from saropt.solvers.milp_trace import RoundTracer
from saropt.solvers.tangent_milp import MilpEngine, MilpParameters, RoundResult

__all__ = ["HIGHS_FAILURES", "HighsEngine", "HighsParameters", "new_highs"]

# the exceptions highspy raises for a failed call
HIGHS_FAILURES = ("highspy:HighsError",)

# HiGHS's heuristics that solve sub-MIPs
_SUB_MIPS = ("mip_heuristic_run_rins", "mip_heuristic_run_rens",
             "mip_heuristic_run_root_reduced_cost")


class HighsParameters(MilpParameters):
    """:class:`MilpParameters` plus HiGHS's own settings.

    - ``lp_solver``: HiGHS ``mip_lp_solver`` ("ipm", "simplex", "choose");
    - ``sub_mips``: run HiGHS's sub-MIP heuristics (RINS, RENS, root reduced cost).
    """

    lp_solver: Literal["ipm", "simplex", "choose"] = Field(
        "ipm", description="HiGHS's mip_lp_solver: the LP method of the MIP's nodes")
    sub_mips: bool = Field(
        True, description="run HiGHS's sub-MIP heuristics (RINS, RENS, root reduced cost)")


def new_highs(verbose: bool):
    """A ``highspy.Highs`` instance; its banner (printed on stdout by the constructor,
    whatever ``output_flag`` says) is discarded unless ``verbose``."""
    import highspy

    with quiet_stdout(not verbose):
        h = highspy.Highs()
    if not verbose:
        h.setOptionValue("output_flag", False)
    return h


def _set(h, key: str, value: Any) -> None:
    import highspy

    if h.setOptionValue(key, value) == highspy.HighsStatus.kError:
        raise SolverError(f"HiGHS rejected option {key}={value!r}")


class HighsEngine(MilpEngine):
    """A HiGHS model of the formulation (see the module docstring)."""

    def __init__(self, form: MilpFormulation, options) -> None:
        super().__init__(form, options)
        self.h = self._model(relax=False)

    def _model(self, relax: bool):
        import highspy

        opt, form = self.options, self.form
        h = new_highs(bool(opt.verbose))
        _set(h, "threads", int(opt.threads))
        _set(h, "random_seed", int(opt.seed))
        _set(h, "presolve", "on" if opt.presolve else "off")
        _set(h, "mip_rel_gap", float(opt.gap_tol))
        _set(h, "mip_lp_solver", str(opt.lp_solver))
        _set(h, "mip_max_nodes", int(opt.node_limit))
        for heuristic in _SUB_MIPS:
            _set(h, heuristic, bool(opt.sub_mips))
        for key, value in opt.backend_options.items():
            _set(h, key, value)
        a = form.A.tocsc()
        a.sort_indices()
        inf = highspy.kHighsInf
        row_lower = np.where(np.isfinite(form.row_lower), form.row_lower, -inf)
        row_upper = np.where(np.isfinite(form.row_upper), form.row_upper, inf)
        status = h.passModel(
            int(form.n_cols), int(a.shape[0]), int(a.nnz), 1, 1, float(form.offset),
            form.cost.astype(float), form.col_lower.astype(float), form.col_upper.astype(float),
            row_lower.astype(float), row_upper.astype(float),
            a.indptr.astype(np.int32), a.indices.astype(np.int32), a.data.astype(float),
            (np.zeros(form.n_cols) if relax else form.integrality).astype(np.int32),
        )
        if status == highspy.HighsStatus.kError:
            raise SolverError("HiGHS rejected the model (passModel)")
        return h

    @staticmethod
    def _time_limit(h, time_left: float) -> None:
        import highspy

        # HiGHS overshoots its limit by up to ~5 % (IPM, sub-MIPs): aim a little lower
        limit = highspy.kHighsInf if not np.isfinite(time_left) else \
            float(max(0.95 * time_left - 0.02, 1e-3))
        _set(h, "time_limit", limit)

    def lp_bound(self, time_left: float) -> float:
        import highspy

        if time_left <= 0.05:
            return np.inf
        h = self._model(relax=True)
        _set(h, "solver", "ipm")
        _set(h, "run_crossover", "off")
        self._time_limit(h, time_left)
        run_highs(h)
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            return np.inf
        return float(-h.getInfo().objective_function_value)

    def add_cuts(self, start: int) -> None:
        import highspy

        mat, lower, upper = self.form.cut_rows(start)
        if mat.shape[0] == 0:
            return
        mat = mat.tocsr()
        mat.sort_indices()
        upper = np.where(np.isfinite(upper), upper, highspy.kHighsInf)
        self.h.addRows(int(mat.shape[0]), lower.astype(float), upper.astype(float), int(mat.nnz),
                       mat.indptr[:-1].astype(np.int32), mat.indices.astype(np.int32),
                       mat.data.astype(float))

    def _watch(self, h, tracer: RoundTracer) -> list:
        """Subscribe ``tracer`` to ``h``'s MIP callbacks; the (callback, function) pairs."""
        n_y = self.form.n_y

        def improving(event) -> None:
            tracer.solution(np.asarray(event.data_out.mip_solution, dtype=float)[:n_y])

        def interrupt(event) -> None:
            out = event.data_out
            dual = float(out.mip_dual_bound)
            tracer.dual(-dual if np.isfinite(dual) and abs(dual) < 1e30 else np.inf,
                        int(out.mip_node_count))

        pairs = [(h.cbMipImprovingSolution, improving), (h.cbMipInterrupt, interrupt)]
        for cb, fn in pairs:
            cb += fn
        return pairs

    def run(self, warm_cols: np.ndarray | None, time_left: float,
            tracer: RoundTracer | None = None) -> RoundResult:
        import highspy

        h = self.h
        self._time_limit(h, time_left)
        if warm_cols is not None:
            sol = highspy.HighsSolution()
            sol.col_value = list(map(float, warm_cols))
            h.setSolution(sol)
        watched = self._watch(h, tracer) if tracer is not None else []
        try:
            run_highs(h)
        finally:
            for cb, fn in watched:
                cb -= fn
        ms = h.getModelStatus()
        info = h.getInfo()
        st = highspy.HighsModelStatus
        y = None
        if info.primal_solution_status == 2:  # kSolutionStatusFeasible
            col = np.asarray(h.getSolution().col_value, dtype=float)
            y = np.round(col[: self.form.n_y])
        dual = info.mip_dual_bound
        bound = -dual if np.isfinite(dual) and abs(dual) < 1e30 else np.inf
        return RoundResult(
            y=y, bound=float(bound), nodes=int(max(info.mip_node_count, 0)),
            optimal=ms == st.kOptimal, node_limit=ms == st.kSolutionLimit,
            timed_out=ms == st.kTimeLimit, infeasible=ms == st.kInfeasible,
            status=h.modelStatusToString(ms))
