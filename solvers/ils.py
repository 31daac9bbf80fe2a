"""Iterated local search on the exact J: multi-start, descent, kicks.

Starts: the warm start; constructions robot by robot (the later robots seeing the
earlier ones' paths) by a growth rule of :mod:`saropt.solvers.growth` -- with
``construction="both"`` the pilot and the joint pilot rule, each in both robot
orders; the stay paths; and ``random_starts`` random walks.  Each is improved to
a local optimum (:class:`~saropt.solvers.neighbourhoods.Descent`); the best is
polished.  Then, ``max_iterations`` times, from the current solution: *kick* one
robot (two with probability ``two_robot_kick``) -- cut its path at a random step
and re-grow it, half of the kicks by a randomised-greedy suffix (uniform among
the three best cells), the other half by one or two random steps then greedy
growth (``kick="prefix"``) or a random suffix (``kick="suffix"``) -- descend,
polish a new best, and accept the result if better (or, with probability
``accept_worse``, anyway); after ``restart_after`` kicks without a new best,
restart from a random walk.

Deterministic given the seed: the budget is the number of kicks, and the only
other stop is the opt-in wall clock (``stop``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field
from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.base import Paths
from saropt.solvers.growth import Growth
from saropt.solvers.neighbourhoods import Descent
from saropt.solvers.search_state import SearchState

__all__ = ["IlsParameters", "IlsRun", "IteratedLocalSearch"]

Depth = Literal[1, 2, 3]


class IlsParameters(BaseModel):
    """The iterated local search's settings (an options field group; see the module docstring)."""

    max_iterations: int = Field(100, ge=0, le=10**7, description="The work budget, in kicks.")
    random_starts: int = Field(2, ge=0, le=1000, description="Random-walk starts besides the "
                               "warm start, the stay paths and the constructions.")
    restart_after: int = Field(40, ge=1, description="Kicks without a new best before a "
                               "random restart.")
    accept_worse: float = Field(0.05, ge=0.0, le=1.0, description="Probability of moving on "
                                "from a worse local optimum.")
    two_robot_kick: float = Field(0.3, ge=0.0, le=1.0, description="Probability that a kick "
                                  "changes two robots, not one.")
    depth: Depth = Field(2, description="Look-ahead (1-3 steps) of the suffix re-growth in the "
                         "descent.")
    pilot_depth: Depth = Field(3, description="Look-ahead of the completions the pilot rule "
                               "compares.")
    construction: Literal["greedy", "look", "pilot", "joint", "both"] = Field(
        "both", description="Growth rule of the constructed starts.")
    kick: Literal["prefix", "suffix"] = Field("prefix", description="How half of the kicks "
                                              "re-grow a cut path: one or two random steps then "
                                              "greedy growth (prefix), or a random suffix.")


@dataclass(frozen=True)
class IlsRun:
    """The result of one run: the best paths, their J as the search computed it, and counts."""

    paths: Paths
    value: float
    starts: int
    kicks: int
    evaluations: int
    budget_exhausted: bool
    timed_out: bool


