"""The victims' dynamics: random walk (section 2.3) and health, eq. 5-6."""

from __future__ import annotations

import numpy as np

from saropt.errors import InputError
from saropt.world.grid import NEIGHBOURS

__all__ = ["HealthTrajectory", "ReferenceWalk", "VictimWalk", "health_step", "neighbour_table",
           "walk_step"]

_STEPS = tuple(map(tuple, NEIGHBOURS.tolist()))


def health_step(h: np.ndarray, alpha: float, beta: float, gamma: float, critical: float) -> np.ndarray:
    """h(k+1) = max(h + dh, 0) with dh = -alpha if h >= h_crit else beta*h - gamma (eq. 5-6)."""
    h = np.asarray(h, dtype=float)
    if h.ndim == 0:
        return health_step(h.reshape(1), alpha, beta, gamma, critical)[0]
    dh = h * beta                                       # eq. 5: beta * h - gamma below h_crit,
    dh -= gamma
    np.putmask(dh, h >= critical, -alpha)               # -alpha from h_crit up
    dh += h
    return np.maximum(dh, 0.0, out=dh)                  # eq. 6


class HealthTrajectory:
    """Every victim's health by eq. 5-6 step after step, without the freeze: what
    :func:`health_step` applied once a step gives, bit for bit, computed ``block`` steps
    at a time (``critical > 0``).

    Without the freeze a victim's health depends on its initial health only.  While it
    is at least ``critical``, each step subtracts ``alpha``: one ``np.subtract.accumulate``
    over the block for every victim.  From the first step below it, the victim follows
    eq. 5-6 in Python floats (the IEEE operations of :func:`health_step`, in its order)
    until a step leaves its health as it is (0, once deceased), which then holds for the
    rest of the block; a health that is such a fixed point at the start of a block (a
    deceased victim) is copied without a loop.  :meth:`next` returns the next step's
    health: a row of the block, the caller's to change in place.
    """

    def __init__(self, health: np.ndarray, alpha: float, beta: float, gamma: float,
                 critical: float, block: int = 32) -> None:
        if not critical > 0:
            raise InputError(f"critical must be > 0, got {critical}")
        self.model = (float(alpha), float(beta), float(gamma), float(critical))
        self._last = np.array(health, dtype=float).reshape(-1)     # the health at the last row
        self._block = int(block)
        self._rows = np.empty((0, len(self._last)))
        self._k = 0

    def next(self) -> np.ndarray:
        """``(V,)``: every victim's health one step after the last call's (a new row)."""
        k = self._k
        if k == len(self._rows):
            self._rows = self._next_block()
            k = 0
        self._k = k + 1
        return self._rows[k]

    def _next_block(self) -> np.ndarray:
        """``(block, V)``: the health in the next ``block`` steps."""
        alpha, _, _, critical = self.model
        n, start = self._block, self._last
        rows = np.empty((n + 1, len(start)))
        rows[0] = start
        rows[1:] = alpha
        rows = np.subtract.accumulate(rows, axis=0)        # h - alpha, step after step
        below = rows < critical
        first = below.argmax(axis=0)                        # the first row below h_crit
        later = below.any(axis=0)                           # ... if any: eq. 5-6 after it
        if later.any():
            stepped = health_step(start, *self.model)
            fixed = below[0] & (stepped == start)           # a fixed point from the start
            rows[1:, fixed] = stepped[fixed]
            for v in np.flatnonzero(later & ~fixed).tolist():
                f = int(first[v])
                h = float(rows[f, v])
                if f:                                       # eq. 6 on the last subtraction
                    rows[f, v] = h = h if h >= 0.0 else 0.0
                rows[f + 1:, v] = self._steps(h, n - f)
        self._last = rows[n].copy()
        return rows[1:]

    def _steps(self, h: float, count: int) -> list[float]:
        """Eq. 5-6 ``count`` times from ``h``, in Python floats (the order of :func:`health_step`:
        ``h + (h * beta - gamma)`` below h_crit, ``h + -alpha`` from it up, then ``max(., 0)``)."""
        alpha, beta, gamma, critical = self.model
        out: list[float] = []
        while len(out) < count:
            new = h + -alpha if h >= critical else h + (h * beta - gamma)
            new = new if new >= 0.0 else 0.0
            if new == h:                                    # g(new) = g(h) = new from here on
                return out + [new] * (count - len(out))
            out.append(new)
            h = new
        return out


