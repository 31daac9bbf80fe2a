"""The master program over path columns solved with tangent refinement (HiGHS, or SCIP).

:func:`solve_master` solves the :class:`~saropt.formulations.path_master.MasterModel`
of a group of robots, adds a tangent at the solution's ``L_q`` on every shared
cell where the program's certainty exceeds the exact one, and solves again,
until the program's dual bound is within ``abs_tol`` of the best exact value
known, the program is exact at its own optimum, or a budget is spent.  Every
round's dual bound is an upper bound on the group's best value (the program
over-estimates J at every binary point), and so is the smallest of them.  Each
solve itself stops once its dual bound is within ``abs_tol`` of its own best
solution (HiGHS's ``mip_abs_gap``, SCIP's ``limits/absgap``): the loop then judges
that solution by its exact value.

Budgets are counted, not timed: ``max_rounds`` solves and ``max_nodes``
branch-and-bound nodes in all (the remaining nodes are each round's node limit);
the opt-in wall clock (``clock``) applies only when it has a deadline.  A HiGHS
rejection or failure is a :class:`~saropt.solvers.paths.failures.HighsFailure`.  HiGHS runs on one thread
with a fixed random seed, so a run is reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from saropt.formulations.path_master import MasterModel
from saropt.solvers.highs_engine import new_highs
from saropt.solvers.interrupt import optimize_scip, run_highs
from saropt.solvers.paths.failures import HighsFailure
from saropt.solvers.paths.work import Clock
from saropt.errors import InternalError

__all__ = ["MASTERS", "MasterOutcome", "solve_master"]

MASTERS = ("highs", "scip")
_EXACT_TOL = 1e-12  # a tangent is added where the program exceeds the exact certainty by more


@dataclass
class MasterOutcome:
    """The best choice found (per robot of the group, None if none beat ``known``), its
    exact ``value``, the smallest dual ``bound``, whether the loop ``finished`` (bound
    within ``abs_tol`` of the best value known), ``rounds`` solved, ``nodes`` used,
    and the ``trace`` of (nodes, bound) per round."""

    choice: list[int] | None
    value: float
    bound: float
    finished: bool
    rounds: int
    nodes: int
    tangents: int
    trace: list[tuple[int, float]] = field(default_factory=list)


def _initial_tangents(model: MasterModel, incumbent: np.ndarray | None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Tangent points (cell, t) to start from: 0, the cell's lower end, their midpoint
    and the incumbent's L_q."""
    m = model.n_cells
    cells = [np.arange(m), np.arange(m), np.arange(m)]
    pts = [np.zeros(m), model.l_lower, 0.5 * model.l_lower]
    if incumbent is not None:
        cells.append(np.arange(m))
        pts.append(model.log_sums(incumbent))
    c, t = np.concatenate(cells), np.concatenate(pts)
    key = np.unique(np.stack([c, np.round(t, 12)], axis=1), axis=0, return_index=True)[1]
    return c[np.sort(key)], t[np.sort(key)]