class IteratedLocalSearch:
    """One run of the search on one problem (see the module docstring)."""

    def __init__(self, problem: SupervisorProblem, params: IlsParameters, seed: int,
                 stop: Callable[[], bool] | None = None) -> None:
        self.params = params
        self.rng = np.random.default_rng(seed)
        self.state = SearchState(problem, self.rng, stop)
        self.growth = Growth(self.state, params.depth, params.pilot_depth)
        self.descent = Descent(self.state, self.growth)
        self.best: list[list[int]] = self.state.grid.stay()
        self.best_j = -np.inf

    # ------------------------------------------------------------------ starts and kicks
    def construct(self, order: list[int], mode: str) -> list[list[int]]:
        """Paths grown robot by robot in ``order`` by rule ``mode`` ("joint": the joint pilot)."""
        s = self.state
        s.load(s.grid.stay())
        self.growth.joint = mode == "joint"
        for i in order:
            s.focus(i)
            s.value += self.growth.grow(i, "pilot" if mode == "joint" else mode,
                                        depth=self.growth.depth)
        self.growth.joint = False
        return s.snapshot()

    def random_start(self) -> list[list[int]]:
        """Random walks of random length, robot by robot."""
        s = self.state
        s.load(s.grid.stay())
        for i in range(s.n):
            s.focus(i)
            self.growth.grow(i, "random", target=int(self.rng.integers(2, s.h + 2)))
        s.recompute()
        return s.snapshot()

    def kick(self) -> None:
        """Re-grow a random suffix of one (or two) robots (see the module docstring)."""
        s, rng = self.state, self.rng
        robots = [int(rng.integers(s.n))]
        if s.n > 1 and rng.random() < self.params.two_robot_kick:
            other = int(rng.integers(s.n - 1))
            robots.append(other + (other >= robots[0]))
        for i in robots:
            s.focus(i)
            j = int(rng.integers(1, len(s.paths[i]) + 1))
            while len(s.paths[i]) > j:
                s.pop(i)
            u = rng.random()
            if self.params.kick == "prefix" and u < 0.5:
                self.growth.grow(i, "random", target=j + int(rng.integers(1, 3)))
                self.growth.grow(i, "greedy")
            elif u < 0.5:
                self.growth.grow(i, "random", target=int(rng.integers(j, s.h + 2)))
            else:
                self.growth.grow(i, "top3", target=int(rng.integers(j, s.h + 2)))
        s.recompute()

    # ------------------------------------------------------------------ the run
    def _consider(self) -> None:
        if self.state.value > self.best_j:
            self.best, self.best_j = self.state.snapshot(), self.state.value

    def _start_makers(self, warm: list[list[int]]) -> list[Callable[[], list[list[int]]]]:
        n = self.state.n
        fwd, rev = list(range(n)), list(range(n - 1, -1, -1))
        if self.params.construction == "both":
            built = [("pilot", fwd), ("joint", rev), ("pilot", rev), ("joint", fwd)]
        else:
            built = [(self.params.construction, fwd), (self.params.construction, rev)]
        if n == 1:
            built = built[:1]
        makers: list[Callable[[], list[list[int]]]] = [lambda: warm]
        makers += [lambda m=m, o=o: self.construct(o, m) for m, o in built]
        makers += [self.state.grid.stay] + [self.random_start] * self.params.random_starts
        return makers

    def multi_start(self, warm: list[list[int]]) -> int:
        """Descend from every start and polish the best; the number of starts run."""
        s = self.state
        n_starts = 0
        for make in self._start_makers(warm):
            if n_starts and s.stop():
                break
            s.load(make())
            self.descent.descend()
            self._consider()
            n_starts += 1
        if not s.stop():
            s.load(self.best)
            self.descent.polish()
            self._consider()
        return n_starts

    def iterate(self) -> tuple[int, bool]:
        """The kicks from the best start; (kicks done, whether the budget ran out)."""
        s, p = self.state, self.params
        current, current_j = [list(c) for c in self.best], self.best_j
        kicks = since_best = 0
        while kicks < p.max_iterations and not s.stop():
            kicks += 1
            if since_best >= p.restart_after:
                s.load(self.random_start())
                since_best = 0
            else:
                s.load(current)
                self.kick()
            self.descent.descend()
            if s.value > self.best_j + 1e-12 * (1 + abs(self.best_j)):
                self.descent.polish()
                since_best = 0
            else:
                since_best += 1
            self._consider()
            if s.value > current_j or self.rng.random() < p.accept_worse:
                current, current_j = s.snapshot(), s.value
        return kicks, kicks >= p.max_iterations

    def run(self, warm: Paths) -> IlsRun:
        """Multi-start, then the kicks; the best paths found."""
        n_starts = self.multi_start(self.state.grid.flat(warm))
        kicks, exhausted = self.iterate()
        return IlsRun(tuple(self.state.grid.arrays(self.best)), float(self.best_j), n_starts, kicks,
                      self.state.evaluations, exhausted, not exhausted and self.state.stop())
