"""The neighbourhoods of a path search and the descent over them.

Each move changes one robot's path with the others fixed, computes its change of
J exactly and incrementally, and is kept only if J improves (first improvement):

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

:meth:`Descent.descend` applies them to every robot until none improves;
:meth:`Descent.polish` re-plans each robot from scratch by the pilot rule (the
others fixed) and descends again, until that gains nothing.
"""

from __future__ import annotations

import numpy as np
from saropt.solvers.growth import Growth
from saropt.solvers.search_state import SearchState

__all__ = ["Descent"]


class Descent:
    """First-improvement descent over the neighbourhoods of the module docstring."""

    def __init__(self, state: SearchState, growth: Growth) -> None:
        self.state = state
        self.growth = growth

    # ------------------------------------------------------------------ descent
    def descend(self) -> float:
        """Improve every robot until no move improves J; J recomputed exactly."""
        s = self.state
        while not s.stop():
            improved = False
            for i in range(s.n):
                improved |= self.improve_robot(i)
            if not improved:
                break
        return s.recompute()

    def polish(self) -> float:
        """Re-plan each robot by the pilot rule (others fixed), descend; repeat while it gains."""
        s = self.state
        while not s.stop():
            improved = False
            for i in range(s.n):
                s.focus(i)
                improved |= self.try_suffix(i, 1, "pilot")
            if not improved:
                break
            self.descend()
        return s.recompute()

    def improve_robot(self, i: int) -> bool:
        """One pass of every neighbourhood over robot i; True if J improved."""
        s = self.state
        improved = False
        s.focus(i)
        j = 1
        while j <= len(s.paths[i]) and not s.stop():
            improved |= self.try_suffix(i, j)
            j += 1
        j = 1
        while j < len(s.paths[i]) - 1:
            improved |= self.try_waypoint(i, j)
            j += 1
        j = 1
        while j < len(s.paths[i]):
            if self.try_insert(i, j) or j < len(s.paths[i]) - 1 and self.try_delete(i, j):
                improved = True
            j += 1
        for k in (2, 3):
            j = 1
            while j + k < len(s.paths[i]):
                improved |= self.try_reroute(i, j, k)
                j += 1
        for k in (1, 2, 3):
            j = 1
            while j + k < len(s.paths[i]):
                improved |= self.try_cut(i, j, k)
                j += 1
        improved |= self.try_reverse(i)
        return improved

    # ------------------------------------------------------------------ moves
    def try_suffix(self, i: int, j: int, mode: str = "look") -> bool:
        """Re-grow robot i's path after ``p_{j-1}`` by ``mode``; keep it if J improves."""
        s = self.state
        snap = s.save_robot(i)
        delta = 0.0
        while len(s.paths[i]) > j:
            delta += s.pop(i)
        delta += self.growth.grow(i, mode, depth=self.growth.depth)
        if delta > s.tol() and s.paths[i] != snap[0]:
            s.value += delta
            return True
        s.restore_robot(i, snap)
        return False

    def _common(self, cand: np.ndarray, other: int) -> np.ndarray:
        """Cells of ``cand`` that are 8-neighbours of cell ``other``."""
        s = self.state
        g = s.grid
        d = np.maximum(np.abs(g.X[cand] - g.X[other]), np.abs(g.Y[cand] - g.Y[other]))
        return cand[d == 1]

    def try_waypoint(self, i: int, j: int) -> bool:
        """Move ``p_j`` to the best other common neighbour of ``p_{j-1}`` and ``p_{j+1}``."""
        s = self.state
        path = s.paths[i]
        c_old, prev, nxt = path[j], path[j - 1], path[j + 1]
        cand = s.grid.nbr[prev]
        cand = self._common(cand[~s.block[cand]], nxt)
        if s.owned is not None and cand.size:
            base = s.m[i, s.owned] - s.pi[s.owned, j, c_old]
            ok = (base[None, :] + s.pi_t[j][np.ix_(cand, s.owned)] <= s.eps).all(axis=1)
            cand = cand[ok]
        if cand.size == 0:
            return False
        s.field.unscan(i, c_old)
        g_old = s.field.gain(i, c_old)
        d = (s.w2 * (s.field.gains(i, cand) - g_old)
             + s.gw * (s.step_gain[i][j, cand] - s.step_gain[i][j, c_old]))
        s.evaluations += cand.size
        k = int(np.argmax(d))
        if d[k] > s.tol():
            c = int(cand[k])
            s.field.scan(i, c)
            path[j] = c
            s.set_cell(i, c_old, False)
            s.set_cell(i, c, True)
            if s.pi is not None:
                s.m[i] += s.pi[:, j, c] - s.pi[:, j, c_old]
            s.value += float(d[k])
            return True
        s.field.scan(i, c_old)
        return False

    def try_insert(self, i: int, j: int) -> bool:
        """Insert the best detour cell between ``p_{j-1}`` and ``p_j``."""
        s = self.state
        path = s.paths[i]
        if len(path) > s.h:
            return False
        prev, nxt = path[j - 1], path[j]
        cand = s.grid.nbr[prev]
        cand = self._common(cand[~s.block[cand]], nxt)
        if cand.size == 0:
            return False
        d = s.marginal(i, cand, j) + s.shift_grade(i, path[j:], j, 1)
        for k in np.argsort(-d):
            if d[k] <= s.tol():
                return False
            c = int(cand[k])
            new = path[:j] + [c] + path[j:]
            if not s.path_chance_ok(i, new):
                continue
            s.field.scan(i, c)
            s.paths[i] = new
            s.set_cell(i, c, True)
            s.set_meeting(i)
            s.value += float(d[k])
            return True
        return False

    def try_delete(self, i: int, j: int) -> bool:
        """Drop ``p_j`` if its neighbours on the path are adjacent."""
        s = self.state
        path = s.paths[i]
        c = path[j]
        if not s.grid.adjacent(path[j - 1], path[j + 1]):
            return False
        new = path[:j] + path[j + 1:]
        if not s.path_chance_ok(i, new):
            return False
        s.field.unscan(i, c)
        d = (-s.w2 * s.field.gain(i, c) - s.gw * s.step_gain[i][j, c]
             + s.shift_grade(i, path[j + 1:], j + 1, -1))
        s.evaluations += 1
        if d > s.tol():
            s.paths[i] = new
            s.set_cell(i, c, False)
            s.set_meeting(i)
            s.value += d
            return True
        s.field.scan(i, c)
        return False

    def try_cut(self, i: int, j: int, k: int) -> bool:
        """Drop the loop ``p_j .. p_{j+k-1}`` (its ends adjacent); re-grow the tail by "look"."""
        s = self.state
        path = s.paths[i]
        if j + k >= len(path) or not s.grid.adjacent(path[j - 1], path[j + k]):
            return False
        new = path[:j] + path[j + k:]
        if not s.path_chance_ok(i, new):
            return False
        snap = s.save_robot(i)
        old = snap[0]
        loss = 0.0
        for c in old[j:j + k]:
            s.field.unscan(i, c)
            loss += s.field.gain(i, c)
            s.set_cell(i, c, False)
        s.paths[i] = new
        s.set_meeting(i)
        delta = (-s.w2 * loss + s.gw * (s.grade(i, new) - s.grade(i, old))
                 + self.growth.grow(i, "look", depth=self.growth.depth))
        s.evaluations += 1
        if delta > s.tol():
            s.value += delta
            return True
        s.restore_robot(i, snap)
        return False

    def try_reverse(self, i: int) -> bool:
        """2-opt: reverse ``p_a .. p_b`` where the ends stay adjacent, if that raises the grade."""
        s = self.state
        path = s.paths[i]
        n = len(path)
        rho = s.rho[i]
        for a in range(1, n - 1):
            for b in range(a + 1, n):
                if not s.grid.adjacent(path[a - 1], path[b]) or (
                        b < n - 1 and not s.grid.adjacent(path[a], path[b + 1])):
                    continue
                seg = np.asarray(path[a:b + 1])
                d = s.gw * s.c2 * float(s.lamp[a:b + 1] @ (rho[seg[::-1]] - rho[seg]))
                s.evaluations += 1
                if d > s.tol():
                    new = path[:a] + path[a:b + 1][::-1] + path[b + 1:]
                    if not s.path_chance_ok(i, new):
                        continue
                    s.paths[i] = new
                    s.set_meeting(i)
                    s.value += d
                    return True
        return False

    def _pair_values(self, i: int, prev: int, nxt: int, t: int
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All two-cell connections prev -> c1 (step t) -> c2 (step t + 1) -> nxt and their J.

        Returns ``c1`` (K,), ``c2`` (K, 8) and the marginal J (K, 8), -inf where
        ``c2`` is not allowed.
        """
        s = self.state
        cand = s.grid.nbr[prev]
        cand = cand[~s.block[cand]]
        if cand.size == 0:
            return cand, np.zeros((0, 8), dtype=np.int64), np.zeros((0, 8))
        g1, g2 = s.field.two_step_gains(i, cand)
        c2 = s.grid.nbr8[cand]
        ok = c2 >= 0
        ok[ok] = ~s.block[c2[ok]]
        c2c = np.maximum(c2, 0)
        g = s.grid
        ok &= np.maximum(np.abs(g.X[c2c] - g.X[nxt]), np.abs(g.Y[c2c] - g.Y[nxt])) == 1
        sg = s.step_gain[i]
        val = s.w2 * (g1[:, None] + g2) + s.gw * (sg[t, cand][:, None] + sg[t + 1, c2c])
        s.evaluations += int(ok.sum())
        return cand, c2, np.where(ok, val, -np.inf)

    def _connections(self, i: int, prev: int, nxt: int, j: int, k: int,
                     threshold: float) -> list[tuple[float, list[int]]]:
        """Every k-cell connection (k = 2 or 3) of prev and nxt from step j worth more than
        ``threshold``, with its J; robot i's old cells are already taken off."""
        s = self.state
        out: list[tuple[float, list[int]]] = []
        if k == 2:
            c1, c2, val = self._pair_values(i, prev, nxt, j)
            for a, b in zip(*np.nonzero(val > threshold)):
                out.append((float(val[a, b]), [int(c1[a]), int(c2[a, b])]))
            return out
        first = s.grid.nbr[prev]
        first = first[~s.block[first]]
        sg = s.step_gain[i]
        for c in first:
            c = int(c)
            d1 = s.w2 * s.field.gain(i, c) + s.gw * float(sg[j, c])
            s.field.scan(i, c)
            s.set_cell(i, c, True)
            c1, c2, val = self._pair_values(i, c, nxt, j + 1)
            s.field.unscan(i, c)
            s.set_cell(i, c, False)
            for a, b in zip(*np.nonzero(d1 + val > threshold)):
                out.append((d1 + float(val[a, b]), [c, int(c1[a]), int(c2[a, b])]))
        return out

    def try_reroute(self, i: int, j: int, k: int) -> bool:
        """Replace ``p_j .. p_{j+k-1}`` (k = 2 or 3) by the best k-cell connection of its ends."""
        s = self.state
        path = s.paths[i]
        if j + k >= len(path):
            return False
        old = path[j:j + k]
        prev, nxt = path[j - 1], path[j + k]
        loss = 0.0
        for c in reversed(old):
            s.field.unscan(i, c)
            loss += s.field.gain(i, c)
            s.set_cell(i, c, False)
        sg = s.step_gain[i]
        base = s.w2 * loss + s.gw * float(sum(sg[j + t, c] for t, c in enumerate(old)))
        options = self._connections(i, prev, nxt, j, k, base + s.tol())
        options.sort(key=lambda o: -o[0])
        chosen, gain = old, 0.0
        for v, seq in options:
            if s.path_chance_ok(i, path[:j] + seq + path[j + k:]):
                chosen, gain = seq, v - base
                break
        for c in chosen:
            s.field.scan(i, c)
            s.set_cell(i, c, True)
        if chosen is old:
            return False
        s.paths[i] = path[:j] + chosen + path[j + k:]
        s.set_meeting(i)
        s.value += gain
        return True
