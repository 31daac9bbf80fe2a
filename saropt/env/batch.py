"""``B`` worlds of one scenario stepped together in numpy: the physics of a vector env.

:class:`BatchWorld` holds the state of ``B`` independent runs of one scenario (each
world its own seed: layout, victims' walk) as arrays with a leading world axis and
advances all of them by one step with numpy calls on ``(B, ...)`` arrays, their number
independent of B and of the numbers of robots, victims and cells (only the walk's
generators are called once per world, every 32 steps): the moves, every robot's scan
(eq. 1-4), the victims' walk (section 2.3), their health (eq. 5-6), detection and the
victim maps.  It gives, world by world, the same numbers
as :class:`saropt.simulation.Simulation` (the tests compare them bit for bit):

- a world is (re)started by :meth:`reset_worlds`, which builds it with a
  ``Simulation`` at step 0 and copies its state in;
- the scans multiply the robots' factors into C in robot order (``np.multiply.at``),
  over the same field cells in the same order as :class:`saropt.world.sensor.ScanPlans`;
- the walk draws, per world, the numbers :class:`saropt.world.victims.VictimWalk` draws
  (``block`` steps at a time from the world's own generator) and settles the movers in
  rounds as it does, all worlds in each round;
- the health is :func:`saropt.world.victims.health_step` on ``(B, V)``.

Flat cells are ``x * Ly + y``; every per-cell array carries one more entry, the
sentinel ``S = Lx * Ly`` (uncertainty 0, an obstacle), where a window or a field leaves
the grid.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from saropt.errors import InputError
from saropt.simulation import MOVES, Simulation
from saropt.world.scenario import Scenario
from saropt.world.sensor import stencil
from saropt.world.victims import _BITS, _PICK, _THRESHOLDS, health_step
from saropt.world.grid import NEIGHBOURS

__all__ = ["BatchWorld", "StepArrays", "joined_stencils", "stencil_rows"]


class StepArrays:
    """What one :meth:`BatchWorld.step_all` did: ``illegal`` ``(B, N)`` (the move was replaced by
    staying), ``gain`` ``(B, N)`` (the certainty C_i each robot's scan added), ``bonus``
    ``(B, N)`` (victims found alive for the first time at the robot's cell)."""

    __slots__ = ("illegal", "gain", "bonus")

    def __init__(self, illegal: np.ndarray, gain: np.ndarray, bonus: np.ndarray) -> None:
        self.illegal, self.gain, self.bonus = illegal, gain, bonus


def _geometry(shape: tuple[int, int]) -> np.ndarray:
    """``(S + 1, 9)`` int32: the flat cell each move of :data:`saropt.simulation.MOVES` leads
    to from each cell (``S``, the sentinel, off the grid; the sentinel's row is all ``S``)."""
    lx, ly = shape
    size = lx * ly
    cells = np.arange(size)
    x = (cells // ly)[:, None] + MOVES[:, 0]
    y = (cells % ly)[:, None] + MOVES[:, 1]
    inside = (x >= 0) & (x < lx) & (y >= 0) & (y < ly)
    table = np.full((size + 1, 9), size, dtype=np.int32)
    table[:size] = np.where(inside, x * ly + y, size)
    return table


def _field_lookup(sim: Simulation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which cells lie in robot i's perception field around a cell, by the difference of
    two cells in a grid with a border of ``H`` (the largest stencil half-width):
    ``bordered`` ``(S + 1,)`` the cell ``(x + H) * (Ly + 2H) + y + H`` of each flat cell
    (the sentinel maps to 0, never read); ``table`` ``(N * (2 span + 1),)`` bool, entry
    ``i * (2 span + 1) + span + d`` True where the difference ``d`` of the victim's and the
    robot's bordered cells is an offset ``(dx, dy)`` of robot i's stencil (the test of
    :meth:`saropt.world.maps.Knowledge.perceive`); ``rows`` ``(1, N, 1)`` the place of
    difference 0 in robot i's part.  The border keeps every difference of two grid cells
    apart from the stencil's: ``|dy - dy'| <= Ly - 1 + H < Ly + 2H``."""
    lx, ly = sim.shape
    sts = [stencil(float(s.radius), float(s.eta)) for s in sim.sensors]
    h = max(st.half for st in sts)
    wide = ly + 2 * h
    span = (lx + 2 * h) * wide
    cells = np.arange(lx * ly)
    bordered = np.zeros(lx * ly + 1, dtype=np.intp)
    bordered[:-1] = (cells // ly + h) * wide + cells % ly + h
    length = 2 * span + 1
    table = np.zeros((len(sts), length), dtype=bool)
    for i, st in enumerate(sts):                # once per robot, at construction
        table[i, span + st.dx * wide + st.dy] = True
    rows = (np.arange(len(sts)) * length + span)[None, :, None]
    return bordered, table.reshape(-1), rows


def _field_tables(sim: Simulation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(N, S, K)`` the field cells of robot i scanning from each cell, in stencil order,
    the sentinel S where the stencil leaves the grid or is shorter than K; ``(N, K)``
    their sigma_i (1 in the unused slots); ``(N, S)`` how many cells each field has."""
    lx, ly = sim.shape
    size = lx * ly
    sts = [stencil(float(s.radius), float(s.eta)) for s in sim.sensors]
    k = max(len(st.dx) for st in sts)
    n = len(sts)
    table = np.full((n, size, k), size, dtype=np.int32)
    sigma = np.ones((n, k))
    cells = np.arange(size)
    for i, st in enumerate(sts):               # once per robot, at construction
        x = (cells // ly)[:, None] + st.dx
        y = (cells % ly)[:, None] + st.dy
        ok = (x >= 0) & (x < lx) & (y >= 0) & (y < ly)
        table[i, :, :len(st.dx)] = np.where(ok, x * ly + y, size)
        sigma[i, :len(st.dx)] = st.sigma
    return table, sigma, (table < size).sum(axis=2)


def joined_stencils(sim: Simulation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The robots' stencils joined (:func:`saropt.world.sensor.stencil`, the order of the
    field tables): offsets ``(2, K)`` (dx, dy), sigma_i ``(K,)``, robot i's part from
    ``starts[i]`` to ``starts[i + 1]``."""
    sts = [stencil(float(s.radius), float(s.eta)) for s in sim.sensors]
    offsets = np.ascontiguousarray(np.concatenate([np.stack([st.dx, st.dy]) for st in sts],
                                                  axis=1), dtype=np.int64)
    starts = np.zeros(len(sts) + 1, dtype=np.int64)
    np.cumsum([len(st.dx) for st in sts], out=starts[1:])
    return offsets, np.concatenate([st.sigma for st in sts]).astype(np.float64), starts


def stencil_rows(offsets: np.ndarray, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The joined stencils (``offsets`` ``(2, K)``, robot i's from ``starts[i]``) as runs of
    cells along y for :func:`saropt.env.kernels.scan_rows` (and the vector envs' scans in
    :mod:`saropt.env.batch_kernels`): ``(4, R)`` (dx, the first dy, the length, the index
    of the run's first cell) in stencil order, and robot i's runs from ``starts[i]``: a
    new run wherever dx changes, dy does not step by 1, or a robot's stencil starts."""
    dx, dy = offsets
    k = np.arange(offsets.shape[1])
    new = np.ones(len(k), dtype=bool)
    new[1:] = (dx[1:] != dx[:-1]) | (dy[1:] != dy[:-1] + 1)
    new[starts[:-1][starts[:-1] < len(k)]] = True
    first = np.flatnonzero(new)
    length = np.diff(np.append(first, len(k)))
    rows = np.ascontiguousarray(np.stack([dx[first], dy[first], length, first]), dtype=np.int64)
    return rows, np.searchsorted(first, starts).astype(np.int64)


class BatchWorld:
    """``n_worlds`` runs of ``scenario``, stepped together (see the module docstring).

    State (world-major, flat cells): ``cells`` ``(B, N)`` the robots' cells, ``step`` ``(B,)``,
    ``global_z`` ``(B, S + 1)`` and ``local_z`` ``(B, N, S + 1)`` (1 - C and 1 - C_i),
    ``occupancy`` ``(B, S + 1)`` (W), ``victim_cells`` ``(B, V)``, ``health`` ``(B, V)``,
    ``found`` ``(B, V)``, ``visited``, ``known`` (V_i), ``seen_cell``, ``seen_health``,
    ``seen_step`` ``(B, N, V)``.  Worlds are independent; a world's arrays change only
    through :meth:`step_all` and :meth:`reset_worlds`.  ``track_global=False`` leaves C
    (``global_z``) at step 0 of each episode: nothing but the team reward reads it, and the
    scans then skip it.  ``kernels``: the module :mod:`saropt.env.kernels` (numba loaded;
    None: numpy): step with :mod:`saropt.env.batch_kernels` (the same numbers).
    """

    def __init__(self, scenario: Scenario, n_worlds: int, track_global: bool = True,
                 kernels: ModuleType | None = None) -> None:
        if n_worlds < 1:
            raise InputError(f"n_worlds must be >= 1, got {n_worlds}")
        self.scenario = scenario
        self.track_global = bool(track_global)
        self.sim = Simulation(scenario)            # builds each world's step 0
        self.b = b = int(n_worlds)
        self.n = n = self.sim.n_robots
        self.v = v = self.sim.n_victims
        self.shape = lx, ly = self.sim.shape
        self.size = size = lx * ly
        s1 = size + 1
        self._field, sigma, self._count = _field_tables(self.sim)
        self._fields = self._field.reshape(-1, self._field.shape[2])       # (N * S, K)
        self._field_rows = (np.arange(n) * size)[None, :]                   # robot i's first row
        self._sigmas = np.tile(sigma, (b, 1)).reshape(-1)          # (B * N * K,)
        self._bordered, self._inside, self._inside_rows = _field_lookup(self.sim)
        self._robot_rows = np.arange(n)[None, :]
        self._woff = (np.arange(b) * s1)[:, None]                   # world offsets, flat cells
        self._goff = self._woff[:, :, None]
        self._loff = ((np.arange(b)[:, None] * n + np.arange(n)) * s1)[:, :, None]
        hm = scenario.victims.health_model
        self._health_model = tuple(float(x) for x in (hm.alpha, hm.beta, hm.gamma, hm.critical))
        self._freeze = bool(scenario.victims.health_freezes_on_detection)
        self._stay = float(scenario.victims.stay_probability)
        self._block = 32
        self._walk_step = np.append(NEIGHBOURS @ np.array([ly, 1]), 0)[_PICK.T.reshape(-1)]
        self.cells = np.zeros((b, n), dtype=np.intp)
        self.step = np.zeros(b, dtype=np.int64)
        self.global_z = np.zeros((b, s1))
        self.local_z = np.zeros((b, n, s1))
        self.occupancy = np.ones((b, s1), dtype=bool)
        self.obstacles = np.ones((b, s1), dtype=bool)
        # the grid's geometry, the same in every world: the cell each of the 9 moves leads
        # to (stay, then the 8 neighbours: the order of MOVES), the sentinel off the grid;
        # an obstacle (of the world) there makes the move illegal, and for the walk its
        # cell is never free
        self._geo = _geometry(self.shape)                                # (S + 1, 9)
        # the victims' 9 options: the 8 neighbours and the cell itself (the walk's order)
        self._options = np.ascontiguousarray(np.roll(self._geo, -1, axis=1).T)    # (9, S + 1)
        self._free = np.zeros(b * s1, dtype=np.uint8)
        self._mark = np.full(b * s1, -1, dtype=np.int32)
        self._ranked = 0
        self._ranks = np.arange(64 * max(b * v, 16), dtype=np.int32)[::-1]
        self.victim_cells = np.zeros((b, v), dtype=np.intp)
        self.health = np.zeros((b, v))
        self.found = np.zeros((b, v), dtype=bool)
        self._frozen = np.zeros((b, v), dtype=bool)
        self.visited = np.zeros((b, n, v), dtype=bool)
        self.known = np.zeros((b, n, v), dtype=bool)
        self.seen_cell = np.zeros((b, n, v), dtype=np.intp)
        self.seen_health = np.zeros((b, n, v))
        self.seen_step = np.full((b, n, v), -1, dtype=np.int64)
        self._rngs: list[np.random.Generator | None] = [None] * b
        self._drawn = np.full(b, self._block)
        self._draws = np.empty((b, self._block, v, 2))
        self._go = np.zeros((b, self._block, v), dtype=bool)
        self._aligned: int | None = self._block   # the place in the block, if the same in every world
        self.seeds = np.zeros(b, dtype=np.int64)
        self.kernels = None
        if kernels is not None:
            from saropt.env import batch_kernels
            self.kernels = batch_kernels
            self._compiled_tables()

    def _compiled_tables(self) -> None:
        """The tables of :func:`saropt.env.batch_kernels.batch_step`."""
        b, n, v = self.b, self.n, self.v
        lx, ly = self.shape
        cells = np.arange(self.size + 1)
        self._xs, self._ys = cells // ly, cells % ly
        self._walk_options = np.ascontiguousarray(np.roll(self._geo, -1, axis=1)[:, :8])
        self._walk_steps = self._walk_step.astype(np.int32)
        self._codes = np.full((b, self._block, v), -1, dtype=np.int32)
        self._code_table = self.kernels.code_table(_THRESHOLDS)
        self._model = np.array(self._health_model)
        offsets, sigmas, starts = joined_stencils(self.sim)
        self._stencils = (*stencil_rows(offsets, starts), sigmas)
        half = int(np.abs(offsets).max()) if offsets.size else 0
        masks = np.zeros((n, 2 * half + 1, 2 * half + 1), dtype=bool)
        for i in range(n):                       # once per robot, at construction
            part = offsets[:, starts[i]:starts[i + 1]]
            masks[i, part[0] + half, part[1] + half] = True
        self._lookup = (self._xs, self._ys, masks, lx, ly)
        self._no_windows = np.zeros((0, 1, 1, 1, 1), dtype=np.float32)
        self._no_chan = np.full(5, -1, dtype=np.int64)
        self._no_masks = np.zeros((0, 1, 9), dtype=np.int8)
        self._ends = (1.0, 0.0, 0.0, False, False, 1)
        self._maps = (self.obstacles, self.global_z, self.local_z, self.occupancy)
        self._walkers = (self.victim_cells, self._free.reshape(b, -1), self._walk_options,
                         self._walk_steps, self._codes, self._drawn)
        self._records = (self.seen_cell, self.seen_health, self.seen_step, self.known,
                         self.visited)

    # ------------------------------------------------------------------ worlds at step 0
    def reset_worlds(self, worlds, seeds) -> None:
        """Start the worlds ``worlds`` again at step 0, world ``worlds[j]`` from ``seeds[j]``
        (each built by :class:`saropt.simulation.Simulation`, so exactly its step 0)."""
        for w, seed in zip(np.asarray(worlds).tolist(), np.asarray(seeds).tolist()):
            self._load(int(w), int(seed))
        drawn = self._drawn
        self._aligned = int(drawn[0]) if (drawn == drawn[0]).all() else None

    def _load(self, w: int, seed: int) -> None:
        sim = self.sim
        sim.reset(seed)
        size, know = self.size, sim.knowledge
        self.seeds[w] = seed
        self.cells[w] = sim.cells
        self.step[w] = 0
        self.global_z[w, :size] = know.global_z.reshape(-1)
        self.local_z[w, :, :size] = know.local_z.reshape(self.n, size)
        self.occupancy[w, :size] = know.occupancy.reshape(-1)
        self.obstacles[w, :size] = sim.obstacles.reshape(-1)
        free = self._free[w * (size + 1):(w + 1) * (size + 1)]
        free[:size] = ~sim.obstacles.reshape(-1)
        free[size] = 0
        pos = sim.victim_positions
        self.victim_cells[w] = pos[:, 0] * self.shape[1] + pos[:, 1]
        free[self.victim_cells[w]] = 0
        self.health[w] = sim.victim_health
        found = np.zeros(self.v, dtype=bool)
        found[list(sim.found)] = True
        self.found[w] = found
        self._frozen[w] = found & self._freeze
        self.visited[w] = know.visited_mask
        self.known[w] = know.local_known
        self.seen_cell[w] = know.seen_cell
        self.seen_health[w] = know.seen_health
        self.seen_step[w] = know.seen_step
        self._rngs[w] = sim.walk_rng                 # a new generator per reset
        self._drawn[w] = self._block
        self._aligned = None

    def legal_moves(self) -> np.ndarray:
        """``(B, N, 9)`` bool: which of :data:`saropt.simulation.MOVES` each robot may take now
        (inside the grid, no obstacle; staying always)."""
        return ~self.obstacles.reshape(-1)[self._geo[self.cells] + self._goff]

    # ------------------------------------------------------------------ one step of every world
    def step_all(self, moves: np.ndarray, windows: tuple | None = None) -> StepArrays:
        """Every world one step with ``moves`` ``(B, N)`` (indices into
        :data:`saropt.simulation.MOVES`, checked by the caller).  With the kernels,
        ``windows`` = ``(out, chan)`` also cuts every world's egocentric windows after its
        step into ``out`` ``(B, N, C, W, W)`` float32 (every entry written; ``chan`` the channel
        indices of :func:`saropt.env.kernels.windows`)."""
        if self.kernels is not None:
            return self._step_compiled(moves, windows)
        nxt = self._geo[self.cells, moves]                            # (B, N)
        illegal = self.obstacles.reshape(-1)[nxt + self._woff]
        self.cells = np.where(illegal, self.cells, nxt)
        self.step += 1
        gain = self._scan()                                       # eq. 1-4
        if self.v:
            self._walk(self.health.astype(bool))                  # section 2.3
            stepped = health_step(self.health, *self._health_model)   # eq. 5-6
            np.putmask(stepped, self._frozen, self.health)
            self.health = stepped
            bonus = self._perceive()
        else:
            bonus = np.zeros((self.b, self.n), dtype=np.int64)
        return StepArrays(illegal, gain, bonus)

    def _step_compiled(self, moves: np.ndarray, windows: tuple | None) -> StepArrays:
        """:meth:`step_all` by :meth:`step_compiled` (no rewards)."""
        out, *_ = self.step_compiled(moves, self._ends,
                                     *((self._no_chan, self._no_windows) if windows is None
                                       else windows))
        return out

    def step_compiled(self, moves: np.ndarray, ends: tuple, chan: np.ndarray, out: np.ndarray,
                      masks: np.ndarray | None = None
                      ) -> tuple[StepArrays, np.ndarray, np.ndarray, int]:
        """:meth:`step_all` by :func:`saropt.env.batch_kernels.batch_step` (the walk's numbers
        drawn here, as :meth:`_walk` draws them), with the rewards and the ends of the
        episodes of ``ends`` (see there), the windows into ``out`` (``chan`` their
        channels; an empty first axis: none) and :meth:`legal_moves` after the step into
        ``masks`` ``(B, N, 9)`` int8 (None: none).  Returns ``(arrays, rewards (B, N),
        flags (3, B) terminated, truncated and ended, how many ended)``."""
        if self.v:
            self._draw()
        b, n = self.b, self.n
        illegal, gain = np.empty((b, n), dtype=bool), np.empty((b, n))
        bonus, rewards = np.zeros((b, n), dtype=np.int64), np.empty((b, n))
        flags = np.empty((3, b), dtype=bool)
        count = self.kernels.batch_step(
            moves, self.cells, self._geo, self._maps, self._stencils, self.track_global,
            self._walkers, self.health, self._model, self._frozen, self._freeze,
            self._records, self.found, self.step, self._lookup, ends,
            (illegal, gain, bonus, rewards, flags[0], flags[1], flags[2]), chan, out,
            self._no_masks if masks is None else masks)
        if self.v and self._aligned is not None:
            self._aligned += 1
        return StepArrays(illegal, gain, bonus), rewards, flags, count

    def _scan(self) -> np.ndarray:
        """Eq. 1-2 on C and C_i from the robots' cells; W learns the obstacles in the fields.
        Returns ``(B, N)`` the uncertainty each robot's scan removed from its own map."""
        size = self.size
        field = self._fields.take(self._field_rows + self.cells, axis=0)   # (B, N, K)
        sigma = self._sigmas
        g = (field + self._goff).reshape(-1)
        if self.track_global:
            np.multiply.at(self.global_z.reshape(-1), g, sigma)          # robot order
        own = (field + self._loff).reshape(-1)
        lz = self.local_z.reshape(-1)
        before = lz.take(own)
        after = before * sigma
        lz[own] = after
        seen = g[self.obstacles.reshape(-1)[g]]
        self.occupancy.reshape(-1)[seen] = True
        valid = (field < size).reshape(-1)
        counts = self._count[self._robot_rows, self.cells].reshape(-1)
        starts = np.zeros(len(counts), dtype=np.intp)
        np.cumsum(counts[:-1], out=starts[1:])
        return np.add.reduceat((before - after)[valid], starts).reshape(self.b, self.n)

    def _draw(self) -> None:
        """New blocks of walk numbers for the worlds that used theirs up (one generator each),
        and ``_go``: whether the victim tries to move (its first draw)."""
        if self._aligned is not None:                       # every world at the same place
            if self._aligned < self._block:
                return
            due = list(range(self.b))
        else:
            due = np.flatnonzero(self._drawn == self._block).tolist()
            if not due:
                return
        draws = self._draws
        for w in due:
            self._rngs[w].random(out=draws[w])              # rng.random((block, V, 2)), in place
        if self.kernels is not None:
            self.kernels.walk_codes(draws, self._stay, _THRESHOLDS, self._code_table,
                                    self._codes, np.array(due, dtype=np.int64))
        elif len(due) == self.b:
            np.greater_equal(draws[..., 0], self._stay, out=self._go)
        else:
            self._go[due] = draws[due, ..., 0] >= self._stay
        self._drawn[due] = 0
        if self._aligned is not None:
            self._aligned = 0

    def _walk(self, alive: np.ndarray) -> None:
        """One step of every world's victims' walk, as :meth:`saropt.world.victims.VictimWalk.step`."""
        self._draw()
        if self._aligned is not None:
            k = self._aligned
            go, u = self._go[:, k], self._draws[:, k, :, 1]   # (B, V) views
            self._aligned = k + 1
        else:
            rows = np.arange(self.b)
            k = self._drawn
            go, u = self._go[rows, k], self._draws[rows, k, :, 1]      # (B, V)
        self._drawn += 1
        go = go & alive
        movers = go.reshape(-1).nonzero()[0]                # world-major, victim order
        if not len(movers):
            return
        q = _THRESHOLDS.searchsorted(u.reshape(-1)[movers], "right") * 256
        world = movers // self.v
        s1 = self.size + 1
        vc = self.victim_cells.reshape(-1)
        at = vc[movers]
        offset = world * s1
        old = at + offset
        options = self._options.take(at, axis=1) + offset               # (9, m)
        free = self._free
        while True:
            pattern = _BITS @ free[options]
            new = old + self._walk_step[q + pattern]
            late = self._late(old, new, options, world)
            if late is None:
                free[old] = 1
                free[new] = 0
                vc[movers] = new - world * s1
                return
            ok = ~late
            free[old[ok]] = 1
            free[new[ok]] = 0
            vc[movers[ok]] = (new - world * s1)[ok]
            movers, q, old, new = movers[late], q[late], old[late], new[late]
            options, world = options[:, late], world[late]

    def _late(self, old: np.ndarray, new: np.ndarray, options: np.ndarray,
              world: np.ndarray) -> np.ndarray | None:
        """Which of a round's movers must wait for the next round: from the first mover of
        its world whose options include a cell an earlier mover of the round left or
        entered on (the rule of :meth:`VictimWalk._settled`, world by world); None if
        every mover settles."""
        m, mark, ranks = len(old), self._mark, self._ranks
        if self._ranked + m > len(ranks):                   # the ranks start again
            mark.fill(-1)
            self._ranked = 0
        end = len(ranks) - self._ranked
        rank = ranks[end - m:end]                           # mover j: ranked + m - 1 - j (earlier higher)
        self._ranked += m
        mark[old] = rank
        np.maximum.at(mark, new, rank)
        late = mark.take(options).max(axis=0) > rank
        if not late.any():
            return None
        # a late mover at or before each mover in its world: the movers are world-major,
        # so the largest world of a late mover so far is the mover's own exactly then
        return np.maximum.accumulate(np.where(late, world, -1)) == world

    def _perceive(self) -> np.ndarray:
        """V and V_i from the fields (distance <= r_p, as the stencil), detections at shared
        cells; ``(B, N)`` the victims each robot found alive for the first time."""
        rc, vc = self.cells, self.victim_cells
        bordered = self._bordered
        d = bordered[vc][:, None, :] - bordered[rc][:, :, None]            # (B, N, V)
        shared = d == 0
        d += self._inside_rows
        inside = self._inside[d]                                          # (B, N, V)
        np.copyto(self.seen_cell, vc[:, None, :], where=inside)
        np.copyto(self.seen_health, self.health[:, None, :], where=inside)
        np.copyto(self.seen_step, self.step[:, None, None], where=inside)
        if not shared.any():
            np.bitwise_or(inside, self.visited, out=self.known)
            return np.zeros((self.b, self.n), dtype=np.int64)
        self.visited |= shared
        np.bitwise_or(inside, self.visited, out=self.known)
        newly = shared.any(axis=1) & ~self.found
        self.found |= newly
        if self._freeze:
            self._frozen |= newly
        alive_new = newly & (self.health > 0)
        return (shared & alive_new[:, None, :]).sum(axis=2)