def neighbour_table(obstacles: np.ndarray) -> np.ndarray:
    """``(Lx * Ly, 8)`` int: row ``x * Ly + y`` holds the 8 neighbours of cell (x, y) as flat
    indices, -1 where off the grid or an obstacle (:data:`saropt.world.grid.NEIGHBOURS` order)."""
    lx, ly = obstacles.shape
    free = np.zeros((lx + 2, ly + 2), dtype=bool)
    free[1:-1, 1:-1] = ~obstacles
    ok = np.stack([free[1 + dx:1 + dx + lx, 1 + dy:1 + dy + ly] for dx, dy in _STEPS], axis=-1)
    flat = np.arange(lx * ly).reshape(lx, ly, 1) + (NEIGHBOURS @ np.array([ly, 1]))
    return np.where(ok, flat, -1).reshape(lx * ly, 8)


def walk_step(pos: np.ndarray, alive: np.ndarray, obstacles: np.ndarray, stay: float,
              rng: np.random.Generator, neighbours: np.ndarray | None = None
              ) -> np.ndarray:
    """One step of every living victim's random walk, in victim order.

    A victim stays with probability ``p_s``; otherwise it moves to one of its free
    8-neighbours (inside the grid, no obstacle, no other victim's cell) with equal
    probability ``(1 - p_s) / n_free``; with no free neighbour it stays.  Deceased
    victims (health 0) do not move.  Two draws per victim, living or not, always,
    so the stream does not depend on the outcome.

    ``neighbours``: optionally :func:`neighbour_table` of ``obstacles``, for repeated
    calls on one obstacle map (otherwise the movers' neighbours are computed here).
    """
    pos = np.array(pos, dtype=int)
    nv = len(pos)
    if nv == 0:
        return pos
    draws = rng.random((nv, 2)).tolist()  # the same numbers as nv successive rng.random(2)
    movers = [v for v, (u, _), living in zip(range(nv), draws, np.asarray(alive).tolist())
              if living and u >= stay]
    if not movers:
        return pos
    lx, ly = obstacles.shape
    flat = [x * ly + y for x, y in pos.tolist()]
    if neighbours is None:
        cand = pos[movers][:, None, :] + NEIGHBOURS
        ok = (cand[..., 0] >= 0) & (cand[..., 0] < lx) & (cand[..., 1] >= 0) & (cand[..., 1] < ly)
        ok[ok] = ~obstacles[cand[ok][:, 0], cand[ok][:, 1]]
        rows = np.where(ok, cand[..., 0] * ly + cand[..., 1], -1).tolist()
    else:
        rows = neighbours[[flat[v] for v in movers]].tolist()
    occupied = set(flat)
    occupied.add(-1)  # so that "not in occupied" also drops the blocked neighbours
    discard, add = occupied.discard, occupied.add
    moved: list[int] = []
    # in victim order: a victim that moved frees its cell and takes the new one
    for v, options in zip(movers, rows):
        w = draws[v][1]
        cells = [c for c in options if c not in occupied]
        if cells:
            n = len(cells)
            new = cells[min(int(w * n), n - 1)]
            discard(flat[v])
            add(new)
            flat[v] = new
            moved.append(v)
    if moved:
        pos[moved] = [divmod(flat[v], ly) for v in moved]
    return pos


def _draw_thresholds() -> np.ndarray:
    """The sorted doubles at which ``int(w * n)`` steps up, for n = 2..8 (``w`` in [0, 1)).

    ``w * n`` is rounded to the nearest double, monotonically in ``w``, so for each
    ``t < n`` there is a least ``w`` with ``int(w * n) >= t``: found by walking from
    ``t / n`` one double at a time.  Between two successive thresholds ``int(w * n)`` is
    the same for every n (what :data:`_PICK` relies on).
    """
    out = set()
    for n in range(2, 9):
        for t in range(1, n):
            w = t / n
            while int(np.nextafter(w, 0.0) * n) >= t:
                w = float(np.nextafter(w, 0.0))
            while int(w * n) < t:
                w = float(np.nextafter(w, 1.0))
            out.add(w)
    return np.array(sorted(out))