class _HighsMaster:
    """The program in HiGHS (minimising minus the objective)."""

    def __init__(self, model: MasterModel, rows, seed: int, threads: int,
                 abs_gap: float = 0.0) -> None:
        import highspy

        self.hs = highspy
        h = new_highs(verbose=False)
        h.setOptionValue("threads", int(threads))
        h.setOptionValue("random_seed", int(seed))
        h.setOptionValue("mip_rel_gap", 0.0)
        h.setOptionValue("mip_abs_gap", float(abs_gap))
        a, lo, up = rows
        a = sp.csc_matrix(a)
        a.sort_indices()
        inf = highspy.kHighsInf
        cl, cu = model.bounds()
        status = h.passModel(
            int(model.n_vars), int(a.shape[0]), int(a.nnz), 1, 1, 0.0,
            (-model.objective()).astype(float), cl.astype(float), cu.astype(float),
            np.where(np.isfinite(lo), lo, -inf).astype(float),
            np.where(np.isfinite(up), up, inf).astype(float),
            a.indptr.astype(np.int32), a.indices.astype(np.int32), a.data.astype(float),
            model.integrality())
        if status == highspy.HighsStatus.kError:
            raise HighsFailure("HiGHS rejected the master program")
        self.h = h
        self.cost = -model.objective().astype(float)

    def add_rows(self, rows) -> None:
        a, lo, up = rows
        a = sp.csr_matrix(a)
        a.sort_indices()
        inf = self.hs.kHighsInf
        self.h.addRows(int(a.shape[0]), np.where(np.isfinite(lo), lo, -inf).astype(float),
                       np.where(np.isfinite(up), up, inf).astype(float), int(a.nnz),
                       a.indptr[:-1].astype(np.int32), a.indices.astype(np.int32),
                       a.data.astype(float))

    def solve(self, start: np.ndarray | None, max_nodes: int, time_left: float | None):
        """(x or None, dual bound on the maximised objective, nodes used, optimal)."""
        h = self.h
        h.setOptionValue("mip_max_nodes", int(max(max_nodes, 1)))
        h.setOptionValue("time_limit", float(time_left) if time_left is not None else self.hs.kHighsInf)
        if start is not None:
            sol = self.hs.HighsSolution()
            sol.col_value = list(map(float, start))
            h.setSolution(sol)
        if run_highs(h) == self.hs.HighsStatus.kError:
            raise HighsFailure("HiGHS failed on the master program: "
                               + h.modelStatusToString(h.getModelStatus()))
        info = h.getInfo()
        x = None
        if info.primal_solution_status == 2:
            x = np.asarray(h.getSolution().col_value, dtype=float)
            obj = info.objective_function_value
            if start is not None and abs(self.cost @ x - obj) > 1e-9 * (1.0 + abs(obj)):
                # HiGHS can hand back the start it was given with the objective of another
                # solution; solve again without the start
                nodes = int(info.mip_node_count)
                h.clearSolver()
                x, bound, used, optimal = self.solve(None, max_nodes, time_left)
                return x, bound, used + nodes, optimal
        dual = info.mip_dual_bound
        bound = -dual if np.isfinite(dual) and abs(dual) < 1e30 else np.inf
        optimal = h.getModelStatus() == self.hs.HighsModelStatus.kOptimal
        if optimal and x is not None:
            bound = min(bound, -info.objective_function_value) if np.isfinite(bound) else \
                -info.objective_function_value
        return x, float(bound), int(info.mip_node_count), optimal


class _ScipMaster:
    """The program in SCIP (maximising), rebuilt row by row on each solve's new rows."""

    def __init__(self, model: MasterModel, rows, seed: int, threads: int,
                 abs_gap: float = 0.0) -> None:
        import pyscipopt

        s = pyscipopt.Model("saropt-paths-master")
        s.hideOutput()
        s.setParam("lp/threads", int(threads))
        s.setParam("randomization/randomseedshift", int(seed))
        s.setParam("limits/gap", 0.0)
        s.setParam("limits/absgap", float(abs_gap))
        cl, cu = model.bounds()
        obj = model.objective()
        integ = model.integrality()
        self.vars = [s.addVar(name=f"v{k}", vtype="B" if integ[k] else "C", lb=float(cl[k]),
                              ub=float(cu[k]), obj=float(obj[k])) for k in range(model.n_vars)]
        s.setMaximize()
        self.s = s
        self._add(rows)

    def _add(self, rows) -> None:
        from pyscipopt.scip import Expr, ExprCons, Term

        a, lo, up = rows
        a = sp.csr_matrix(a)
        ind, dat, ptr = a.indices.tolist(), a.data.tolist(), a.indptr.tolist()
        for r in range(a.shape[0]):
            expr = Expr({Term(self.vars[c]): v for c, v in zip(ind[ptr[r]:ptr[r + 1]],
                                                               dat[ptr[r]:ptr[r + 1]])})
            self.s.addCons(ExprCons(expr, lhs=float(lo[r]) if np.isfinite(lo[r]) else None,
                                    rhs=float(up[r]) if np.isfinite(up[r]) else None))

    def add_rows(self, rows) -> None:
        self.s.freeTransform()
        self._add(rows)

    def solve(self, start: np.ndarray | None, max_nodes: int, time_left: float | None):
        s = self.s
        s.setParam("limits/nodes", int(max(max_nodes, 1)))
        s.setParam("limits/time", float(time_left) if time_left is not None else 1e20)
        if start is not None:
            sol = s.createSol()
            for var, val in zip(self.vars, start.tolist()):
                s.setSolVal(sol, var, val)
            s.addSol(sol, free=True)
        optimize_scip(s)
        x = None
        if s.getNSols() > 0:
            best = s.getBestSol()
            x = np.array([s.getSolVal(best, v) for v in self.vars])
        dual = s.getDualbound()
        bound = dual if abs(dual) < 1e19 else np.inf
        return x, float(bound), int(s.getNNodes()), s.getStatus() == "optimal"


