"""The supervisory MILP (tangent cuts of exp) solved by HiGHS, with iterative cut refinement.

:class:`TangentMilpSolver` holds what every MILP backend shares: build the
:class:`~saropt.formulations.milp.MilpFormulation`, warm-start, solve, refine the
tangent cuts at the incumbent, re-solve, and score the result with the exact
evaluator.  :class:`HighsMilpSolver` is the HiGHS backend ("milp"); the SCIP one
("scip") lives in :mod:`saropt.solvers.milp_scip`.

Result contract: ``paths`` decoded from the best MILP incumbent, or the warm start
if that is better by the exact J (or the MILP gives nothing usable); ``objective``
is the evaluator's exact J; ``bound`` the smallest MILP dual bound over the rounds
plus the model's truncation error -- a valid upper bound on the true optimum of J
(None when no round got as far as a bound).  Status OPTIMAL when the refinement
converged and the last round was solved to ``mip_rel_gap``, or when the exact gap
``(bound - J) / |bound|`` is within ``mip_rel_gap``; TIME_LIMIT when the time
budget (model building included) ran out; FAILED (never an exception) when the
backend breaks or nothing feasible is known; the message then says why.

Defaults, chosen on default-like problems (benchmarks/bench_milp.py, HiGHS 1.16,
one thread): arc flows + chain cuts (the LP bound drops from 14 % to 1.5 % above
the optimum; see :mod:`saropt.formulations.milp`), tangent tolerance 5e-3,
presolve off (on gave slightly weaker bounds in the time limit), the interior-point
method for the root LP (``mip_lp_solver="ipm"``: 0.6-1 s at H = 6 and 1.5-2.7 s
at H = 8, against 1.1-1.6 s and 5-11 s with dual simplex), ``mip_rel_gap = 1e-3``,
up to 4 refinement rounds, and ``lp_bound_first``: the LP relaxation is solved
alone before the MILP so a bound exists when the time limit stops the MILP ahead
of its own root LP.  Tried and not kept: switching off HiGHS's RINS/RENS
sub-MIPs or all heuristics (not faster to optimality), coarser tangents or
chain cut-off 1e-2 for speed (the LP is barely faster, the bound weaker).

Measured (5 problems per horizon, beam-search warm start, medians): the MILP does
not beat a good warm start within 5 s; within 1 s it rarely has any bound (the
root LP alone takes about that long); at 5 s the certified gap is ~1.7 % at H = 6
and ~3 % at H = 8; proven optimal (gap 1e-3) after 25-95 s at H = 6,
some problems not within 150 s.  So "milp"
is the certifier, not the finder, in a 1 s supervisor budget.
"""

from __future__ import annotations

import os
import sys
import time
from abc import abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np
from saropt.formulations.evaluator import evaluate
from saropt.formulations.milp import MilpFormulation
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.time_expanded import TimeExpandedModel
from saropt.solvers.base import Solver, SolveResult, SolveStatus

__all__ = ["HighsMilpSolver", "MilpOptions", "RoundResult", "TangentMilpSolver"]

# time kept back for decoding and scoring after the backend returns
_RESERVE_S = 0.01


