"""The "search" backend: iterated local search on the exact objective J.

Search state: one path per robot (flat cell ids, ``p_0`` first) and the padded
field of all robots' predicted uncertainty (:class:`~saropt.formulations.repair.ScanField`).
A move changes one robot's path with the other robots fixed; its change of J is
computed exactly and incrementally: the grade part from the changed cells, the
certainty part from the stencils of the cells scanned or un-scanned (O(stencil)
numpy work for a batch of candidate cells).  Every move keeps the path feasible
(8-neighbour moves, off obstacles, simple, at most H moves, victim exclusivity,
hard or chance), so the search never leaves the feasible set.

Growth rules (:meth:`LocalSearch.grow`): *greedy* takes the best marginal J;
*look* the first step of the best sequence of ``depth`` (1-3) steps, whose gains
are computed exactly on the field each sequence would see (the gains of all
second steps after all first steps are one matrix product,
:meth:`~saropt.formulations.repair.ScanField.two_step_gains`); *pilot* the step
whose "look" completion (depth ``pilot_depth``) to the horizon is best.  All
three grow to the horizon and keep the best prefix, so they also shorten.

Neighbourhoods of the descent, per robot, first improvement, until none improves:

- *suffix*: cut the path after ``p_{j-1}`` and re-grow it by "look" (every j,
  including the end of the path: extension);
- *waypoint*: replace ``p_j`` by another common neighbour of ``p_{j-1}`` and ``p_{j+1}``;
- *insert* / *delete*: a detour cell between two consecutive cells, or drop a
  cell whose neighbours are adjacent (later cells shift in time);
- *reroute*: replace 2 or 3 consecutive cells by the best connection of the same
  length between their neighbours (exhaustive);
- *cut*: drop a loop of 1-3 cells whose ends are adjacent and re-grow the freed
  steps at the end of the path by "look";
- *reverse*: 2-opt, reverse ``p_a .. p_b`` where the ends allow it.

*Polish* re-plans each robot from scratch by the pilot rule (the others fixed)
and descends again, until that gains nothing; it runs on the best start and on
every new best.

Multi-start: the warm start, constructions robot by robot (the later robots
seeing the earlier ones' paths) by the pilot rule and by the *joint* pilot rule
(whose completions also grow, greedily, the robots not planned yet -- so a robot
does not grab a region another robot is better placed to cover), each in both
robot orders, the stay paths and ``random_starts`` random walks, each improved
to a local optimum.  Then iterate
from the current solution: kick one robot (two with probability
``two_robot_kick``): cut its path at a random step and re-grow it -- half of the
kicks by a randomised-greedy suffix (uniform among the three best cells), the
other half by one or two random steps then greedy growth ("prefix" kicks) or a
random suffix ("suffix" kicks); descend; accept if better (or, with probability
``accept_worse``, anyway); restart from a random walk after ``restart_after``
kicks without a new best.

Measured on problems dumped from the default scenario (2 robots, 40 x 25,
radii 6/4): a pilot construction takes 6-7 ms per robot at H = 6 and 13-30 ms
at H = 8, a descent from it 3-9 ms; 0.3-0.5 M candidate cells are scored per
second over a whole solve; see benchmarks/bench_heuristics.py for J against
the best known values.

Deterministic given ``seed`` when ``max_iterations`` (kicks) stops the search
before the time limit.  The reported J is ``evaluate(problem, paths).objective``
and never below the warm start's.  No bound.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np
from saropt.formulations.evaluator import evaluate, grade_scale
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import STEPS, ScanField, repair, victim_distributions
from saropt.solvers.base import Solver, SolveResult, SolveStatus

CONSTRUCTS = ("greedy", "look", "pilot", "joint", "both")

__all__ = ["IteratedLocalSearchSolver", "LocalSearch", "SearchOptions"]


@dataclass(frozen=True)
class SearchOptions:
    """Options of the "search" backend (unknown names are an error).

    - ``seed``: seeds every random choice;
    - ``max_iterations``: stop after this many kicks (None: only the time limit);
    - ``random_starts``: random-walk starts besides warm, stay and greedy;
    - ``restart_after``: kicks without a new best before a random restart;
    - ``accept_worse``: probability of moving on from a worse local optimum;
    - ``two_robot_kick``: probability that a kick changes two robots, not one;
    - ``depth``: look-ahead (1-3 steps) of the suffix re-growth in the descent;
    - ``pilot_depth``: look-ahead of the completions the pilot rule compares;
    - ``construct``: growth rule of the constructed starts ("greedy", "look", "pilot",
      "joint", or "both": pilot and joint, in both robot orders);
    - ``kick``: "prefix" or "suffix" (see the module docstring).
    """

    seed: int = 0
    max_iterations: int | None = None
    random_starts: int = 2
    restart_after: int = 40
    accept_worse: float = 0.05
    two_robot_kick: float = 0.3
    depth: int = 2
    pilot_depth: int = 3
    construct: str = "both"
    kick: str = "prefix"

    @classmethod
    def from_dict(cls, options: dict[str, Any]) -> SearchOptions:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(options) - known)
        if unknown:
            raise ValueError(f"unknown search option(s) {', '.join(unknown)}; "
                             f"known: {', '.join(sorted(known))}")
        out = cls(**options)
        if out.depth not in (1, 2, 3) or out.pilot_depth not in (1, 2, 3):
            raise ValueError("search options depth and pilot_depth must be 1, 2 or 3")
        if out.construct not in CONSTRUCTS:
            raise ValueError(f"search option construct must be one of {', '.join(CONSTRUCTS)}, "
                             f"not {out.construct!r}")
        if out.kick not in ("prefix", "suffix"):
            raise ValueError(f"search option kick must be prefix or suffix, not {out.kick!r}")
        if out.max_iterations is not None and out.max_iterations < 0:
            raise ValueError("search option max_iterations must be >= 0")
        return out


class LocalSearch:
    """The incremental search state of one problem and its moves (see the module docstring)."""

    def __init__(self, problem: SupervisorProblem, rng: np.random.Generator,
                 deadline: float = float("inf"), options: SearchOptions | None = None) -> None:
        p = problem
        opt = options if options is not None else SearchOptions()
        self.problem = p
        self.rng = rng
        self.deadline = deadline
        self.n = p.n_robots
        self.h = int(p.horizon)
        lx, ly = p.shape
        self.ly = ly
        ncell = lx * ly
        self.field = ScanField(p)
        self.gw = p.w1 / grade_scale(p)
        self.w2 = float(p.w2)
        self.c1, self.c2 = float(p.c1), float(p.c2)
        self.const = float(p.z.sum()) if p.normalise else float(ncell)
        self.lamp = p.lam ** np.arange(self.h + 2)
        self.rho = np.array(p.priority.reshape(self.n, ncell))
        # c2 * lam^t * rho - c1 for every step t and cell, per robot
        self.step_gain = [self.c2 * self.lamp[:, None] * self.rho[i][None, :] - self.c1
                          for i in range(self.n)]
        self.X, self.Y = np.divmod(np.arange(ncell), ly)
        free = ~p.obstacles.ravel()
        # nbr8[c, k]: the free cell one move STEPS[k] from c, or -1
        self.nbr8 = np.full((ncell, len(STEPS)), -1, dtype=np.int64)
        for k, (dx, dy) in enumerate(STEPS):
            x, y = self.X + dx, self.Y + dy
            ok = (x >= 0) & (x < lx) & (y >= 0) & (y < ly)
            q = np.where(ok, x * ly + y, 0)
            self.nbr8[:, k] = np.where(ok & free[q], q, -1)
        self.nbr: list[np.ndarray] = [row[row >= 0] for row in self.nbr8]
        self.starts = [int(s[0]) * ly + int(s[1]) for s in p.starts]
        self.windows = [self.field.window(s, self.h) for s in self.starts]
        self.is_victim = np.zeros(ncell, dtype=bool)
        pi = victim_distributions(p)
        if pi is None:
            self.pi = None
            if p.n_victims:
                self.is_victim[p.victim_pos[:, 0] * ly + p.victim_pos[:, 1]] = True
        else:
            self.pi = pi.reshape(p.n_victims, self.h + 1, ncell)
            self.pi_t = np.ascontiguousarray(self.pi.transpose(1, 2, 0))  # (t, cell, v)
        self.eps = float(p.chance_epsilon) if p.chance_epsilon is not None else 0.0
        self.hard = p.n_victims > 0 and self.pi is None
        self.paths: list[list[int]] = [[s] for s in self.starts]
        self.onpath = np.zeros((self.n, ncell), dtype=bool)
        self.m = np.zeros((self.n, p.n_victims))
        self.block = np.zeros(ncell, dtype=bool)
        self.vblock = np.zeros(ncell, dtype=bool)
        self.owned: np.ndarray | None = None
        self.value = 0.0
        self.evaluations = 0
        self.depth = opt.depth
        self.pilot_depth = opt.pilot_depth
        self.kick_mode = opt.kick
        self.joint_pilot = False
        self.load([[s] for s in self.starts])

    # ------------------------------------------------------------------ state
    def flat(self, paths: Sequence[np.ndarray]) -> list[list[int]]:
        """``(l, 2)`` arrays as lists of flat cell ids."""
        return [[int(c[0]) * self.ly + int(c[1]) for c in np.asarray(p).reshape(-1, 2)]
                for p in paths]

    def arrays(self, paths: Sequence[Sequence[int]] | None = None) -> list[np.ndarray]:
        """Paths of flat ids (default: the current ones) as ``(l, 2)`` arrays."""
        paths = self.paths if paths is None else paths
        return [np.stack(np.divmod(np.asarray(c, dtype=int), self.ly), axis=1) for c in paths]

    def snapshot(self) -> list[list[int]]:
        return [list(c) for c in self.paths]

    def load(self, paths: Sequence[Sequence[int]]) -> None:
        """Set the state to ``paths`` (flat ids, assumed feasible) and recompute J exactly."""
        self.paths = [list(c) for c in paths]
        self.onpath[:] = False
        for i, c in enumerate(self.paths):
            self.onpath[i, c] = True
            if self.pi is not None:
                self.m[i] = self._meeting(c)
        self.field.reset(self.paths)
        self.value = self.full_value()

    def full_value(self) -> float:
        """J of the current paths from scratch (the field as it stands)."""
        g = 0.0
        for i, c in enumerate(self.paths):
            g += -self.c1 * len(c) + self.c2 * float(self.lamp[:len(c)] @ self.rho[i][c])
        return self.gw * g + self.w2 * (self.const - self.field.total())

    def _meeting(self, cells: Sequence[int]) -> np.ndarray:
        if len(cells) < 2:
            return np.zeros(self.problem.n_victims)
        j = np.arange(1, len(cells))
        return self.pi[:, j, np.asarray(cells[1:])].sum(axis=1)

    def _context(self, i: int) -> None:
        """Blocked cells and victims owned by other robots, for moves of robot i."""
        self.vblock[:] = False
        if self.hard:
            others = np.zeros_like(self.vblock)
            for k, c in enumerate(self.paths):
                if k != i:
                    others[c[1:]] = True
            self.vblock[:] = others & self.is_victim
        np.logical_or(self.onpath[i], self.vblock, out=self.block)
        self.owned = None
        if self.pi is not None and self.n > 1:
            over = self.m > self.eps
            over[i] = False
            owned = np.flatnonzero(over.any(axis=0))
            self.owned = owned if owned.size else None

    def _chance_ok(self, i: int, t: int, cand: np.ndarray) -> np.ndarray:
        """Which cells of ``cand`` robot i may take at step t (chance version)."""
        add = self.pi_t[t][np.ix_(cand, self.owned)]
        return (self.m[i, self.owned][None, :] + add <= self.eps).all(axis=1)

    def _path_chance_ok(self, i: int, cells: Sequence[int]) -> bool:
        if self.owned is None:
            return True
        return bool((self._meeting(cells)[self.owned] <= self.eps).all())

    def _set_cell(self, i: int, c: int, on: bool) -> None:
        self.onpath[i, c] = on
        self.block[c] = on or self.vblock[c]

    def _append(self, i: int, c: int) -> None:
        t = len(self.paths[i])
        self.field.scan(i, c)
        self.paths[i].append(c)
        self._set_cell(i, c, True)
        if self.pi is not None:
            self.m[i] += self.pi[:, t, c]

    def _pop(self, i: int) -> float:
        """Drop the last cell of robot i; the change of J."""
        c = self.paths[i].pop()
        t = len(self.paths[i])
        self.field.unscan(i, c)
        self._set_cell(i, c, False)
        if self.pi is not None:
            self.m[i] -= self.pi[:, t, c]
        return -(self.w2 * self.field.gain(i, c) + self.gw * self.step_gain[i][t, c])

    def _candidates(self, i: int, last: int, t: int) -> np.ndarray:
        cand = self.nbr[last]
        cand = cand[~self.block[cand]]
        if self.owned is not None and cand.size:
            cand = cand[self._chance_ok(i, t, cand)]
        return cand

    def _two_step(self, i: int, cand: np.ndarray, t: int) -> tuple[np.ndarray, np.ndarray]:
        """Marginal J of each candidate at step t, and that plus the best next step (if > 0)."""
        g1, g2 = self.field.two_step_gains(i, cand)
        d1 = self.w2 * g1 + self.gw * self.step_gain[i][t, cand]
        self.evaluations += cand.size
        if t >= self.h:
            return d1, d1
        nxt = self.nbr8[cand]
        ok = nxt >= 0
        ok[ok] = ~self.block[nxt[ok]]
        d2 = np.where(ok, self.w2 * g2 + self.gw * self.step_gain[i][t + 1, np.maximum(nxt, 0)],
                      -np.inf)
        self.evaluations += int(ok.sum())
        return d1, d1 + np.maximum(d2.max(axis=1), 0.0)

    def _lookahead(self, i: int, cand: np.ndarray, t: int,
                   depth: int) -> tuple[np.ndarray, np.ndarray]:
        """Marginal J of each candidate at step t and the best J of up to ``depth`` steps from it.

        Exact for the scans (every sequence's gains are computed on the field it
        would see); chance constraints are checked only for the step taken.
        """
        if depth <= 1:
            d = self.w2 * self.field.gains(i, cand) + self.gw * self.step_gain[i][t, cand]
            self.evaluations += cand.size
            return d, d
        if depth == 2 or t >= self.h - 1:
            return self._two_step(i, cand, t)
        d1 = self.w2 * self.field.gains(i, cand) + self.gw * self.step_gain[i][t, cand]
        self.evaluations += cand.size
        score = d1.copy()
        for k, c in enumerate(cand):
            c = int(c)
            nxt = self.nbr8[c]
            nxt = nxt[nxt >= 0]
            nxt = nxt[~self.block[nxt]]
            if nxt.size == 0:
                continue
            self.field.scan(i, c)
            was = self.block[c]
            self.block[c] = True
            _, s2 = self._two_step(i, nxt, t + 1)
            self.block[c] = was
            self.field.unscan(i, c)
            score[k] += max(float(s2.max()), 0.0)
        return d1, score

    def _pilot(self, i: int, cand: np.ndarray, t: int) -> tuple[np.ndarray, np.ndarray]:
        """Marginal J of each candidate at step t and that plus its best greedy completion."""
        d = self.w2 * self.field.gains(i, cand) + self.gw * self.step_gain[i][t, cand]
        self.evaluations += cand.size
        score = d.copy()
        if self.timed_out():
            return d, score
        path = self.paths[i]
        # joint pilot: robots not planned yet (still at p_0) are completed greedily too
        later = [k for k in range(self.n) if k != i and len(self.paths[k]) == 1] \
            if self.joint_pilot else []
        for k, c in enumerate(cand):
            self._append(i, int(c))
            score[k] += self.grow(i, "look", depth=self.pilot_depth)
            if later:
                for r in later:
                    self._context(r)
                    score[k] += self.grow(r, "greedy")
                for r in later:
                    while len(self.paths[r]) > 1:
                        self._pop(r)
                self._context(i)
            while len(path) > t:
                self._pop(i)
        return d, score

    def grow(self, i: int, mode: str = "greedy", target: int | None = None,
             depth: int = 1) -> float:
        """Extend robot i's path and return the change of J.

        ``mode``: "greedy" (best marginal J), "look" (best J of the next
        ``depth`` steps, 1-3), "pilot" (best marginal J plus the J of a "look"
        completion of depth ``pilot_depth``),
        "random" or "top3" (uniform among the three best marginal J).  Greedy,
        look and pilot growth run to the horizon and keep the best prefix; the
        random modes stop at ``target`` cells (default: the horizon) and keep
        everything.
        """
        path = self.paths[i]
        run, best, best_len = 0.0, 0.0, len(path)
        stop = self.h + 1 if target is None else min(target, self.h + 1)
        while len(path) < stop:
            t = len(path)
            cand = self._candidates(i, path[-1], t)
            if cand.size == 0:
                break
            if mode == "look":
                d, score = self._lookahead(i, cand, t, depth)
                k = int(np.argmax(score))
            elif mode == "pilot":
                d, score = self._pilot(i, cand, t)
                k = int(np.argmax(score))
            else:
                d = self.w2 * self.field.gains(i, cand) + self.gw * self.step_gain[i][t, cand]
                self.evaluations += cand.size
                if mode == "greedy":
                    k = int(np.argmax(d))
                elif mode == "random":
                    k = int(self.rng.integers(cand.size))
                else:
                    top = np.argsort(-d)[:3]
                    k = int(top[self.rng.integers(top.size)])
            self._append(i, int(cand[k]))
            run += float(d[k])
            if run > best + 1e-12:
                best, best_len = run, len(path)
        if mode in ("random", "top3"):
            return run
        while len(path) > best_len:
            run += self._pop(i)
        return run

    # ------------------------------------------------------------------ moves
    def _tol(self) -> float:
        return 1e-10 * (1.0 + abs(self.value))

    def _try_suffix(self, i: int, j: int, mode: str = "look") -> bool:
        """Re-grow robot i's path after ``p_{j-1}`` by ``mode``; keep it if J improves."""
        ws = self.windows[i]
        grid = self.field.grid()
        saved = grid[ws].copy()
        old = list(self.paths[i])
        m_old = self.m[i].copy() if self.pi is not None else None
        delta = 0.0
        while len(self.paths[i]) > j:
            delta += self._pop(i)
        delta += self.grow(i, mode, depth=self.depth)
        if delta > self._tol() and self.paths[i] != old:
            self.value += delta
            return True
        # restore exactly
        for c in self.paths[i][j:]:
            self._set_cell(i, c, False)
        for c in old[j:]:
            self._set_cell(i, c, True)
        self.paths[i] = old
        grid[ws] = saved
        if m_old is not None:
            self.m[i] = m_old
        return False

    def _common(self, cand: np.ndarray, other: int) -> np.ndarray:
        """Cells of ``cand`` that are 8-neighbours of cell ``other``."""
        d = np.maximum(np.abs(self.X[cand] - self.X[other]), np.abs(self.Y[cand] - self.Y[other]))
        return cand[d == 1]

    def _try_waypoint(self, i: int, j: int) -> bool:
        path = self.paths[i]
        c_old, prev, nxt = path[j], path[j - 1], path[j + 1]
        cand = self.nbr[prev]
        cand = self._common(cand[~self.block[cand]], nxt)
        if self.owned is not None and cand.size:
            base = self.m[i, self.owned] - self.pi[self.owned, j, c_old]
            ok = (base[None, :] + self.pi_t[j][np.ix_(cand, self.owned)] <= self.eps).all(axis=1)
            cand = cand[ok]
        if cand.size == 0:
            return False
        self.field.unscan(i, c_old)
        g_old = self.field.gain(i, c_old)
        d = (self.w2 * (self.field.gains(i, cand) - g_old)
             + self.gw * (self.step_gain[i][j, cand] - self.step_gain[i][j, c_old]))
        self.evaluations += cand.size
        k = int(np.argmax(d))
        if d[k] > self._tol():
            c = int(cand[k])
            self.field.scan(i, c)
            path[j] = c
            self._set_cell(i, c_old, False)
            self._set_cell(i, c, True)
            if self.pi is not None:
                self.m[i] += self.pi[:, j, c] - self.pi[:, j, c_old]
            self.value += float(d[k])
            return True
        self.field.scan(i, c_old)
        return False

    def _shift_grade(self, i: int, cells: Sequence[int], t0: int, shift: int) -> float:
        """Grade change (times the weight) when ``cells``, now at steps t0.., move by ``shift``."""
        if not cells:
            return 0.0
        r = self.rho[i][np.asarray(cells)]
        t = np.arange(t0, t0 + len(cells))
        return self.gw * self.c2 * float(r @ (self.lamp[t + shift] - self.lamp[t]))

    def _try_insert(self, i: int, j: int) -> bool:
        path = self.paths[i]
        if len(path) > self.h:
            return False
        prev, nxt = path[j - 1], path[j]
        cand = self.nbr[prev]
        cand = self._common(cand[~self.block[cand]], nxt)
        if cand.size == 0:
            return False
        shift = self._shift_grade(i, path[j:], j, 1)
        d = self.w2 * self.field.gains(i, cand) + self.gw * self.step_gain[i][j, cand] + shift
        self.evaluations += cand.size
        for k in np.argsort(-d):
            if d[k] <= self._tol():
                return False
            c = int(cand[k])
            new = path[:j] + [c] + path[j:]
            if not self._path_chance_ok(i, new):
                continue
            self.field.scan(i, c)
            self.paths[i] = new
            self._set_cell(i, c, True)
            if self.pi is not None:
                self.m[i] = self._meeting(new)
            self.value += float(d[k])
            return True
        return False

    def _try_delete(self, i: int, j: int) -> bool:
        path = self.paths[i]
        prev, c, nxt = path[j - 1], path[j], path[j + 1]
        if max(abs(self.X[prev] - self.X[nxt]), abs(self.Y[prev] - self.Y[nxt])) != 1:
            return False
        new = path[:j] + path[j + 1:]
        if not self._path_chance_ok(i, new):
            return False
        self.field.unscan(i, c)
        d = (-self.w2 * self.field.gain(i, c) - self.gw * self.step_gain[i][j, c]
             + self._shift_grade(i, path[j + 1:], j + 1, -1))
        self.evaluations += 1
        if d > self._tol():
            self.paths[i] = new
            self._set_cell(i, c, False)
            if self.pi is not None:
                self.m[i] = self._meeting(new)
            self.value += d
            return True
        self.field.scan(i, c)
        return False

    def _try_cut(self, i: int, j: int, k: int) -> bool:
        """Drop the loop ``p_j .. p_{j+k-1}`` (its ends adjacent); re-grow the tail by "look"."""
        path = self.paths[i]
        if j + k >= len(path):
            return False
        prev, nxt = path[j - 1], path[j + k]
        if max(abs(self.X[prev] - self.X[nxt]), abs(self.Y[prev] - self.Y[nxt])) != 1:
            return False
        new = path[:j] + path[j + k:]
        if not self._path_chance_ok(i, new):
            return False
        ws = self.windows[i]
        grid = self.field.grid()
        saved = grid[ws].copy()
        old = list(path)
        m_old = self.m[i].copy() if self.pi is not None else None
        loss = 0.0
        for c in old[j:j + k]:
            self.field.unscan(i, c)
            loss += self.field.gain(i, c)
            self._set_cell(i, c, False)
        self.paths[i] = new
        n_new = len(new)
        if self.pi is not None:
            self.m[i] = self._meeting(new)
        delta = (-self.w2 * loss + self.gw * (self._grade(i, new) - self._grade(i, old))
                 + self.grow(i, "look", depth=self.depth))
        self.evaluations += 1
        if delta > self._tol():
            self.value += delta
            return True
        for c in self.paths[i][n_new:]:
            self._set_cell(i, c, False)
        for c in old[j:j + k]:
            self._set_cell(i, c, True)
        self.paths[i] = old
        grid[ws] = saved
        if m_old is not None:
            self.m[i] = m_old
        return False

    def _grade(self, i: int, cells: Sequence[int]) -> float:
        """g(P) of eq. 7 for flat cells (``p_0`` first)."""
        return -self.c1 * len(cells) + self.c2 * float(self.lamp[:len(cells)] @ self.rho[i][cells])

    def _try_reverse(self, i: int) -> bool:
        path = self.paths[i]
        n = len(path)
        X, Y = self.X, self.Y
        adj = (lambda a, b: max(abs(X[a] - X[b]), abs(Y[a] - Y[b])) == 1)
        rho = self.rho[i]
        for a in range(1, n - 1):
            for b in range(a + 1, n):
                if not adj(path[a - 1], path[b]) or (b < n - 1 and not adj(path[a], path[b + 1])):
                    continue
                seg = np.asarray(path[a:b + 1])
                lam = self.lamp[a:b + 1]
                d = self.gw * self.c2 * float(lam @ (rho[seg[::-1]] - rho[seg]))
                self.evaluations += 1
                if d > self._tol():
                    new = path[:a] + path[a:b + 1][::-1] + path[b + 1:]
                    if not self._path_chance_ok(i, new):
                        continue
                    self.paths[i] = new
                    if self.pi is not None:
                        self.m[i] = self._meeting(new)
                    self.value += d
                    return True
        return False

    def _pair_values(self, i: int, prev: int, nxt: int, t: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All two-cell connections prev -> c1 (step t) -> c2 (step t + 1) -> nxt and their J.

        Returns ``c1`` (K,), ``c2`` (K, 8) and the marginal J (K, 8), -inf where
        ``c2`` is not allowed.
        """
        cand = self.nbr[prev]
        cand = cand[~self.block[cand]]
        if cand.size == 0:
            return cand, np.zeros((0, 8), dtype=np.int64), np.zeros((0, 8))
        g1, g2 = self.field.two_step_gains(i, cand)
        c2 = self.nbr8[cand]
        ok = c2 >= 0
        ok[ok] = ~self.block[c2[ok]]
        c2c = np.maximum(c2, 0)
        ok &= np.maximum(np.abs(self.X[c2c] - self.X[nxt]), np.abs(self.Y[c2c] - self.Y[nxt])) == 1
        sg = self.step_gain[i]
        val = self.w2 * (g1[:, None] + g2) + self.gw * (sg[t, cand][:, None] + sg[t + 1, c2c])
        self.evaluations += int(ok.sum())
        return cand, c2, np.where(ok, val, -np.inf)

    def _try_reroute(self, i: int, j: int, k: int) -> bool:
        """Replace ``p_j .. p_{j+k-1}`` (k = 2 or 3) by the best k-cell connection of its ends."""
        path = self.paths[i]
        if j + k >= len(path):
            return False
        old = path[j:j + k]
        prev, nxt = path[j - 1], path[j + k]
        loss = 0.0
        for c in reversed(old):
            self.field.unscan(i, c)
            loss += self.field.gain(i, c)
            self._set_cell(i, c, False)
        sg = self.step_gain[i]
        base = self.w2 * loss + self.gw * float(sum(sg[j + s, c] for s, c in enumerate(old)))
        options: list[tuple[float, list[int]]] = []
        if k == 2:
            c1, c2, val = self._pair_values(i, prev, nxt, j)
            for a, b in zip(*np.nonzero(val > base + self._tol())):
                options.append((float(val[a, b]), [int(c1[a]), int(c2[a, b])]))
        else:
            first = self.nbr[prev]
            first = first[~self.block[first]]
            for c in first:
                c = int(c)
                d1 = self.w2 * self.field.gain(i, c) + self.gw * float(sg[j, c])
                self.field.scan(i, c)
                self._set_cell(i, c, True)
                c1, c2, val = self._pair_values(i, c, nxt, j + 1)
                self.field.unscan(i, c)
                self._set_cell(i, c, False)
                for a, b in zip(*np.nonzero(d1 + val > base + self._tol())):
                    options.append((d1 + float(val[a, b]), [c, int(c1[a]), int(c2[a, b])]))
        options.sort(key=lambda o: -o[0])
        chosen = old
        gain = 0.0
        for v, seq in options:
            new = path[:j] + seq + path[j + k:]
            if self._path_chance_ok(i, new):
                chosen, gain = seq, v - base
                break
        for c in chosen:
            self.field.scan(i, c)
            self._set_cell(i, c, True)
        if chosen is old:
            return False
        self.paths[i] = path[:j] + chosen + path[j + k:]
        if self.pi is not None:
            self.m[i] = self._meeting(self.paths[i])
        self.value += gain
        return True

    def improve_robot(self, i: int) -> bool:
        """One pass of every neighbourhood over robot i; True if J improved."""
        improved = False
        self._context(i)
        j = 1
        while j <= len(self.paths[i]) and not self.timed_out():
            improved |= self._try_suffix(i, j)
            j += 1
        j = 1
        while j < len(self.paths[i]) - 1:
            improved |= self._try_waypoint(i, j)
            j += 1
        j = 1
        while j < len(self.paths[i]):
            if self._try_insert(i, j) or j < len(self.paths[i]) - 1 and self._try_delete(i, j):
                improved = True
            j += 1
        for k in (2, 3):
            j = 1
            while j + k < len(self.paths[i]):
                improved |= self._try_reroute(i, j, k)
                j += 1
        for k in (1, 2, 3):
            j = 1
            while j + k < len(self.paths[i]):
                improved |= self._try_cut(i, j, k)
                j += 1
        improved |= self._try_reverse(i)
        return improved

    def timed_out(self) -> bool:
        return time.perf_counter() >= self.deadline

    def polish(self) -> float:
        """Re-plan each robot from scratch by the pilot rule (others fixed), descend; repeat."""
        while not self.timed_out():
            improved = False
            for i in range(self.n):
                self._context(i)
                improved |= self._try_suffix(i, 1, "pilot")
            if not improved:
                break
            self.descend()
        self.field.reset(self.paths)
        self.value = self.full_value()
        return self.value

    def descend(self) -> float:
        """First-improvement descent over all robots to a local optimum; J recomputed exactly."""
        while not self.timed_out():
            improved = False
            for i in range(self.n):
                improved |= self.improve_robot(i)
            if not improved:
                break
        self.field.reset(self.paths)
        self.value = self.full_value()
        return self.value

    # ------------------------------------------------------------------ starts and kicks
    def greedy_start(self, order: Sequence[int], mode: str = "greedy") -> list[list[int]]:
        """Paths grown robot by robot in ``order`` (the others as grown so far) by ``mode``
        (a growth rule of :meth:`grow`, or "joint": the pilot rule whose completions
        also grow the robots not planned yet)."""
        self.load([[s] for s in self.starts])
        self.joint_pilot = mode == "joint"
        for i in order:
            self._context(i)
            self.value += self.grow(i, "pilot" if mode == "joint" else mode, depth=self.depth)
        self.joint_pilot = False
        return self.snapshot()

    def random_start(self) -> list[list[int]]:
        """Random walks of random length, robot by robot."""
        self.load([[s] for s in self.starts])
        for i in range(self.n):
            self._context(i)
            self.grow(i, "random", target=int(self.rng.integers(2, self.h + 2)))
        self.field.reset(self.paths)
        self.value = self.full_value()
        return self.snapshot()

    def kick(self, two_robot: float) -> None:
        """Re-grow a random suffix of one (or two) robots (see the module docstring)."""
        robots = [int(self.rng.integers(self.n))]
        if self.n > 1 and self.rng.random() < two_robot:
            other = int(self.rng.integers(self.n - 1))
            robots.append(other + (other >= robots[0]))
        for i in robots:
            self._context(i)
            j = int(self.rng.integers(1, len(self.paths[i]) + 1))
            while len(self.paths[i]) > j:
                self._pop(i)
            u = self.rng.random()
            if self.kick_mode == "prefix" and u < 0.5:
                self.grow(i, "random", target=j + int(self.rng.integers(1, 3)))
                self.grow(i, "greedy")
            elif u < 0.5:
                self.grow(i, "random", target=int(self.rng.integers(j, self.h + 2)))
            else:
                self.grow(i, "top3", target=int(self.rng.integers(j, self.h + 2)))
        self.field.reset(self.paths)
        self.value = self.full_value()


class IteratedLocalSearchSolver(Solver):
    """Iterated local search with exact incremental J (see the module docstring)."""

    name: ClassVar[str] = "search"
    description: ClassVar[str] = "iterated local search on the exact J (multi-start, anytime)"
    requires: ClassVar[tuple[str, ...]] = ()
    gives_bound: ClassVar[bool] = False
    exact: ClassVar[bool] = False
    supports_chance: ClassVar[bool] = True
    anytime: ClassVar[bool] = True

    def __init__(self, **options) -> None:
        super().__init__(**options)
        self.settings = SearchOptions.from_dict(self.options)

    def _solve(self, problem: SupervisorProblem, warm_start: Sequence[np.ndarray] | None,
               time_limit_s: float, t0: float) -> SolveResult:
        opt = self.settings
        deadline = t0 + max(float(time_limit_s), 0.0) * 0.97 - 0.002
        rng = np.random.default_rng(opt.seed)
        warm = repair(problem, warm_start)
        ev_warm = evaluate(problem, warm)
        ls = LocalSearch(problem, rng, deadline, opt)
        best, best_j = ls.flat(warm), -np.inf
        n_starts = 0

        def consider(paths: list[list[int]]) -> None:
            nonlocal best, best_j
            if ls.value > best_j:
                best, best_j = [list(c) for c in paths], ls.value

        fwd, rev = list(range(ls.n)), list(range(ls.n - 1, -1, -1))
        if opt.construct == "both":
            built = [("pilot", fwd), ("joint", rev), ("pilot", rev), ("joint", fwd)]
        else:
            built = [(opt.construct, fwd), (opt.construct, rev)]
        if ls.n == 1:
            built = built[:1]
        starts = [lambda: ls.flat(warm)]
        starts += [lambda m=m, o=o: ls.greedy_start(o, m) for m, o in built]
        starts += [lambda: [[s] for s in ls.starts]] + [ls.random_start] * opt.random_starts
        for make in starts:
            if n_starts and ls.timed_out():
                break
            ls.load(make())
            ls.descend()
            consider(ls.paths)
            n_starts += 1
        if not ls.timed_out():
            ls.load(best)
            ls.polish()
            consider(ls.paths)
        current, current_j = [list(c) for c in best], best_j
        iterations, since_best = 0, 0
        limit = opt.max_iterations
        while not ls.timed_out() and (limit is None or iterations < limit):
            iterations += 1
            if since_best >= opt.restart_after:
                ls.load(ls.random_start())
                since_best = 0
            else:
                ls.load(current)
                ls.kick(opt.two_robot_kick)
            ls.descend()
            if ls.value > best_j + 1e-12 * (1 + abs(best_j)):
                ls.polish()
                since_best = 0
            else:
                since_best += 1
            consider(ls.paths)
            if ls.value > current_j or rng.random() < opt.accept_worse:
                current, current_j = ls.snapshot(), ls.value

        paths = ls.arrays(best)
        ev = evaluate(problem, paths)
        msg = f"{n_starts} starts, {iterations} kicks, {ls.evaluations} candidate evaluations"
        if ev.violations or ev.objective < ev_warm.objective:
            if ev.violations:
                msg += f"; search result infeasible ({'; '.join(ev.violations)}), warm start kept"
            paths, ev = warm, ev_warm
        wall = time.perf_counter() - t0
        timed = opt.max_iterations is None or iterations < opt.max_iterations
        status = SolveStatus.TIME_LIMIT if timed else SolveStatus.FEASIBLE
        return SolveResult(status, tuple(paths), ev.objective, None, wall, iterations, self.name,
                           msg, {"starts": n_starts, "candidate_evaluations": ls.evaluations,
                                 "model_objective": best_j})