#: The draw ``w`` of a moving victim, as the interval ``q`` it falls in between these.
_THRESHOLDS = _draw_thresholds()
_THRESHOLDS.setflags(write=False)


def _pick_table() -> np.ndarray:
    """``(256, Q)``: for a pattern p of free neighbours (bit j: neighbour j free) and the
    interval q of the draw w, the column :func:`walk_step` takes, the
    ``min(int(w * n), n - 1)``-th free one (n free); column 8, the cell itself, if none."""
    lows = np.concatenate([[0.0], _THRESHOLDS])       # a draw of each interval
    table = np.full((256, len(lows)), 8, dtype=np.intp)
    for p in range(1, 256):
        cols = [j for j in range(8) if p >> j & 1]
        n = len(cols)
        table[p] = [cols[min(int(w * n), n - 1)] for w in lows.tolist()]
    table.setflags(write=False)
    return table


_PICK = _pick_table()
#: The weights of a cell's 9 options (8 neighbours, then the cell itself) in its pattern.
_BITS = np.append(1 << np.arange(8), 0).astype(np.uint8)


class VictimWalk:
    """:func:`walk_step` on one obstacle map, vectorised, with the victims' cells kept.

    ``cells`` holds the victims' flat cells ``x * Ly + y``; :meth:`step` moves them
    in place exactly as :func:`walk_step` with stay probability ``stay`` and
    generator ``rng`` would; ``positions`` gives them as ``(V, 2)``.  ``xy``:
    optionally the ``(Lx * Ly, 2)`` table of the cells' ``(x, y)``.

    The walk owns ``rng``: it draws ``block`` steps at a time (the same numbers in
    the same order as one ``rng.random((V, 2))`` per step, so the generator is up to
    ``block - 1`` steps ahead of the walk).

    How the sequential rule (victims in order, each seeing the cells the earlier ones
    left and took) is kept without a loop over victims: all the movers choose at once
    against the cells occupied at the start of a round (the pattern of free
    neighbours, 8 bits, and the draw's interval give the choice by one table,
    :data:`_PICK`).  A mover's choice can only be wrong if an earlier mover of the
    round left or entered one of its neighbour cells; the first such mover and every
    later one go to the next round, with the earlier ones' moves applied.  Each round
    settles at least one mover; usually one round settles all.  The cells a round's
    movers left or entered are marked with the movers' ranks, which grow from round to
    round, so the marks of earlier rounds (all lower) need no clearing.
    """

    _ROUNDS = 64            # rounds of all the victims' ranks before the marks start again

    def __init__(self, obstacles: np.ndarray, positions: np.ndarray, stay: float,
                 rng: np.random.Generator, xy: np.ndarray | None = None, block: int = 32) -> None:
        lx, ly = obstacles.shape
        size = lx * ly
        cells = np.arange(size)
        self._xy = xy if xy is not None else np.stack([cells // ly, cells % ly], axis=1)
        # the 8 neighbours (-1: blocked) and, in column 8, the cell itself (to stay)
        self._options = np.concatenate([neighbour_table(obstacles), cells[:, None]], axis=1)
        pos = np.asarray(positions, dtype=int).reshape(-1, 2)
        self.cells = (pos[:, 0] * ly + pos[:, 1]).astype(np.intp)
        # free[c]: 1 where no obstacle and no victim; free[-1] (the blocked neighbour) is 0
        self._free = np.zeros(size + 1, dtype=np.uint8)
        self._free[:size] = ~obstacles.reshape(-1)
        self._free[self.cells] = 0
        nv = len(self.cells)
        # mark[c]: the highest rank of a mover that left or entered cell c (-1: none yet);
        # the movers of a round take the next ranks, descending in victim order
        self._mark = np.full(size + 1, -1, dtype=np.intp)
        self._ranks = np.arange(self._ROUNDS * max(nv, 16))[::-1]
        self._ranked = 0                   # ranks handed out since the marks were cleared
        # the step (flat) to the column _PICK chooses, by q * 256 + pattern
        steps = np.append(NEIGHBOURS @ np.array([ly, 1]), 0)
        self._step = steps[_PICK.T.reshape(-1)]
        self.stay, self.rng = float(stay), rng
        self._block = int(block)
        self._drawn = 0                    # steps of the current block used
        self._go = self._q = np.zeros((0, nv))

    @property
    def positions(self) -> np.ndarray:
        """``(V, 2)``: the victims' cells (a new array)."""
        return self._xy[self.cells]

    def occupied(self, cells: np.ndarray) -> bool:
        """Whether a victim stands in one of the (obstacle-free) flat ``cells``."""
        return 0 in self._free[cells].tolist()

    def step(self, alive: np.ndarray) -> None:
        """One step of the walk of the victims ``alive`` (two draws per victim, as
        :func:`walk_step`)."""
        k = self._drawn
        if k == len(self._go):
            if not len(self.cells):
                return
            draws = self.rng.random((self._block, len(self.cells), 2))
            self._go = draws[..., 0] >= self.stay          # the victim tries to move
            self._q = _THRESHOLDS.searchsorted(draws[..., 1], "right") * 256
            k = 0
        self._drawn = k + 1
        movers = (self._go[k] & alive).nonzero()[0]
        m = len(movers)
        if not m:
            return
        q = self._q[k][movers]
        free, cells = self._free, self.cells
        old = cells[movers]
        options = self._options.take(old, axis=0)          # (m, 9)
        while True:
            pattern = free[options].dot(_BITS)             # bit j: neighbour j free
            new = old + self._step[q + pattern]            # the chosen neighbour, or stay
            settled = self._settled(old, new, options) if m > 1 else m
            if settled == m:
                free[old] = True
                free[new] = False
                cells[movers] = new
                return
            free[old[:settled]] = True
            free[new[:settled]] = False
            cells[movers[:settled]] = new[:settled]
            movers, q = movers[settled:], q[settled:]
            old, options = old[settled:], options[settled:]
            m -= settled

    def _settled(self, old: np.ndarray, new: np.ndarray, options: np.ndarray) -> int:
        """How many of a round's ``m`` movers (in victim order) chose right: those before
        the first whose ``options`` include a cell an earlier mover left or entered."""
        m, mark = len(old), self._mark
        ranked = self._ranked
        if ranked + m > len(self._ranks):
            mark.fill(-1)
            ranked = 0
        end = len(self._ranks) - ranked
        rank = self._ranks[end - m:end]                     # mover j: rank ranked + m - 1 - j
        self._ranked = ranked + m
        mark[old] = rank
        np.maximum.at(mark, new, rank)
        late = mark[options] > rank[:, None]
        first = int(late.argmax())                          # flat: the first late mover's row
        return first // 9 if late.item(first) else m


class ReferenceWalk:
    """:func:`walk_step` behind the interface of :class:`VictimWalk` (one step at a time,
    one ``rng.random((V, 2))`` per step), for ``Simulation(reference=True)``."""

    def __init__(self, obstacles: np.ndarray, positions: np.ndarray, stay: float,
                 rng: np.random.Generator, xy: np.ndarray | None = None) -> None:
        self.obstacles, self.stay, self.rng = obstacles, float(stay), rng
        self._neighbours = neighbour_table(obstacles)
        self.positions = np.array(positions, dtype=int).reshape(-1, 2)

    @property
    def cells(self) -> np.ndarray:
        return self.positions[:, 0] * self.obstacles.shape[1] + self.positions[:, 1]

    def occupied(self, cells: np.ndarray) -> bool:
        return True

    def step(self, alive: np.ndarray) -> None:
        self.positions = walk_step(self.positions, alive, self.obstacles, self.stay, self.rng,
                                   self._neighbours)
