"""The "paths" backend: the supervisor's program solved exactly over path columns, with a proof.

:func:`certify` is the whole algorithm, as a plain function; :class:`PathsSolver`
is the backend wrapped around it.  Steps (:mod:`~saropt.formulations.path_enum`,
:mod:`~saropt.formulations.path_set`, :mod:`~saropt.formulations.path_master`):

1. the warm start (repaired; the stay paths without one) is the first incumbent;
2. per robot, the ``pool`` best paths by stand-alone value a_i, by branch and
   bound (this gives max a_i, exactly unless the work budget stops it);
3. the robots fall into *groups* that cannot interact (no cell both can sense
   with z > 0, no victim both can claim): J is C plus a sum over groups, and each
   group is solved on its own.  A lone robot takes its best path.  In a group:
   coordinate ascent over the pools and the incumbent, then best responses over
   *all* paths of one robot at a time (:func:`best_response_ascent`), improve the
   incumbent; each robot's paths that pass the fixing test against it are
   enumerated (prefix branch and bound); paths are dropped whose value plus a
   bound on the other robots' best responses to them cannot beat the incumbent
   (:func:`~saropt.formulations.path_set.response_bounds`, and for three or more
   robots the star relaxation with exact pairwise best responses,
   :func:`~saropt.formulations.path_set.best_responses`); then two robots:
   best-first pair search (:mod:`~saropt.solvers.path_pairs`); three or more: the
   master program in HiGHS, or SCIP, refined with tangents
   (:mod:`~saropt.solvers.path_cuts`), when at most ``max_master_columns``
   columns are left;
4. the best paths are scored by the evaluator, and the bound is C plus the
   groups' bounds.  Each group's bound is the largest of: the search's bound over
   the enumerated columns, the value the fixing test was run against (every
   dropped path is in a solution worth less), and, where the work budget cut an
   enumeration short, what the unexplored prefixes could reach.

Anytime: ``stats["trace"]`` records the best value and the bound after every
stage, band and round.  Gap tolerance: a group is done when its bound is within
``tau`` of its best value, with ``tau = 0.99 * gap_tol * |J_incumbent|`` shared
equally by the groups with two or more robots (the fixing test also drops paths
that cannot beat the incumbent by ``tau``), so the final gap is within
``gap_tol`` when every group finishes.

Budgets are counted work: ``max_prefixes`` per enumeration, ``max_pairs`` per
pair search, ``max_response_pairs`` per group's star relaxation, ``max_rounds``,
``max_master_nodes`` and ``max_master_columns`` per master; with the default
options the result depends on the problem alone (BLAS on one thread, HiGHS on
one thread with a fixed seed).  A wall-clock limit applies only with the option
``time_limit_s`` (or a ``deadline``); it is checked between enumeration levels,
best responses, pair bands, master rounds and stages, so one long step can run
past it.  The ``time_limit_s`` argument of :meth:`Solver.solve` is not used.

A bound below the evaluator's J of the returned paths by more than 1e-7
(relative) would be a wrong proof: :func:`certify` raises :class:`BoundBelowObjective`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, ValidationError
from saropt.formulations.evaluator import evaluate, predicted_uncertainty
from saropt.formulations.path_claims import ClaimRule, claim_rule, masks_disjoint
from saropt.formulations.path_enum import (
    RobotFrame,
    RobotPaths,
    columns_of,
    concat_columns,
    enumerate_paths,
    robot_frame,
)
from saropt.formulations.path_lagrange import reduced_cost_keep
from saropt.formulations.path_master import build_master
from saropt.formulations.path_set import (
    FIX_TOL,
    best_responses,
    constant_term,
    fixing_threshold,
    joint_value,
    response_bounds,
    shared_cells,
)
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import repair, stay_paths
from saropt.solvers.base import (
    InvalidBound,
    SearchContext,
    SearchOutcome,
    Solver,
    SolverOptions,
)
from saropt.solvers.blas_threads import blas_threads
from saropt.solvers.path_colgen import column_generation
from saropt.solvers.path_cuts import solve_master
from saropt.solvers.path_pairs import best_pair

__all__ = [
    "BOUND_TOL",
    "BoundBelowObjective",
    "CertifiedOutcome",
    "PathsOptions",
    "PathsSolver",
    "certify",
    "coordinate_ascent",
    "interaction_groups",
]

BOUND_TOL = 1e-7  # relative: a bound this far below the evaluator's J is an error


class BoundBelowObjective(InvalidBound):
    """The bound certify computed is below the evaluator's J of its own paths."""