@dataclass(frozen=True)
class MilpOptions:
    """Options of the MILP backends (unknown names are an error).

    - ``mip_rel_gap``: relative gap at which a round stops;
    - ``refine_rounds``: re-solves after the first, each with tangents added at the
      incumbent (0: no refinement);
    - ``tangent_tol``, ``refine_tol``: see :mod:`saropt.formulations.milp`;
    - ``sensing_cutoff``: see :mod:`saropt.formulations.time_expanded`;
    - ``presolve``: run the backend's presolve;
    - ``lp_solver``: HiGHS ``mip_lp_solver`` ("ipm", "simplex", "choose"); SCIP ignores it;
    - ``threads``: 1 keeps runs reproducible and fair;
    - ``verbose``: the backend's log on stdout;
    - ``lp_bound_first``: solve the LP relaxation alone first (HiGHS IPM, no
      crossover), so that a bound exists even when the time limit stops the MILP
      before its own root LP (costs one LP solve; SCIP ignores it);
    - ``presearch``: fraction of the time limit first given to the iterated local
      search (``saropt.solvers.local_search``) on the exact evaluator, whose paths
      replace the warm start when better: heuristics find, the MILP certifies.
      0 gives the pure MILP.  Within a 1 s budget the MILP rarely
      finishes its root LP, so the default 0.5 is what makes "milp" a useful
      supervisor backend at the paper's time scale; ``info["source"]`` says which
      part found the returned paths; ``presearch_max_s`` caps that share in seconds;
    - ``backend_options``: extra ``(name, value)`` pairs passed to the backend verbatim
      (HiGHS ``setOptionValue`` / SCIP ``setParam``), set last.
    """

    mip_rel_gap: float = 1e-3
    refine_rounds: int = 4
    tangent_tol: float = 5e-3
    refine_tol: float = 1e-5
    sensing_cutoff: float = 1e-9
    flow: bool = True
    cuts: str = "chain"
    chain_cutoff: float = 1e-3
    presolve: bool = False
    lp_solver: str = "ipm"
    threads: int = 1
    verbose: bool = False
    lp_bound_first: bool = True
    presearch: float = 0.5
    presearch_max_s: float = 0.5
    backend_options: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def from_dict(cls, options: dict[str, Any]) -> MilpOptions:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise ValueError(f"unknown MILP option(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        opts = dict(options)
        if "backend_options" in opts:
            raw = opts["backend_options"]
            items = raw.items() if isinstance(raw, dict) else raw
            opts["backend_options"] = tuple((str(k), v) for k, v in items)
        return cls(**opts)


@dataclass(frozen=True)
class RoundResult:
    """What one backend run returned: binaries of the incumbent (None if none), the
    dual bound on J_model (+inf if none), whether it proved optimality, hit the
    time limit, or proved infeasibility, and the backend's status text."""

    y: np.ndarray | None
    bound: float
    optimal: bool
    timed_out: bool
    infeasible: bool
    status: str


class TangentMilpSolver(Solver):
    """Shared driver of the tangent-cut MILP backends (see the module docstring)."""

    gives_bound: ClassVar[bool] = True
    exact: ClassVar[bool] = True
    anytime: ClassVar[bool] = True
    supports_chance: ClassVar[bool] = True

    def __init__(self, **options) -> None:
        super().__init__(**options)
        self.settings = MilpOptions.from_dict(self.options)

    # --- backend hooks ---------------------------------------------------------
    @abstractmethod
    def _open(self, form: MilpFormulation) -> Any:
        """A backend handle holding the program of ``form`` (with its current cuts)."""

    @abstractmethod
    def _add_cuts(self, handle: Any, form: MilpFormulation, start: int) -> None:
        """Append the tangent rows ``start ..`` of ``form`` to the handle's program."""

    def _lp_bound(self, form: MilpFormulation, time_left: float) -> float:
        """An upper bound on J_model from the LP relaxation alone (+inf if not available)."""
        return np.inf

    @abstractmethod
    def _run(self, handle: Any, form: MilpFormulation, warm_cols: np.ndarray | None,
             time_left: float) -> RoundResult:
        """Solve the handle's program within ``time_left`` seconds."""

    # --- driver ------------------------------------------------------------------
    def _failed(self, problem: SupervisorProblem, warm_start: Sequence[np.ndarray] | None,
                t0: float, exc: Exception) -> SolveResult:
        """FAILED, carrying the warm start and its exact J (the caller keeps it in force)."""
        warm = _as_paths(warm_start)
        j_warm = -np.inf
        if warm is not None:
            try:
                j_warm = evaluate(problem, warm).objective
            except (ValueError, IndexError):
                j_warm = -np.inf
        return SolveResult(
            status=SolveStatus.FAILED, paths=warm or (), objective=float(j_warm),
            wall_time_s=time.perf_counter() - t0, solver=self.name,
            message=f"{type(exc).__name__}: {exc}",
        )

    def _solve(self, problem: SupervisorProblem, warm_start: Sequence[np.ndarray] | None,
               limit: float, t0: float) -> SolveResult:
        """Solve the MILP (see the module docstring)."""
        opt = self.settings
        warm = _as_paths(warm_start)

        def elapsed() -> float:
            return time.perf_counter() - t0

        model = TimeExpandedModel(problem, sensing_cutoff=opt.sensing_cutoff)
        form = MilpFormulation(model, tangent_tol=opt.tangent_tol, refine_tol=opt.refine_tol,
                               flow=opt.flow, cuts=opt.cuts, chain_cutoff=opt.chain_cutoff)
        notes: list[str] = []

        best_paths: tuple[np.ndarray, ...] | None = None
        best_j = -np.inf
        best_y: np.ndarray | None = None
        source = "none"
        if warm is not None:
            ev = evaluate(problem, warm)
            if ev.feasible:
                best_paths, best_j, source = warm, ev.objective, "warm_start"
                try:
                    best_y = model.encode(warm)
                except ValueError as exc:
                    notes.append(f"warm start not in the model: {exc}")
            else:
                notes.append("warm start infeasible: " + "; ".join(ev.violations))
        j_warm = best_j
        if opt.presearch > 0:
            from saropt.solvers.local_search import IteratedLocalSearchSolver

            pre = IteratedLocalSearchSolver().solve(problem, warm_start=best_paths,
                                                    time_limit_s=min(opt.presearch * limit,
                                                                     opt.presearch_max_s))
            if pre.status.has_solution and pre.objective > best_j + 1e-12:
                ev = evaluate(problem, pre.paths)
                if ev.feasible:
                    best_paths, best_j, source = tuple(pre.paths), ev.objective, "presearch"
                    best_y = model.encode(best_paths)
        info_presearch = best_j

        bound = np.inf
        if opt.lp_bound_first:
            lp = self._lp_bound(form, limit - elapsed() - _RESERVE_S)
            if np.isfinite(lp):
                bound = lp + model.truncation_error
        handle = self._open(form)
        rounds = 0
        timed_out = converged = last_optimal = infeasible = False
        n_cut_start = form.n_cuts
        milp_best = -np.inf
        status_text = ""
        for rnd in range(opt.refine_rounds + 1):
            time_left = limit - elapsed() - _RESERVE_S
            if time_left <= 0:
                timed_out = True
                break
            if rnd > 0:
                self._add_cuts(handle, form, n_cut_start)
            n_cut_start = form.n_cuts
            warm_cols = form.columns(best_y) if best_y is not None else None
            res = self._run(handle, form, warm_cols, time_left)
            rounds += 1
            status_text = res.status
            if np.isfinite(res.bound):
                bound = min(bound, res.bound + model.truncation_error)
            if res.infeasible:
                infeasible = True
                break
            last_optimal = res.optimal
            if res.y is not None:
                paths = tuple(model.decode(res.y))
                ev = evaluate(problem, paths)
                if ev.feasible:
                    milp_best = max(milp_best, ev.objective)
                    if ev.objective > best_j:
                        best_paths, best_j, source = paths, ev.objective, "milp"
                        best_y = model.encode(paths)
                else:
                    notes.append(f"round {rnd}: MILP point infeasible for the evaluator: "
                                 + "; ".join(ev.violations))
            if res.timed_out:
                timed_out = True
                break
            if res.y is None or not res.optimal:
                break
            if _gap(bound, best_j) <= opt.mip_rel_gap:
                converged = True  # certified on the exact J: no refinement needed
                break
            if form.refine(res.y) == 0:
                converged = True  # the model is exact at the MILP optimum
                break

        wall = elapsed()
        info = {
            "rounds": rounds,
            "model_size": model.size(),
            "milp_size": form.size(),
            "truncation_error": model.truncation_error,
            "tangent_max_error": form.max_error,
            "warm_objective": j_warm,
            "presearch_objective": info_presearch,
            "milp_objective": milp_best,
            "source": source,
            "backend_status": status_text,
        }
        if best_paths is None:
            status = SolveStatus.INFEASIBLE if infeasible else SolveStatus.FAILED
            return SolveResult(status=status, paths=(), objective=-np.inf,
                               bound=None if not np.isfinite(bound) else float(bound),
                               wall_time_s=wall, iterations=rounds, solver=self.name,
                               message="; ".join(notes + [f"no feasible point ({status_text})"]),
                               info=info)
        if infeasible:
            notes.append("the MILP was reported infeasible although a feasible warm start exists")
        out_bound: float | None = float(bound) if np.isfinite(bound) else None
        if out_bound is not None and out_bound < best_j:
            info["raw_bound"] = out_bound
            out_bound = best_j  # solver tolerances; the exact J is attained
        gap = None if out_bound is None else _gap(out_bound, best_j)
        if timed_out:
            status = SolveStatus.TIME_LIMIT
        elif (converged and last_optimal) or (gap is not None and gap <= opt.mip_rel_gap):
            status = SolveStatus.OPTIMAL
        else:
            status = SolveStatus.FEASIBLE
        return SolveResult(status=status, paths=best_paths, objective=float(best_j),
                           bound=out_bound, wall_time_s=wall, iterations=rounds,
                           solver=self.name, message="; ".join(notes), info=info)


def _as_paths(paths: Sequence[np.ndarray] | None) -> tuple[np.ndarray, ...] | None:
    return None if paths is None else tuple(np.asarray(p, dtype=int).reshape(-1, 2) for p in paths)


def _gap(bound: float, objective: float) -> float:
    """(bound - objective) / |bound|, inf without a finite bound or objective."""
    if not (np.isfinite(bound) and np.isfinite(objective)):
        return np.inf
    return (bound - objective) / max(abs(bound), 1e-9)


def _new_highs(verbose: bool):
    """A ``highspy.Highs`` instance; its banner (printed on stdout by the constructor
    in HiGHS 1.16, whatever ``output_flag`` says) is swallowed unless ``verbose``."""
    import highspy

    if verbose:
        return highspy.Highs()
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    h.setOptionValue("output_flag", False)
    return h


class HighsMilpSolver(TangentMilpSolver):
    """The supervisory MILP in HiGHS (highspy), matrices passed directly."""

    name: ClassVar[str] = "milp"
    description: ClassVar[str] = "time-expanded MILP with tangent cuts of exp, HiGHS"
    requires: ClassVar[tuple[str, ...]] = ("highspy",)

    def _lp_bound(self, form: MilpFormulation, time_left: float) -> float:
        import highspy

        if time_left <= 0.05:
            return np.inf
        h = self._open(form, relax=True)
        h.setOptionValue("solver", "ipm")
        h.setOptionValue("run_crossover", "off")
        h.setOptionValue("time_limit", float(max(0.95 * time_left - 0.02, 1e-3)))
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            return np.inf
        return float(-h.getInfo().objective_function_value)

    def _open(self, form: MilpFormulation, relax: bool = False) -> Any:
        import highspy

        opt = self.settings
        h = _new_highs(bool(opt.verbose))
        h.setOptionValue("threads", int(opt.threads))
        h.setOptionValue("presolve", "on" if opt.presolve else "off")
        h.setOptionValue("mip_rel_gap", float(opt.mip_rel_gap))
        h.setOptionValue("mip_lp_solver", str(opt.lp_solver))
        for key, value in opt.backend_options:
            if h.setOptionValue(key, value) == highspy.HighsStatus.kError:
                raise ValueError(f"HiGHS rejected option {key}={value!r}")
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
            raise RuntimeError("HiGHS rejected the model (passModel)")
        return h

    def _add_cuts(self, handle: Any, form: MilpFormulation, start: int) -> None:
        import highspy

        mat, lower, upper = form.cut_rows(start)
        if mat.shape[0] == 0:
            return
        mat = mat.tocsr()
        mat.sort_indices()
        upper = np.where(np.isfinite(upper), upper, highspy.kHighsInf)
        handle.addRows(int(mat.shape[0]), lower.astype(float), upper.astype(float), int(mat.nnz),
                       mat.indptr[:-1].astype(np.int32), mat.indices.astype(np.int32),
                       mat.data.astype(float))

    def _run(self, handle: Any, form: MilpFormulation, warm_cols: np.ndarray | None,
             time_left: float) -> RoundResult:
        import highspy

        # HiGHS overshoots its limit by up to ~5 % (IPM, sub-MIPs): aim a little lower
        handle.setOptionValue("time_limit", float(max(0.95 * time_left - 0.02, 1e-3)))
        if warm_cols is not None:
            sol = highspy.HighsSolution()
            sol.col_value = list(map(float, warm_cols))
            handle.setSolution(sol)
        handle.run()
        ms = handle.getModelStatus()
        info = handle.getInfo()
        st = highspy.HighsModelStatus
        y = None
        if info.primal_solution_status == 2:  # kSolutionStatusFeasible
            col = np.asarray(handle.getSolution().col_value, dtype=float)
            y = np.round(col[: form.n_y])
        dual = info.mip_dual_bound
        bound = -dual if np.isfinite(dual) and abs(dual) < 1e30 else np.inf
        return RoundResult(
            y=y, bound=float(bound), optimal=ms == st.kOptimal,
            timed_out=ms == st.kTimeLimit, infeasible=ms == st.kInfeasible,
            status=handle.modelStatusToString(ms),
        )