def solve_master(model: MasterModel, incumbent: np.ndarray | None, known: float,
                 abs_tol: float = 0.0, max_rounds: int = 50, max_nodes: int = 100_000,
                 clock: Clock | None = None, master: str = "highs", seed: int = 0,
                 threads: int = 1, on_round=None) -> MasterOutcome:
    """Solve the master program of one group (see the module docstring).

    ``incumbent``: flat column ids of a known choice (warm start and first tangents),
    ``known`` the best exact value known for the group.
    """
    if master not in MASTERS:
        raise InternalError(f"unknown master {master!r}; known: {', '.join(MASTERS)}")
    tangents = _initial_tangents(model, incumbent)
    a, lo, up = model.base_rows()
    ta, tlo, tup = model.tangent_rows(*tangents)
    rows = (sp.vstack([a, ta], format="csr"), np.concatenate([lo, tlo]), np.concatenate([up, tup]))
    cls = _HighsMaster if master == "highs" else _ScipMaster
    solver = cls(model, rows, seed, threads, abs_gap=abs_tol)
    best_v, best_flat = -np.inf, None
    bound = np.inf
    nodes = rounds = 0
    finished = False
    trace: list[tuple[int, float]] = []
    start = model.point(incumbent) if incumbent is not None else None
    t_cells, t_pts = [tangents[0]], [tangents[1]]
    while rounds < max_rounds and nodes < max_nodes:
        left = None
        if clock is not None and clock.deadline is not None:
            left = clock.time_left()
            if left <= 0:
                break
        x, b, used, optimal = solver.solve(start, max_nodes - nodes, left)
        rounds += 1
        nodes += max(used, 1)
        bound = min(bound, b)
        flat = None
        if x is not None:
            flat = np.array([np.flatnonzero(model.col_robot == k)[
                int(np.argmax(x[np.flatnonzero(model.col_robot == k)]))]
                for k in range(len(model.robots))])
            v = model.exact_value(flat)
            if v > best_v:
                best_v, best_flat = v, flat
        trace.append((nodes, bound))
        if on_round is not None:
            on_round(nodes, bound)
        if bound <= max(known, best_v) + abs_tol:
            finished = True
            break
        if flat is None or not optimal:
            break
        # tangents at the program's optimum where it over-estimates the certainty
        logsum = model.log_sums(flat)
        u = x[model.n_columns + model.n_cells:]
        over = np.flatnonzero(u - (-np.expm1(logsum)) > _EXACT_TOL)
        if not over.size:
            finished = True  # exact at its own optimum: the bound is attained
            break
        new = model.tangent_rows(over, logsum[over])
        solver.add_rows(new)
        t_cells.append(over)
        t_pts.append(logsum[over])
        start = model.point(best_flat) if best_flat is not None else None
    choice = None
    if best_flat is not None and best_v > known:
        choice = [int(model.col_index[c]) for c in best_flat]
    return MasterOutcome(choice, best_v, bound, finished, rounds, nodes,
                         int(sum(len(c) for c in t_cells)), trace)