class PathsOptions(SolverOptions):
    """Options of the "paths" backend (an unknown name is an error naming it).

    - ``gap_tol``: relative gap ``(bound - J) / |bound|`` at which the result is
      proven optimal (status OPTIMAL);
    - ``max_prefixes``: work budget of one robot's enumeration, in prefixes generated;
    - ``max_pairs``: work budget of one pair search, in pairs evaluated;
    - ``max_response_pairs``: work budget of the pairwise best responses in the
      fixing test of one group of three or more robots, in pairs evaluated;
    - ``max_response_bounds``: work budget of the response bounds of one group's
      fixing test, in (column, other robot) bounds; past it a column counts the other
      robot's best stand-alone value instead (valid, weaker);
    - ``max_rounds``, ``max_master_nodes``: budget of one master program, in solves
      (cut rounds) and branch-and-bound nodes in all; ``max_master_columns``: the
      largest master built (more columns left after fixing: the group keeps the
      fixing bound, unproven);
    - ``dual_above``, ``max_dual_rounds``: a group of three or more robots with more
      than ``dual_above`` columns left is first bounded by column generation, in at
      most ``max_dual_rounds`` LPs (0: never);
      ``dual_columns``: columns priced into that LP per robot and round;
    - ``pool``: paths per robot kept by the first enumeration (heuristic pool);
    - ``master``: "highs" or "scip" (the cross-check);
    - ``seed``, ``threads``: the master's random seed and threads (BLAS threads too);
    - ``time_limit_s``: wall-clock limit in seconds, None (default) for none.
    """

    max_prefixes: int = Field(20_000_000, ge=1)
    max_pairs: int = Field(100_000_000, ge=1)
    max_response_pairs: int = Field(20_000_000, ge=1)
    max_response_bounds: int = Field(1_000_000, ge=0)
    max_rounds: int = Field(50, ge=1)
    max_master_nodes: int = Field(200_000, ge=1)
    max_master_columns: int = Field(20_000, ge=1)
    dual_above: int = Field(20_000, ge=0)
    max_dual_rounds: int = Field(20, ge=0)
    dual_columns: int = Field(50, ge=1)
    pool: int = Field(16, ge=1)
    master: Literal["highs", "scip"] = "highs"

    @classmethod
    def parse(cls, options: dict | None) -> PathsOptions:
        """Options from a dict; ValueError naming any unknown or invalid option."""
        options = dict(options or {})
        unknown = sorted(set(options) - set(cls.model_fields))
        if unknown:
            raise ValueError(f"unknown option(s) of solver 'paths': {', '.join(unknown)}; "
                             f"known: {', '.join(cls.model_fields)}")
        try:
            return cls(**options)
        except ValidationError as exc:
            first = exc.errors()[0]
            name = ".".join(str(p) for p in first["loc"])
            raise ValueError(f"option {name} of solver 'paths': {first['msg']}") from None


@dataclass(frozen=True)
class CertifiedOutcome:
    """What :func:`certify` proves: ``paths`` (feasible), their evaluator J ``objective``,
    an upper ``bound`` on the optimum, ``proved`` (gap within ``gap_tol``), the
    ``work`` done (counters: prefixes, pairs, master_nodes, master_rounds) and
    ``stats`` (trace, groups, column counts, stop reasons)."""

    paths: tuple[np.ndarray, ...]
    objective: float
    bound: float
    proved: bool
    work: dict
    stats: dict = field(default_factory=dict)

    @property
    def gap(self) -> float:
        """``(bound - objective) / max(|bound|, 1e-9)``, at least 0."""
        return max(0.0, (self.bound - self.objective) / max(abs(self.bound), 1e-9))


def interaction_groups(frames: Sequence[RobotFrame], rule: ClaimRule) -> list[list[int]]:
    """Robots joined when they can sense a common cell with z > 0 or claim a common victim."""
    n = len(frames)
    parent = list(range(n))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(n):
        for j in range(i + 1, n):
            linked = len(shared_cells(frames[i], frames[j])[0]) > 0
            if not linked and rule.n:
                linked = bool((rule.claimable[:, i] & rule.claimable[:, j]).any())
            if linked:
                parent[root(j)] = root(i)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(root(i), []).append(i)
    return sorted(groups.values())


