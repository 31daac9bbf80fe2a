"""One group of interacting robots, solved by stages: heuristics, fixing, bounding, exact search.

A :class:`Group` holds its robots, its best value (``value``: sum of stand-alone
values minus the overlap penalty, J without C), an upper ``bound`` on its best
value, the columns still in play (``cols``), the ``floor`` below which its bound
cannot be pushed by the columns dropped so far, and ``info`` (what was done).
:meth:`Group.solve` runs the stages in order:

1. :meth:`Group.improve_incumbent` (primal heuristics): coordinate ascent over the
   pools and the incumbent, then best responses over every path of one robot at a
   time; a new heuristic calls :meth:`Group.adopt_paths` (or :meth:`Group.adopt`)
   with what it finds;
2. :meth:`Group.enumerate_columns` (fixing): each robot's paths that pass the
   fixing test against ``value + tau``, cut by the response bounds;
3. the bounding stages, :meth:`Group.bounding_stages`: each shrinks ``cols``, may
   lower ``bound`` and raise ``floor``, and returns True when it closed the group
   (a robot with no column left: nothing beats the target).  Today: the dual stage
   (column generation, Lagrangian bound, reduced-cost fixing) and the star
   relaxation; a new bounding stage is a method with that contract added there;
4. :meth:`Group.exact_stage`: the best-first pair search (two robots) or the master
   program with tangent cuts (three or more).

``tau`` is the group's share of the gap tolerance: a stage stops when its bound is
within ``tau`` of the best value known.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from saropt.formulations.path_columns import RobotPaths, columns_of, concat_columns
from saropt.formulations.path_lagrange import reduced_cost_keep
from saropt.formulations.path_master import build_master
from saropt.formulations.path_set import fixing_threshold, joint_value
from saropt.solvers.paths.colgen import column_generation
from saropt.solvers.paths.enumerate import enumerate_paths
from saropt.solvers.paths.fixing import best_responses, keep_reaching, response_bounds
from saropt.solvers.paths.heuristics import best_response_ascent, coordinate_ascent, feasible_choice
from saropt.solvers.paths.master import solve_master
from saropt.solvers.paths.pairs import best_pair

if TYPE_CHECKING:
    from saropt.solvers.paths.search import PathsSearch

__all__ = ["LEAD_AFTER", "Group"]

#: Prefixes of the first robot's fixing enumeration past which :meth:`Group.lead_ascent`
#: runs first (a better incumbent raises every robot's fixing threshold).
LEAD_AFTER = 1 << 16


class Group:
    """A group of robots that interact, and its search (see the module docstring)."""

    def __init__(self, search: PathsSearch, robots: Sequence[int]) -> None:
        self.search = search
        self.robots = list(robots)
        s = search
        self.value = joint_value(s.problem, [s.inc_cols[i] for i in robots], [0] * len(robots))
        self.bound = float(sum(s.top[i] for i in robots))
        self.known = self.value
        self.floor = -np.inf
        self.cols: list[RobotPaths] = []
        self.info: dict = {"robots": list(robots)}

    # ------------------------------------------------------------------ the stages in order
    def solve(self) -> dict:
        """Run the stages (see the module docstring); returns ``info``."""
        if len(self.robots) == 1:
            return self.take_best_path()
        self.improve_incumbent()
        self.report("ascent")
        self.known = self.value
        if not self.enumerate_columns():
            self.info.update(method="stopped", finished=False, reason="deadline")
            return self.info
        self.report("columns")
        if self.closed("fixing"):
            return self.info
        for stage in self.bounding_stages():
            if stage():
                return self.info
        if self.stopped():
            return self.info
        self.exact_stage()
        self.search.work.expired()
        return self.info

    def bounding_stages(self) -> tuple[Callable[[], bool], ...]:
        """The bounding stages run between the fixing test and the exact search, in order."""
        return (self.dual_stage, self.star_stage)

    # ------------------------------------------------------------------ bookkeeping
    def report(self, stage: str) -> None:
        self.search.report(stage)

    def lower_bound_to(self, bound: float) -> None:
        """Lower the group's bound to ``bound`` (never below ``floor``)."""
        self.bound = min(self.bound, max(bound, self.floor))

    def adopt(self, cols: Sequence[RobotPaths], choice: Sequence[int] | None,
              value: float) -> None:
        """Take the choice (one column index per robot of ``cols``) if it beats ``value``."""
        if choice is not None and value > self.value:
            for pos, i in enumerate(self.robots):
                self.search.paths[i] = cols[pos].path(choice[pos])
            self.value = value

    def adopt_paths(self, paths: Sequence[np.ndarray]) -> None:
        """Take the group's robots' paths from ``paths`` (indexed by robot) if they are better."""
        s = self.search
        v = joint_value(s.problem, [columns_of(s.frames[i], [paths[i]]) for i in self.robots],
                        [0] * len(self.robots))
        if v > self.value + 1e-12 * (1.0 + abs(v)):
            for i in self.robots:
                s.paths[i] = paths[i]
            self.value = v

    def closed(self, method: str) -> bool:
        """Close the group if some robot has no column left: no choice beats the target, so
        the bound is ``floor``."""
        if not any(len(c) == 0 for c in self.cols):
            return False
        self.bound = min(self.bound, self.floor)
        self.info.update(method=method, finished=True)
        self.report("fixing")
        self.search.work.expired()
        return True

    def stopped(self) -> bool:
        """Whether the search of the group stops before its exact stage (wall clock, or more
        columns than the master may take)."""
        work, adv = self.search.work, self.search.options.advanced
        if work.expired() or (len(self.robots) >= 3
                              and sum(len(c) for c in self.cols) > adv.max_master_columns):
            self.info.update(method="stopped", finished=False,
                             reason="deadline" if work.timed_out else "max_master_columns")
            return True
        return False

    # ------------------------------------------------------------------ 1. primal heuristics
    def ascend(self, cand: Sequence[RobotPaths], starts) -> None:
        """Coordinate ascent over the columns ``cand`` (one set per robot) from each feasible
        choice in ``starts``; the best result is adopted if it beats the group's value."""
        problem = self.search.problem
        best_choice, best_v = None, self.value
        for start in starts:
            if any(len(c) <= s for c, s in zip(cand, start)) or not feasible_choice(cand, start):
                continue
            ch = coordinate_ascent(problem, cand, start)
            v = joint_value(problem, cand, ch)
            if v > best_v + 1e-12:
                best_choice, best_v = ch, v
        self.adopt(cand, best_choice, best_v)

    def improve_incumbent(self) -> None:
        """Coordinate ascent over the incumbent and pool columns, then (unless
        ``advanced.best_responses`` is off) best responses over every path of one robot at a
        time (from the incumbent and from every robot's best path, in the group's order and
        reversed)."""
        s, g = self.search, self.robots
        k = len(g)
        cand = [concat_columns([s.inc_cols[i], s.pools[i]]) for i in g]
        self.ascend(cand, ([0] * k, [1] * k))
        if not s.options.advanced.best_responses:
            return
        tops_start = self.tops_start()
        current = list(s.paths)
        self.respond([(current, list(g)), (current, list(g)[::-1]),
                      (tops_start, list(g)), (tops_start, list(g)[::-1])])

    def tops_start(self) -> list[np.ndarray]:
        """The current paths with every robot of the group on its best path."""
        s = self.search
        start = list(s.paths)
        for i in self.robots:  # (a pool cut short by its budget may be empty)
            if len(s.pools[i]):
                start[i] = s.pools[i].path(0)
        return start

    def respond(self, runs) -> None:
        """Best-response ascent from each feasible ``(start paths, robot order)`` of ``runs``;
        the results are adopted when better."""
        s, g = self.search, self.robots
        rule = s.frames[g[0]].rule
        memo: dict = {}
        for start, order in runs:
            starts = [columns_of(s.frames[i], [start[i]]) for i in g]
            if not feasible_choice(starts, [0] * len(g)):
                continue
            trial, used = best_response_ascent(s.problem, order, list(start), rule, s.frames,
                                               clock=s.clock, memo=memo)
            s.work["prefixes"] += used
            self.adopt_paths(trial)

    def lead_ascent(self) -> bool:
        """When the robots' best paths claim a victim twice (so that the best-path start of
        :meth:`improve_incumbent` is not feasible): best-response ascent from each robot's
        best path with the others standing still, the others responding first (a robot's
        best path with the best response to it).  Returns whether the value improved."""
        s, g = self.search, self.robots
        if not s.options.advanced.best_responses:
            return False
        tops = self.tops_start()
        if feasible_choice([columns_of(s.frames[i], [tops[i]]) for i in g], [0] * len(g)):
            return False
        before = self.value
        runs = []
        for lead in g:
            if len(s.pools[lead]):
                start = [p[:1] for p in s.paths]
                start[lead] = tops[lead]
                runs.append((start, [i for i in g if i != lead] + [lead]))
        self.respond(runs)
        return self.value > before

    def take_best_path(self) -> dict:
        """A lone robot: its best path, and its enumeration's bound."""
        s, i = self.search, self.robots[0]
        pool = s.pools[i]
        if pool.best_value > self.value:
            s.paths[i] = pool.path(0)
            self.value = pool.best_value
        self.bound = pool.value_bound
        self.info.update(method="single", finished=pool.complete)
        return self.info

    # ------------------------------------------------------------------ 2. fixing
    def enumerate_columns(self) -> bool:
        """The columns of each robot that can still beat ``known + tau``: enumerated past the
        fixing test, then cut by the response bounds (unless the dual stage will bound the
        group).  Sets ``cols`` and ``floor``; False when the wall clock stopped it.

        Two robots: one robot after the other, each cut as soon as it is enumerated; a
        solution beating the target takes every robot's column among those kept, so a
        completely enumerated robot's best kept value replaces its max a_i in the fixing
        test of the robots after it, and then (again) of those before it.  When the first
        robot's enumeration passes :data:`LEAD_AFTER` prefixes, :meth:`lead_ascent` runs
        before it is done again (at the better incumbent's threshold)."""
        s, g = self.search, self.robots
        target = self.known + s.tau
        tops = [s.top[i] for i in g]
        cols, cut_bounds, found = [], [target], []
        seq = len(g) == 2
        bounds_start = s.work["response_bounds"]
        for pos, i in enumerate(g):
            if s.work.expired():
                return False
            # (a robot before it kept no column: nothing beats the target, none is needed)
            thr = fixing_threshold(tops, pos, target, 0.0) if np.isfinite(tops).all() else np.inf
            budget = s.budgets.prefixes
            if pos == 0 and budget > LEAD_AFTER:  # many prefixes: a better target pays first
                cols.append(enumerate_paths(s.problem, i, threshold=thr, max_nodes=LEAD_AFTER,
                                            frame=s.frames[i], clock=s.clock))
                s.work["prefixes"] += cols[-1].nodes
                if cols[-1].complete:
                    budget = None
                else:
                    cols.pop()
                    if self.lead_ascent():
                        self.report("ascent")
                        self.known = self.value
                        target = cut_bounds[0] = self.known + s.tau
                        thr = fixing_threshold(tops, pos, target, 0.0)
            if budget is not None:
                cols.append(enumerate_paths(s.problem, i, threshold=thr, max_nodes=budget,
                                            frame=s.frames[i], clock=s.clock))
                s.work["prefixes"] += cols[-1].nodes
            found.append(len(cols[-1]))
            if not cols[-1].complete:
                cut_bounds.append(cols[-1].unexplored_bound + sum(tops) - tops[pos])
            elif seq:
                cols[-1] = self.cut_column_set(cols[-1], pos, target, bounds_start)
                tops[pos] = float(cols[-1].value[0]) if len(cols[-1]) else -np.inf
        self.info.update(enumerated=found)
        self.cols = cols
        if seq:
            for pos, c in enumerate(cols):
                if not c.complete:  # (a budget-cut enumeration is cut here, as below)
                    cols[pos] = self.cut_column_set(c, pos, target, bounds_start)
            self.refilter(tops, target)
        elif not self.dual_applies():
            self.cut_by_response_bounds(target)
        self.info.update(columns=[len(c) for c in self.cols])
        self.floor = max(cut_bounds)
        return True

    def refilter(self, tops: list[float], target: float) -> None:
        """Drop the columns below the fixing test with ``tops`` (each robot's best value
        left, max a_i where its enumeration was cut short) until none is dropped."""
        while True:
            changed = False
            for pos, c in enumerate(self.cols):
                keep = np.flatnonzero(c.value >= fixing_threshold(tops, pos, target, 0.0))
                if len(keep) < len(c):
                    self.cols[pos] = c.subset(keep)
                    if c.complete:
                        tops[pos] = float(c.value[keep[0]]) if len(keep) else -np.inf
                    changed = True
            if not changed or not np.isfinite(tops).all():
                return

    def cut_column_set(self, cols: RobotPaths, pos: int, target: float,
                       bounds_start: int) -> RobotPaths:
        """The columns of robot ``g[pos]`` whose response bounds (:meth:`cut_by_response_bounds`)
        reach ``target``; ``bounds_start``: the response bounds counted before the group's."""
        s, g = self.search, self.robots
        n = len(cols)
        if not n:
            return cols
        resp = np.zeros(n)
        for j in g:
            if j == g[pos]:
                continue
            if s.work["response_bounds"] - bounds_start + n <= s.budgets.response_bounds:
                resp += response_bounds(cols, s.frames[j])
                s.work["response_bounds"] += n
            else:
                resp += s.top[j]
        return keep_reaching(cols, resp, target)

    def cut_by_response_bounds(self, target: float) -> None:
        """J <= a_i(P) + sum_{j != i} (robot j's best response to P): drop the columns whose
        bound is below ``target`` (past the budget, j's best response counts as max a_j)."""
        bounds_start = self.search.work["response_bounds"]
        for pos in range(len(self.robots)):
            self.cols[pos] = self.cut_column_set(self.cols[pos], pos, target, bounds_start)

    # ------------------------------------------------------------------ 3. bounding stages
    def dual_applies(self) -> bool:
        """Whether the dual stage bounds this group (three or more robots, many columns)."""
        adv = self.search.options.advanced
        return (len(self.robots) >= 3 and bool(adv.max_dual_rounds)
                and sum(len(c) for c in self.cols) > adv.dual_above)

    def dual_stage(self) -> bool:
        """Column generation on the master's LP relaxation over every column of a large group
        (:mod:`~saropt.solvers.paths.colgen`): its Lagrangian bound bounds the group, the
        master over the columns it generated improves the incumbent, and reduced-cost fixing
        drops the columns that cannot beat it."""
        s = self.search
        if not (self.dual_applies() and not s.work.expired()):
            return False
        model, mcols, inc_flat = self.master_model()
        adv = s.options.advanced

        def on_round(_rounds: int, bound: float) -> None:
            s.work["dual_rounds"] += 1
            self.lower_bound_to(bound)
            self.report("dual")

        out = column_generation(model, inc_flat, self.known + s.tau, max_rounds=adv.max_dual_rounds,
                                per_round=adv.dual_columns, seed=s.options.seed,
                                threads=s.options.threads, clock=s.clock, on_round=on_round)
        self.info.update(dual_rounds=out.rounds, dual_bound=out.best.bound,
                         dual_converged=out.converged, generated=len(out.columns))
        if out.rounds and self.bound > self.value + s.tau:  # ascent over the generated columns
            gen = out.columns
            own = [model.col_robot[gen] == k for k in range(len(self.robots))]
            sub = [mcols[k].subset(model.col_index[gen[o]]) for k, o in enumerate(own)]
            starts = [[int(np.flatnonzero(model.col_index[gen[o]] == len(mcols[k]) - 1)[0])
                       for k, o in enumerate(own)],           # the incumbent (in the first LP)
                      [int(np.argmax(out.weights[o])) for o in own]]  # the last LP's heaviest
            self.ascend(sub, starts)
            self.report("restricted")
        target = self.value + s.tau
        keep = reduced_cost_keep(out.best, model.col_robot, target)
        kept = []
        for k, c in enumerate(self.cols):  # the incumbent's column (last of mcols) is left out
            idx = model.col_index[keep & (model.col_robot == k)]
            kept.append(c.subset(idx[idx < len(c)]))
        self.info["columns_after_dual"] = [len(c) for c in kept]
        self.cols, self.floor = kept, max(self.floor, target)
        self.known = self.value
        return self.closed("dual")

    def star_stage(self) -> bool:
        """The star relaxation of a group of three or more robots: a column is kept when its
        value plus the exact best responses of every other robot to it reaches the target."""
        s = self.search
        if not (len(self.robots) >= 3 and not s.work.expired()):
            return False
        cols, k, target = self.cols, len(self.cols), self.known + s.tau
        pairs_start = s.work["pairs"]
        w2 = float(s.problem.w2)
        for _sweep in range(2):  # smallest column sets first; a second sweep uses the cuts
            before = [len(c) for c in cols]
            for pos in sorted(range(k), key=lambda j: len(cols[j])):
                if not len(cols[pos]) or s.work.expired():
                    continue
                resp = np.zeros(len(cols[pos]))
                for o in sorted((o for o in range(k) if o != pos), key=lambda j: len(cols[j])):
                    left = max(s.budgets.response_pairs - (s.work["pairs"] - pairs_start), 0)
                    br, used = best_responses(cols[pos], cols[o], w2, budget=left)
                    s.work["pairs"] += used
                    resp += br
                cols[pos] = keep_reaching(cols[pos], resp, target)
            if [len(c) for c in cols] == before or any(not len(c) for c in cols):
                break
        self.info["columns"] = [len(c) for c in cols]
        return self.closed("fixing")

    # ------------------------------------------------------------------ 4. exact search
    def exact_stage(self) -> None:
        """The pair search (two robots) or the master program (three or more)."""
        if len(self.robots) == 2:
            self.pair_stage()
        else:
            self.master_stage()

    def master_model(self):
        """The master program over ``cols`` plus the incumbent's column of every robot:
        ``(model, columns, the incumbent's flat column ids)``."""
        s = self.search
        mcols = [concat_columns([c, columns_of(s.frames[i], [s.paths[i]])])
                 for c, i in zip(self.cols, self.robots)]
        model = build_master(self.robots, mcols, float(s.problem.w2))
        return model, mcols, model.flat_choice([len(c) - 1 for c in mcols])

    def pair_stage(self) -> None:
        """The best-first pair search of a two-robot group."""
        s = self.search
        base_pairs = s.work["pairs"]

        def on_band(pairs_done: int, bound: float) -> None:
            s.work["pairs"] = base_pairs + pairs_done
            self.lower_bound_to(bound)
            self.report("pairs")

        res = best_pair(self.cols[0], self.cols[1], float(s.problem.w2), known=self.known,
                        abs_tol=s.tau, max_pairs=s.budgets.pairs, clock=s.clock, on_band=on_band)
        s.work["pairs"] = base_pairs + res.pairs
        self.adopt(self.cols, res.choice, res.value)
        self.lower_bound_to(res.bound)
        self.info.update(method="pairs", pairs=res.pairs, finished=bool(res.finished))

    def master_stage(self) -> None:
        """The set-packing master of a group of three or more robots, refined by tangents."""
        s = self.search
        opts = s.options
        model, mcols, inc_flat = self.master_model()
        base_nodes = s.work["master_nodes"]

        def on_round(nodes: int, bound: float) -> None:
            s.work["master_nodes"] = base_nodes + nodes
            s.work["master_rounds"] += 1
            self.lower_bound_to(bound)
            self.report("master")

        res = solve_master(model, inc_flat, self.known, abs_tol=s.tau,
                           max_rounds=opts.advanced.max_rounds, max_nodes=s.budgets.master_nodes,
                           clock=s.clock, master=opts.advanced.master, seed=opts.seed,
                           threads=opts.threads, on_round=on_round)
        s.work["master_nodes"] = base_nodes + res.nodes
        self.adopt(mcols, res.choice, res.value)
        self.lower_bound_to(res.bound)
        self.info.update(method=f"master-{opts.advanced.master}", rounds=res.rounds,
                         nodes=res.nodes, shared_cells=model.n_cells, tangents=res.tangents,
                         finished=bool(res.finished))
