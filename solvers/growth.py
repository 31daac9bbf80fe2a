"""Growth rules: how a path search extends one robot's path, cell by cell, on the exact J.

- *greedy*: the cell with the best marginal J;
- *look*: the first step of the best sequence of ``depth`` (1-3) steps, whose
  gains are computed exactly on the field each sequence would see (the gains of
  all second steps after all first steps are one matrix product,
  :meth:`~saropt.formulations.repair.ScanField.two_step_gains`);
- *pilot*: the step whose "look" completion (depth ``pilot_depth``) to the
  horizon is best; the *joint* pilot also completes, greedily, the robots not
  planned yet (still at ``p_0``), so a robot does not grab a region another robot
  is better placed to cover;
- *random* and *top3* (uniform among the three best marginal J): for kicks.

Greedy, look and pilot grow to the horizon and keep the best prefix, so they also
shorten; the random rules stop at a target length and keep everything.
"""

from __future__ import annotations

import numpy as np
from saropt.errors import InputError
from saropt.solvers.search_state import SearchState

__all__ = ["GROWTH_RULES", "Growth"]

GROWTH_RULES = ("greedy", "look", "pilot", "random", "top3")


class Growth:
    """The growth rules on one :class:`SearchState` (see the module docstring).

    ``joint``: the pilot rule also completes the robots not planned yet.
    """

    def __init__(self, state: SearchState, depth: int = 2, pilot_depth: int = 3) -> None:
        self.state = state
        self.depth = depth
        self.pilot_depth = pilot_depth
        self.joint = False

    def grow(self, i: int, mode: str = "greedy", target: int | None = None,
             depth: int = 1) -> float:
        """Extend robot i's path by rule ``mode`` and return the change of J.

        ``depth`` is the look-ahead of "look"; ``target`` the length (cells) the
        random rules stop at (default: the horizon).
        """
        s = self.state
        path = s.paths[i]
        run, best, best_len = 0.0, 0.0, len(path)
        stop = s.h + 1 if target is None else min(target, s.h + 1)
        while len(path) < stop:
            t = len(path)
            cand = s.candidates(i, path[-1], t)
            if cand.size == 0:
                break
            d, k = self._choose(i, cand, t, mode, depth)
            s.append(i, int(cand[k]))
            run += float(d[k])
            if run > best + 1e-12:
                best, best_len = run, len(path)
        if mode in ("random", "top3"):
            return run
        while len(path) > best_len:
            run += s.pop(i)
        return run

    def _choose(self, i: int, cand: np.ndarray, t: int, mode: str,
                depth: int) -> tuple[np.ndarray, int]:
        """The marginal J of every candidate and the index the rule picks."""
        s = self.state
        if mode == "look":
            d, score = self.lookahead(i, cand, t, depth)
            return d, int(np.argmax(score))
        if mode == "pilot":
            d, score = self.pilot(i, cand, t)
            return d, int(np.argmax(score))
        d = s.marginal(i, cand, t)
        if mode == "greedy":
            return d, int(np.argmax(d))
        if mode == "random":
            return d, int(s.rng.integers(cand.size))
        if mode == "top3":
            top = np.argsort(-d)[:3]
            return d, int(top[s.rng.integers(top.size)])
        raise InputError(f"unknown growth rule {mode!r}; known: {', '.join(GROWTH_RULES)}")

    def two_step(self, i: int, cand: np.ndarray, t: int) -> tuple[np.ndarray, np.ndarray]:
        """Marginal J of each candidate at step t, and that plus the best next step (if > 0)."""
        s = self.state
        g1, g2 = s.field.two_step_gains(i, cand)
        d1 = s.w2 * g1 + s.gw * s.step_gain[i][t, cand]
        s.evaluations += cand.size
        if t >= s.h:
            return d1, d1
        nxt = s.grid.nbr8[cand]
        ok = nxt >= 0
        ok[ok] = ~s.block[nxt[ok]]
        d2 = np.where(ok, s.w2 * g2 + s.gw * s.step_gain[i][t + 1, np.maximum(nxt, 0)], -np.inf)
        s.evaluations += int(ok.sum())
        return d1, d1 + np.maximum(d2.max(axis=1), 0.0)

    def lookahead(self, i: int, cand: np.ndarray, t: int,
                  depth: int) -> tuple[np.ndarray, np.ndarray]:
        """Marginal J of each candidate at step t and the best J of up to ``depth`` steps from it.

        Exact for the scans (every sequence's gains are computed on the field it
        would see); chance constraints are checked only for the step taken.
        """
        s = self.state
        if depth <= 1:
            d = s.marginal(i, cand, t)
            return d, d
        if depth == 2 or t >= s.h - 1:
            return self.two_step(i, cand, t)
        d1 = s.marginal(i, cand, t)
        score = d1.copy()
        for k, c in enumerate(cand):
            c = int(c)
            nxt = s.grid.nbr8[c]
            nxt = nxt[nxt >= 0]
            nxt = nxt[~s.block[nxt]]
            if nxt.size == 0:
                continue
            s.field.scan(i, c)
            was = s.block[c]
            s.block[c] = True
            _, s2 = self.two_step(i, nxt, t + 1)
            s.block[c] = was
            s.field.unscan(i, c)
            score[k] += max(float(s2.max()), 0.0)
        return d1, score

    def pilot(self, i: int, cand: np.ndarray, t: int) -> tuple[np.ndarray, np.ndarray]:
        """Marginal J of each candidate at step t and that plus its best "look" completion."""
        s = self.state
        d = s.marginal(i, cand, t)
        score = d.copy()
        if s.stop():
            return d, score
        path = s.paths[i]
        later = [k for k in range(s.n) if k != i and len(s.paths[k]) == 1] if self.joint else []
        for k, c in enumerate(cand):
            s.append(i, int(c))
            score[k] += self.grow(i, "look", depth=self.pilot_depth)
            if later:
                score[k] += self._complete_greedily(later)
                s.focus(i)
            while len(path) > t:
                s.pop(i)
        return d, score

    def _complete_greedily(self, robots: list[int]) -> float:
        """J that greedy paths of ``robots`` (at ``p_0`` now) would add; the state is restored."""
        s = self.state
        total = 0.0
        for r in robots:
            s.focus(r)
            total += self.grow(r, "greedy")
        for r in robots:
            while len(s.paths[r]) > 1:
                s.pop(r)
        return total