def coordinate_ascent(problem: SupervisorProblem, columns: Sequence[RobotPaths],
                      start: Sequence[int], sweeps: int = 20) -> list[int]:
    """Best responses, one robot at a time, from the feasible choice ``start`` until none improves.

    Robot k's best response maximises ``w1/G g(P) + w2 sum_q z_q g_P(q) prod_{j != k}
    (1 - g_j(q))`` over its columns whose claims are disjoint from the others'.
    """
    lx, ly = problem.shape
    z = problem.z.ravel()
    choice = [int(c) for c in start]
    n = len(columns)
    foot = [c.footprints(np.arange(len(c))) for c in columns]
    on = [c.frame.cell_of >= 0 for c in columns]
    miss = np.ones((n, lx * ly))
    for k in range(n):
        miss[k, columns[k].frame.cell_of[on[k]]] = 1.0 - foot[k][choice[k]][on[k]]
    for _ in range(sweeps):
        changed = False
        for k in range(n):
            fr = columns[k].frame
            ids = fr.cell_of[on[k]]
            others = np.prod(np.delete(miss[:, ids], k, axis=0), axis=0) if n > 1 else 1.0
            gain = foot[k][:, on[k]] @ (z[ids] * others)
            marginal = fr.grade_weight * columns[k].grade + fr.w2 * gain
            ok = np.ones(len(marginal), dtype=bool)
            for j in range(n):
                if j != k:
                    ok &= masks_disjoint(columns[k].claims, columns[j].claims[choice[j]][None, :])
            marginal = np.where(ok, marginal, -np.inf)
            best = int(np.argmax(marginal))
            if marginal[best] > marginal[choice[k]] + 1e-12 * (1.0 + abs(marginal[best])):
                choice[k] = best
                miss[k, ids] = 1.0 - foot[k][best][on[k]]
                changed = True
        if not changed:
            break
    return choice


def best_response_ascent(problem: SupervisorProblem, group: Sequence[int], paths: list[np.ndarray],
                         rule: ClaimRule, frames: Sequence[RobotFrame], sweeps: int = 3,
                         keep: int = 8, deadline: float | None = None
                         ) -> tuple[list[np.ndarray], int]:
    """Best responses over *all* paths of one robot at a time, the others fixed.

    Robot k's best response maximises its stand-alone value on the map the others
    leave, ``z prod_{j != k} F_j`` (that value is J up to a constant), found by the
    enumeration with ``keep_top=keep`` on that map, with the hard-exclusivity
    victims the others claim blocked; the best of those paths compatible with the
    others' claims is taken when it improves.  Returns the paths and the prefixes
    generated (it stops early at ``deadline``).
    """
    paths = [np.asarray(p, dtype=int).reshape(-1, 2) for p in paths]
    nodes = 0
    cols = {k: columns_of(frames[k], [paths[k]]) for k in group}
    for _ in range(sweeps):
        changed = False
        for k in group:
            if deadline is not None and time.perf_counter() >= deadline:
                return paths, nodes
            rest = [p if j != k else p[:1] for j, p in enumerate(paths)]
            z_left = predicted_uncertainty(problem, rest)
            blocked = np.array(problem.obstacles)
            if rule.n and not rule.chance:
                for r, cell in enumerate(rule.cells):
                    if any(j != k and (paths[j][1:] == cell).all(axis=1).any() for j in group):
                        blocked[cell[0], cell[1]] = True
            sub = dataclasses.replace(problem, z=z_left, obstacles=blocked)
            fr = robot_frame(sub, k, rule)
            found = enumerate_paths(sub, k, keep_top=keep, frame=fr)
            nodes += found.nodes
            now = float(columns_of(fr, [paths[k]]).value[0])
            for c in range(len(found)):
                if found.value[c] <= now + 1e-12 * (1.0 + abs(now)):
                    break
                cand = found.path(c)
                ck = columns_of(frames[k], [cand])
                if all(bool(masks_disjoint(ck.claims[0], cols[j].claims[0]))
                       for j in group if j != k):
                    paths[k], cols[k] = cand, ck
                    changed = True
                    break
        if not changed:
            break
    return paths, nodes


def _feasible_choice(columns: Sequence[RobotPaths], choice: Sequence[int]) -> bool:
    masks = [c.claims[int(k)] for c, k in zip(columns, choice)]
    return all(bool(masks_disjoint(masks[i], masks[j]))
               for i in range(len(masks)) for j in range(i + 1, len(masks)))


class _Tracker:
    """Work counters, the anytime trace, and the deadline."""

    def __init__(self, deadline: float | None, t0: float) -> None:
        self.deadline = deadline
        self.t0 = t0
        self.work = {"prefixes": 0, "pairs": 0, "response_bounds": 0, "master_nodes": 0,
                     "master_rounds": 0, "dual_rounds": 0}
        self.trace: list[dict] = []
        self.timed_out = False

    def total(self) -> int:
        return int(sum(self.work.values()))

    def note(self, stage: str, value: float, bound: float) -> None:
        self.trace.append({"stage": stage, "work": self.total(),
                           "time_s": time.perf_counter() - self.t0,
                           "value": float(value), "bound": float(bound)})

    def expired(self) -> bool:
        if self.deadline is not None and time.perf_counter() >= self.deadline:
            self.timed_out = True
        return self.timed_out


def certify(problem: SupervisorProblem, warm_paths: Sequence[np.ndarray] | None = None,
            options: PathsOptions | dict | None = None, deadline: float | None = None,
            progress: Callable[[dict], None] | None = None) -> CertifiedOutcome:
    """Solve ``problem`` over path columns and prove a bound (see the module docstring).

    ``warm_paths``: one path per robot (repaired if infeasible); ``deadline``: a
    ``time.perf_counter()`` instant after which work stops (None: none, unless the
    option ``time_limit_s`` is set); ``progress`` receives every trace entry.
    """
    opts = options if isinstance(options, PathsOptions) else PathsOptions.parse(options)
    t0 = time.perf_counter()
    if opts.time_limit_s is not None:
        own = t0 + opts.time_limit_s
        deadline = own if deadline is None else min(deadline, own)
    with blas_threads(opts.threads):
        return _certify(problem, warm_paths, opts, _Tracker(deadline, t0), progress)


def _certify(problem: SupervisorProblem, warm_paths, opts: PathsOptions, tr: _Tracker,
             progress) -> CertifiedOutcome:
    n = problem.n_robots
    rule = claim_rule(problem)
    frames = [robot_frame(problem, i, rule) for i in range(n)]
    const = constant_term(problem)

    given = None if warm_paths is None else [np.asarray(p, dtype=int).reshape(-1, 2)
                                             for p in warm_paths]
    inc = repair(problem, given) if given is not None else stay_paths(problem)
    inc_j = evaluate(problem, inc).objective
    inc_cols = [columns_of(frames[i], [inc[i]]) for i in range(n)]

    pools = []
    for i in range(n):
        pools.append(enumerate_paths(problem, i, keep_top=opts.pool,
                                     max_nodes=opts.max_prefixes, frame=frames[i],
                                     deadline=tr.deadline))
        tr.work["prefixes"] += pools[-1].nodes
    top = [p.value_bound for p in pools]
    groups = interaction_groups(frames, rule)
    multi = [g for g in groups if len(g) > 1]
    tau = 0.99 * opts.gap_tol * max(abs(inc_j), 1e-9) / max(len(multi), 1)

    # per group: current paths, value (sum a - penalty) and bound
    paths = list(inc)
    g_value: dict[int, float] = {}
    g_bound: dict[int, float] = {}
    for gi, g in enumerate(groups):
        g_value[gi] = joint_value(problem, [inc_cols[i] for i in g], [0] * len(g))
        g_bound[gi] = sum(top[i] for i in g)

    def report(stage: str) -> None:
        tr.note(stage, const + sum(g_value.values()), const + sum(g_bound.values()))
        if progress is not None:
            progress(tr.trace[-1])

    report("pools")
    info_groups = []
    for gi, g in enumerate(groups):
        if len(g) == 1:
            i = g[0]
            if pools[i].best_value > g_value[gi]:
                paths[i] = pools[i].path(0)
                g_value[gi] = pools[i].best_value
            g_bound[gi] = pools[i].value_bound
            info_groups.append({"robots": g, "method": "single", "finished": pools[i].complete})
            continue
        info = _solve_group(problem, g, gi, frames, pools, inc_cols, top, opts, tau, tr,
                            paths, g_value, g_bound, report)
        info_groups.append(info)
    report("done")

    ev = evaluate(problem, paths)
    if ev.violations:
        raise RuntimeError("paths backend produced infeasible paths: " + "; ".join(ev.violations))
    j = ev.objective
    bound = const + sum(g_bound.values())
    model_j = const + sum(g_value.values())
    if bound < j - BOUND_TOL * max(1.0, abs(j)):
        raise BoundBelowObjective(f"bound {bound!r} is below the evaluator's J {j!r} "
                                  f"(model value {model_j!r})")
    gap = max(0.0, (bound - j) / max(abs(bound), 1e-9))
    finished = all(x["finished"] for x in info_groups)
    stats = {"trace": tr.trace, "groups": info_groups, "model_objective": model_j,
             "warm_objective": inc_j, "timed_out": tr.timed_out, "finished": finished,
             "time_s": time.perf_counter() - tr.t0}
    return CertifiedOutcome(tuple(paths), float(j), float(bound), bool(gap <= opts.gap_tol),
                            dict(tr.work), stats)


def _ascend(problem, g, gi, cand: Sequence[RobotPaths], starts, paths: list,
            g_value: dict) -> None:
    """Coordinate ascent over the columns ``cand`` (one set per robot of ``g``) from each
    feasible choice in ``starts``; the best result is adopted, in place, if it beats the
    group's value."""
    best_choice, best_v = None, g_value[gi]
    for start in starts:
        if any(len(c) <= s for c, s in zip(cand, start)) or not _feasible_choice(cand, start):
            continue
        ch = coordinate_ascent(problem, cand, start)
        v = joint_value(problem, cand, ch)
        if v > best_v + 1e-12:
            best_choice, best_v = ch, v
    if best_choice is not None and best_v > g_value[gi]:
        for pos, i in enumerate(g):
            paths[i] = cand[pos].path(best_choice[pos])
        g_value[gi] = best_v


def _improve_incumbent(problem, g, gi, frames, pools, inc_cols, tr: _Tracker, paths: list,
                       g_value: dict) -> None:
    """Heuristics on one group, in place: coordinate ascent over the incumbent and pool
    columns, then best responses over every path of one robot at a time (from the
    incumbent and from every robot's best path, in the group's order and reversed)."""
    k = len(g)
    cand = [concat_columns([inc_cols[i], pools[i]]) for i in g]
    _ascend(problem, g, gi, cand, ([0] * k, [1] * k), paths, g_value)
    rule = frames[g[0]].rule
    tops_start = list(paths)
    for i in g:
        tops_start[i] = pools[i].path(0)
    current = list(paths)
    for start, order in ((current, list(g)), (current, list(g)[::-1]),
                         (tops_start, list(g)), (tops_start, list(g)[::-1])):
        starts = [columns_of(frames[i], [start[i]]) for i in g]
        if not _feasible_choice(starts, [0] * k):
            continue
        trial, used = best_response_ascent(problem, order, list(start), rule, frames,
                                           deadline=tr.deadline)
        tr.work["prefixes"] += used
        v = joint_value(problem, [columns_of(frames[i], [trial[i]]) for i in g], [0] * k)
        if v > g_value[gi] + 1e-12 * (1.0 + abs(v)):
            for i in g:
                paths[i] = trial[i]
            g_value[gi] = v


def _keep_reaching(cols, pos: int, resp: np.ndarray, target: float):
    reach = cols[pos].value + resp
    return cols[pos].subset(np.flatnonzero(reach >= target - FIX_TOL * (1.0 + abs(target))))


def _fixed_columns(problem, g, frames, top, opts: PathsOptions, target: float, tr: _Tracker):
    """The columns of each robot of ``g`` that can still beat ``target``: enumerated past the
    fixing test, then cut by the response bounds (unless the group has three or more
    robots and more than ``dual_above`` columns: column generation bounds it instead).
    Returns ``(cols, cut_bounds, enumerated)``, or None when the deadline passed during
    the enumeration."""
    k = len(g)
    tops = [top[i] for i in g]
    cols, cut_bounds = [], [target]
    for pos, i in enumerate(g):
        if tr.expired():
            return None
        thr = fixing_threshold(tops, pos, target, 0.0)
        cols.append(enumerate_paths(problem, i, threshold=thr, max_nodes=opts.max_prefixes,
                                    frame=frames[i], deadline=tr.deadline))
        tr.work["prefixes"] += cols[-1].nodes
        if not cols[-1].complete:
            cut_bounds.append(cols[-1].unexplored_bound + sum(tops) - tops[pos])
    enumerated = [len(c) for c in cols]
    if k >= 3 and opts.max_dual_rounds and sum(enumerated) > opts.dual_above:
        return cols, cut_bounds, enumerated  # the column generation bounds the group
    bounds_start = tr.work["response_bounds"]
    for pos in range(k):  # J <= a_i(P) + sum_{j != i} (robot j's best response to P)
        n = len(cols[pos])
        if not n:
            continue
        resp = np.zeros(n)
        for j in g:
            if j == g[pos]:
                continue
            if tr.work["response_bounds"] - bounds_start + n <= opts.max_response_bounds:
                resp += response_bounds(cols[pos], frames[j])
                tr.work["response_bounds"] += n
            else:                       # past the budget: j's best response <= max a_j
                resp += top[j]
        cols[pos] = _keep_reaching(cols, pos, resp, target)
    return cols, cut_bounds, enumerated


def _star_cut(problem, cols: list, opts: PathsOptions, target: float, tr: _Tracker) -> list:
    """The star relaxation of a group of three or more robots: a column is kept when its
    value plus the exact best responses of every other robot to it reaches ``target``."""
    k = len(cols)
    pairs_start = tr.work["pairs"]
    w2 = float(problem.w2)
    for _sweep in range(2):  # smallest column sets first; a second sweep uses the cuts
        before = [len(c) for c in cols]
        for pos in sorted(range(k), key=lambda j: len(cols[j])):
            if not len(cols[pos]) or tr.expired():
                continue
            resp = np.zeros(len(cols[pos]))
            for o in sorted((o for o in range(k) if o != pos), key=lambda j: len(cols[j])):
                left = max(opts.max_response_pairs - (tr.work["pairs"] - pairs_start), 0)
                br, used = best_responses(cols[pos], cols[o], w2, budget=left)
                tr.work["pairs"] += used
                resp += br
            cols[pos] = _keep_reaching(cols, pos, resp, target)
        if [len(c) for c in cols] == before or any(not len(c) for c in cols):
            break
    return cols


def _adopt(g, gi, cols, res, paths: list, g_value: dict) -> None:
    if res.choice is not None and res.value > g_value[gi]:
        for pos, i in enumerate(g):
            paths[i] = cols[pos].path(res.choice[pos])
        g_value[gi] = res.value


def _pair_stage(problem, g, gi, cols, known, tau, floor, opts: PathsOptions, tr: _Tracker,
                paths: list, g_value: dict, g_bound: dict, report) -> dict:
    """The best-first pair search of a two-robot group."""
    base_pairs = tr.work["pairs"]

    def on_band(pairs_done: int, bound: float) -> None:
        tr.work["pairs"] = base_pairs + pairs_done
        g_bound[gi] = min(g_bound[gi], max(bound, floor))
        report("pairs")

    res = best_pair(cols[0], cols[1], float(problem.w2), known=known, abs_tol=tau,
                    max_pairs=opts.max_pairs, deadline=tr.deadline, on_band=on_band)
    tr.work["pairs"] = base_pairs + res.pairs
    _adopt(g, gi, cols, res, paths, g_value)
    g_bound[gi] = min(g_bound[gi], max(res.bound, floor))
    return {"method": "pairs", "pairs": res.pairs, "finished": bool(res.finished)}


def _master_stage(problem, g, gi, frames, cols, known, tau, floor, opts: PathsOptions,
                  tr: _Tracker, paths: list, g_value: dict, g_bound: dict, report) -> dict:
    """The set-packing master of a group of three or more robots, refined by tangents."""
    mcols = [concat_columns([c, columns_of(frames[i], [paths[i]])]) for c, i in zip(cols, g)]
    model = build_master(g, mcols, float(problem.w2))
    inc_flat = model.flat_choice([len(c) - 1 for c in mcols])
    base_nodes = tr.work["master_nodes"]

    def on_round(nodes: int, bound: float) -> None:
        tr.work["master_nodes"] = base_nodes + nodes
        tr.work["master_rounds"] += 1
        g_bound[gi] = min(g_bound[gi], max(bound, floor))
        report("master")

    res = solve_master(model, inc_flat, known, abs_tol=tau, max_rounds=opts.max_rounds,
                       max_nodes=opts.max_master_nodes, deadline=tr.deadline,
                       master=opts.master, seed=opts.seed, threads=opts.threads,
                       on_round=on_round)
    tr.work["master_nodes"] = base_nodes + res.nodes
    _adopt(g, gi, mcols, res, paths, g_value)
    g_bound[gi] = min(g_bound[gi], max(res.bound, floor))
    return {"method": f"master-{opts.master}", "rounds": res.rounds, "nodes": res.nodes,
            "shared_cells": model.n_cells, "tangents": res.tangents,
            "finished": bool(res.finished)}


def _dual_stage(problem, g, gi, frames, cols, known, tau, floor, opts: PathsOptions,
                tr: _Tracker, paths: list, g_value: dict, g_bound: dict, report):
    """Column generation on the master's LP relaxation over every column of a large group
    (:mod:`~saropt.solvers.path_colgen`): its Lagrangian bound bounds the group, the master
    over the columns it generated improves the incumbent, and reduced-cost fixing drops
    the columns that cannot beat it.  Returns ``(cols, floor, info)``."""
    mcols = [concat_columns([c, columns_of(frames[i], [paths[i]])]) for c, i in zip(cols, g)]
    model = build_master(g, mcols, float(problem.w2))
    inc_flat = model.flat_choice([len(c) - 1 for c in mcols])

    def on_round(_rounds: int, bound: float) -> None:
        tr.work["dual_rounds"] += 1
        g_bound[gi] = min(g_bound[gi], max(bound, floor))
        report("dual")

    out = column_generation(model, inc_flat, known + tau, max_rounds=opts.max_dual_rounds,
                            per_round=opts.dual_columns, seed=opts.seed, threads=opts.threads,
                            deadline=tr.deadline, on_round=on_round)
    info = {"dual_rounds": out.rounds, "dual_bound": out.best.bound,
            "dual_converged": out.converged, "generated": len(out.columns)}
    if out.rounds and g_bound[gi] > g_value[gi] + tau:  # ascent over the generated columns
        gen = out.columns
        own = [model.col_robot[gen] == k for k in range(len(g))]
        sub = [mcols[k].subset(model.col_index[gen[o]]) for k, o in enumerate(own)]
        starts = [[int(np.flatnonzero(model.col_index[gen[o]] == len(mcols[k]) - 1)[0])
                   for k, o in enumerate(own)],           # the incumbent (in the first LP)
                  [int(np.argmax(out.weights[o])) for o in own]]  # the last LP's heaviest
        _ascend(problem, g, gi, sub, starts, paths, g_value)
        report("restricted")
    target = g_value[gi] + tau
    keep = reduced_cost_keep(out.best, model.col_robot, target)
    kept = []
    for k, c in enumerate(cols):  # the incumbent's column (last of mcols) is left out
        idx = model.col_index[keep & (model.col_robot == k)]
        kept.append(c.subset(idx[idx < len(c)]))
    info["columns_after_dual"] = [len(c) for c in kept]
    return kept, max(floor, target), info


def _closed(info: dict, method: str, floor: float, gi: int, g_bound: dict, tr: _Tracker,
            report) -> dict:
    """A group some robot of which has no column left: no choice beats the target, so its
    bound is ``floor``."""
    g_bound[gi] = min(g_bound[gi], floor)
    info.update(method=method, finished=True)
    report("fixing")
    tr.expired()
    return info


def _solve_group(problem, g, gi, frames, pools, inc_cols, top, opts: PathsOptions, tau: float,
                 tr: _Tracker, paths: list, g_value: dict, g_bound: dict, report) -> dict:
    """Solve one group of interacting robots in place (``paths``, ``g_value``, ``g_bound``)."""
    _improve_incumbent(problem, g, gi, frames, pools, inc_cols, tr, paths, g_value)
    report("ascent")
    known = g_value[gi]
    fixed = _fixed_columns(problem, g, frames, top, opts, known + tau, tr)
    if fixed is None:
        return {"robots": list(g), "method": "stopped", "finished": False, "reason": "deadline"}
    cols, cut_bounds, enumerated = fixed
    report("columns")
    info = {"robots": list(g), "enumerated": enumerated, "columns": [len(c) for c in cols]}
    floor = max(cut_bounds)
    if any(len(c) == 0 for c in cols):  # no choice can beat known + tau
        return _closed(info, "fixing", floor, gi, g_bound, tr, report)
    if len(g) >= 3 and sum(len(c) for c in cols) > opts.dual_above \
            and opts.max_dual_rounds and not tr.expired():
        cols, floor, dual_info = _dual_stage(problem, g, gi, frames, cols, known, tau, floor, opts,
                                             tr, paths, g_value, g_bound, report)
        info.update(dual_info)
        known = g_value[gi]
        if any(len(c) == 0 for c in cols):  # reduced-cost fixing: nothing beats the incumbent
            return _closed(info, "dual", floor, gi, g_bound, tr, report)
    if len(g) >= 3 and not tr.expired():
        cols = _star_cut(problem, cols, opts, known + tau, tr)
        info["columns"] = [len(c) for c in cols]
        if any(len(c) == 0 for c in cols):
            return _closed(info, "fixing", floor, gi, g_bound, tr, report)
    if tr.expired() or (len(g) >= 3 and sum(len(c) for c in cols) > opts.max_master_columns):
        info.update(method="stopped", finished=False,
                    reason="deadline" if tr.timed_out else "max_master_columns")
        return info
    if len(g) == 2:
        info.update(_pair_stage(problem, g, gi, cols, known, tau, floor, opts, tr, paths,
                                g_value, g_bound, report))
    else:
        info.update(_master_stage(problem, g, gi, frames, cols, known, tau, floor, opts, tr,
                                  paths, g_value, g_bound, report))
    tr.expired()
    return info


class PathsSolver(Solver):
    """Exact path-set formulation with a proven bound (see :mod:`saropt.solvers.paths`)."""

    name: ClassVar[str] = "paths"
    description: ClassVar[str] = ("path columns: pair search (2 robots) or HiGHS master with "
                                  "tangent cuts; proves its bound")
    requires: ClassVar[tuple[str, ...]] = ("highspy",)
    gives_bound: ClassVar[bool] = True
    exact: ClassVar[bool] = True
    supports_chance: ClassVar[bool] = True
    anytime: ClassVar[bool] = True
    Options: ClassVar[type[SolverOptions]] = PathsOptions
    work_unit: ClassVar[str] = ("prefixes + pairs + response bounds + master nodes + cut rounds"
                                " + column-generation LPs")
    budgets: ClassVar[dict[str, dict]] = {
        "small": {"max_prefixes": 2_000_000, "max_pairs": 2_000_000, "max_response_pairs": 1_000_000,
                  "max_response_bounds": 500_000, "max_rounds": 10, "max_master_nodes": 20_000,
                  "max_master_columns": 5_000, "dual_above": 5_000, "max_dual_rounds": 5},
        "default": {},
        "large": {"max_prefixes": 200_000_000, "max_pairs": 1_000_000_000,
                  "max_response_pairs": 200_000_000, "max_response_bounds": 20_000_000,
                  "max_rounds": 200, "dual_above": 100_000, "max_dual_rounds": 60,
                  "max_master_nodes": 2_000_000, "max_master_columns": 100_000},
    }

    def _search(self, problem: SupervisorProblem, ctx: SearchContext) -> SearchOutcome:
        """:func:`certify` from the repaired warm start, within the options' budgets."""
        out = certify(problem, ctx.warm, ctx.options, ctx.deadline)
        if not out.proved:
            ctx.note(f"gap {out.gap:.3g} above gap_tol {ctx.options.gap_tol:g}")
        return SearchOutcome(
            candidates=[out.paths], bound=out.bound, work=int(sum(out.work.values())),
            budget_exhausted=not out.proved and not out.stats["timed_out"],
            timed_out=bool(out.stats["timed_out"]), iterations=int(out.work.get("master_rounds", 0)),
            info={"work": out.work, "groups": out.stats["groups"], "gap": out.gap,
                  "warm_objective": out.stats["warm_objective"]})
