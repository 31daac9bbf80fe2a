"""The compiled step of one environment: :mod:`saropt.env.kernels` driving a Simulation.

:class:`CompiledStep` advances an :class:`saropt.env.core.EnvCore`'s simulation by
one step of move indices exactly as :meth:`saropt.simulation.Simulation.step_moves`
does (the same maps, victims, health, detections and generator state, bit for bit),
with the scan, the victims' walk and the victim maps in compiled kernels; the random
numbers and the health (:class:`saropt.world.victims.HealthTrajectory`) stay numpy's.
It also cuts the egocentric windows in one kernel.  ``EnvConfig(kernels="numba")``
makes an environment use it; the tests compare it with the numpy code.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from saropt.errors import InputError
from saropt.extras import install_line, missing_modules
from saropt.simulation import Simulation, StepResult
from saropt.env.batch import joined_stencils, stencil_rows
from saropt.world.victims import _THRESHOLDS

__all__ = ["CompiledStep", "load_kernels"]

_OUT_BLOCK = 8                                   # steps of outputs allocated at once
_NO_CELLS = np.zeros(0, dtype=np.intp)
_NO_CELLS.setflags(write=False)


def load_kernels() -> ModuleType:
    """The module :mod:`saropt.env.kernels` (imports numba; InputError naming the
    install line if numba is missing)."""
    if missing_modules(["numba"]):
        raise InputError("EnvConfig.kernels: 'numba' needs numba: " + install_line(["numba"]))
    from saropt.env import kernels
    return kernels


class CompiledStep:
    """One simulation step of move indices by the compiled kernels, and the windows.

    ``channels`` the observation's channels, ``radius`` the window's radius (None: full
    maps, no windows).  Works on the simulation it is given at each call, so a reset
    (which replaces the simulation's arrays) needs nothing here.
    """

    def __init__(self, channels: tuple[str, ...], radius: int | None) -> None:
        self.k = load_kernels()
        order = ("uncertainty", "victims", "health", "obstacles", "robots")
        self.chan = np.array([channels.index(c) if c in channels else -1 for c in order],
                             dtype=np.int64)
        self.radius = radius
        self.shape = None if radius is None else (len(channels), 2 * radius + 1, 2 * radius + 1)
        self._ep_know = None                        # the knowledge of the episode, see _episode
        self._old_at = self.k.OLD
        self._call = self._cells = self._frozen = None  # see _checked_call
        self._calls: dict[tuple, object] = {}
        self._out_row = _OUT_BLOCK                      # see _new_outputs
        self._offsets: np.ndarray | None = None     # the stencils, see _episode
        self._empty: list[StepResult] = []          # see _nothing
        self._moves: np.ndarray | None = None       # the moves' buffer, see _episode
        self._out_shape = None                      # the windows' (N, C, W, W), see _episode

    def step_moves(self, sim: Simulation, moves: list[int]) -> tuple[StepResult, np.ndarray, np.ndarray]:
        """``sim.step_moves(moves, check=False)`` by the kernels: ``(result, illegal, gain)``,
        ``gain`` ``(N,)`` the certainty C_i each robot's scan gained (as
        :meth:`saropt.world.maps.Knowledge.scan_gain`)."""
        at = np.array([9 * c + j for c, j in zip(sim._cell_list, moves)])
        cells = sim._next_by_move[at]
        sim.step_count += 1
        sim._cells = cells
        sim._cell_list = cells.tolist()
        sim._positions = None
        sim._legal_now = None
        gain = self._scan(sim)
        health = sim.victim_health
        self._walk(sim, health)
        sim._victim_positions = None
        stepped = self._health_next(sim)
        if sim.found:
            np.putmask(stepped, sim._frozen, health)
        sim.victim_health = stepped
        return self._perceive(sim), sim._illegal_by_move[at], gain

    def _scan(self, sim: Simulation) -> np.ndarray:
        """Every robot's scan from its new cell (eq. 1-4): C, C_i, W, the fields, and the
        knowledge's ``last_scan`` and ``new_obstacles``; returns the gain per robot."""
        know = sim.knowledge
        packs = [plans[cell] for plans, cell in zip(know._plans_now, sim._cell_list)]
        know._first.clear()                     # W learns in the kernel
        plan = packs[0] if len(packs) == 1 else np.concatenate(packs, axis=1)
        k = plan.shape[1]
        starts = np.zeros(len(packs) + 1, dtype=np.int64)
        np.cumsum([p.shape[1] for p in packs], out=starts[1:])
        before, after = np.empty(k), np.empty(k)
        gain = np.empty(len(packs))
        new = np.empty(k, dtype=np.intp)
        learnt = self.k.scan(plan, starts, know._global_flat, know._local_flat, know._field,
                             know._field_cells, know._obstacles_flat, know._occupancy_flat,
                             before, after, gain, new)
        know._field_cells = plan[1]
        know.last_scan = (plan[1], before, after, packs)
        know.new_obstacles = new[:learnt]
        return gain

    def _walk(self, sim: Simulation, health: np.ndarray) -> None:
        """The victims' walk step (:meth:`saropt.world.victims.VictimWalk.step`): the same
        blocks of draws from the walk's generator, the moves by the kernel."""
        w = sim._walk
        k = w._drawn
        if k == len(w._go):
            if not len(w.cells):
                return
            self._draw(w)
            k = 0
        w._drawn = k + 1
        self.k.walk(w.cells, w._free, w._options, w._step, w._go[k], w._q[k], health)

    def _perceive(self, sim: Simulation) -> StepResult:
        """Steps 4-5 (:meth:`saropt.simulation.Simulation._detect_and_perceive`): V_i by the
        kernel, the detections of the robots that share a cell with a victim."""
        know, k = sim.knowledge, sim.step_count
        victims = sim._walk.cells
        nv = len(victims)
        if nv != know.local_known.shape[1]:
            know._size_victims(nv)
        pairs = np.empty((sim.n_robots * nv, 2), dtype=np.intp)
        m = self.k.perceive(k, sim._cells, victims, sim.victim_health, know._field, know._size,
                            know.seen_cell, know.seen_health, know.seen_step, know.local_known,
                            know.visited_mask, pairs)
        if not m:
            return StepResult(k, (), ())
        return sim._detect(k, pairs[:m, 0], pairs[:m, 1])

    def step_windows(self, sim: Simulation, moves: list[int]
                     ) -> tuple[StepResult, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`step_moves` and then :meth:`windows`, in one kernel call
        (:func:`saropt.env.kernels.step_windows`): ``(result, illegal, gain, windows)``.
        It leaves ``knowledge.last_scan`` None and ``knowledge.new_obstacles`` empty (as
        :meth:`saropt.world.maps.Knowledge.scan_reference` does)."""
        know = sim.knowledge
        if know is not self._ep_know or sim._cells is not self._cells:
            self._episode(sim)          # a new episode, or a step not made here: from the sim
        w, h = sim._walk, sim._health
        row = w._drawn
        if self._nv:                                    # victims: the walk's row of draws
            if row == len(w._go):
                self._draw(w)
                row = 0
            w._drawn = row + 1
        hrow = h._k
        if hrow == len(h._rows):
            self._health_block(sim)
            hrow = 0
        h._k = hrow + 1
        k = sim.step_count = sim.step_count + 1
        buf = self._moves
        buf[:] = moves
        at = self._out_row
        if at == _OUT_BLOCK:
            self._new_outputs()
            at = 0
        self._out_row = at + 1
        outputs = self._outputs
        cells, illegal, gain, out = outputs[0][at], outputs[1][at], outputs[2][at], outputs[3][at]
        pack, hrows = self._pack, self._hrows
        call = self._call
        if call is None or sim._frozen is not self._frozen:
            call = self._checked_call(sim)
        m = call(pack, buf, sim._cells, *self._maps, w._go, w._q, row, hrows, hrow, sim._frozen,
                 bool(sim.found), *self._records, k, cells, illegal, gain, out)
        self._cells = cells
        know._field_cells = self._own[:pack[self._old_at]]
        know.last_scan, know.new_obstacles = None, _NO_CELLS
        sim._cells, sim._cell_list = cells, cells.tolist()
        sim._positions = sim._legal_now = sim._victim_positions = None
        sim.victim_health = hrows[hrow + 1]
        if m:
            pairs = self._pairs
            return sim._detect(k, pairs[:m, 0], pairs[:m, 1]), illegal, gain, out
        empty = self._empty
        return (empty[k] if k < len(empty) else self._nothing(k)), illegal, gain, out

    def _new_outputs(self) -> None:
        """The outputs of the next :data:`_OUT_BLOCK` steps, one row a step (a row is never
        written again, so each step's cells, illegal moves, gains and windows are new
        arrays, without an allocation per step): ``(block, N)`` int64, bool, float64 and
        ``(block, N, C, W, W)`` float32."""
        n = self._n
        self._outputs = (np.empty((_OUT_BLOCK, n), dtype=np.int64),
                         np.empty((_OUT_BLOCK, n), dtype=bool), np.empty((_OUT_BLOCK, n)),
                         np.empty((_OUT_BLOCK, *self._out_shape), dtype=np.float32))
        self._out_row = 0

    def _checked_call(self, sim: Simulation):
        """The kernel :func:`saropt.env.kernels.step_windows` to call for this step: its
        dispatcher (which checks the arguments' types), and for the next steps its compiled
        function for these types (numba's ``get_overload``: no type dispatch, which is a
        good part of a call's cost).  The next steps pass arrays of the same types: this
        object's own (the moves, the outputs, the walk's draws, the health rows, the
        tables), the episode's maps and records (the same arrays), ``sim._cells`` the last
        step's output (int64) and ``sim._frozen`` the episode's; :meth:`step_windows` comes
        back here when ``sim._frozen`` is another array, and after :meth:`_episode` (a new
        episode, or a step of the simulation not made by :meth:`step_windows`).  The
        types are looked up once per kind of the simulation's arrays (dtype, dimensions,
        layout, flags)."""
        kernel = self.k.step_windows
        theirs = (sim._frozen, *self._maps, *self._records)
        kind = tuple((a.dtype, a.ndim, a.flags.c_contiguous, a.flags.writeable, a.flags.aligned)
                     for a in theirs)
        call = self._calls.get(kind)
        if call is None:
            n = self._n
            w = sim._walk
            sample = (self._pack, self._moves, np.empty(n, dtype=np.int64), *self._maps,
                      w._go, w._q, 0, self._hrows, 0, sim._frozen, False, *self._records, 0,
                      np.empty(n, dtype=np.int64), np.empty(n, dtype=bool), np.empty(n),
                      np.empty(self._out_shape, np.float32))
            types = tuple(kernel.typeof_pyval(a) for a in sample)
            if types not in kernel.overloads:
                kernel.compile(types)
            call = self._calls[kind] = kernel.get_overload(types)
        self._call, self._frozen = call, sim._frozen
        return kernel

    def _draw(self, w) -> None:
        """The walk's next block of draws (:meth:`saropt.world.victims.VictimWalk.step`: the
        same numbers, the same state left in the walk; ``go`` and ``q`` by
        :func:`saropt.env.kernels.walk_draws`)."""
        draws = w.rng.random((w._block, len(w.cells), 2))
        w._go = np.empty(draws.shape[:2], dtype=bool)
        w._q = np.empty(draws.shape[:2], dtype=np.int64)
        self.k.walk_draws(draws, w.stay, _THRESHOLDS, w._go, w._q)

    def _health_block(self, sim: Simulation) -> None:
        """The health trajectory's next block by :func:`saropt.env.kernels.health_block`
        (the numbers and the state :meth:`saropt.world.victims.HealthTrajectory.next`
        leaves), in ``_hrows`` ``(block + 1, V)``: row 0 the health now, then the block
        (the trajectory's rows)."""
        h = sim._health
        rows = self._hrows = np.empty((h._block + 1, len(h._last)))
        rows[0] = sim.victim_health
        self.k.health_block(h._last, self._model, rows[1:])
        h._rows, h._last = rows[1:], rows[-1].copy()

    def _health_next(self, sim: Simulation) -> np.ndarray:
        """``sim._health.next()`` with the trajectory's next block by the kernel
        (:func:`saropt.env.kernels.health_block`: the same numbers, the same state left in
        the :class:`saropt.world.victims.HealthTrajectory`)."""
        h = sim._health
        k = h._k
        if k == len(h._rows):
            rows = np.empty((h._block, len(h._last)))
            self.k.health_block(h._last, np.array(h.model), rows)
            h._rows, h._last = rows, rows[-1].copy()
            k = 0
        h._k = k + 1
        return h._rows[k]

    def _nothing(self, k: int) -> StepResult:
        """``StepResult(k, (), ())``, the result of a step without detections (immutable:
        made once per step number and shared)."""
        empty = self._empty
        while len(empty) <= k:
            empty.append(StepResult(len(empty), (), ()))
        return empty[k]

    def _episode(self, sim: Simulation) -> None:
        """What :meth:`step_windows` passes unchanged through an episode, from the
        simulation's state (made again on a new episode, or after a step of the simulation
        not made by :meth:`step_windows`): ``_maps`` the flat maps and the walk's arrays,
        ``_records`` the victim records, ``_nv`` the number of victims, ``_hrows`` the
        health rows, and ``_pack``, the kernel's tables
        (:func:`saropt.env.kernels.step_windows`)."""
        know = sim.knowledge
        if self._offsets is None:
            self._offsets, self._sigmas, self._starts = joined_stencils(sim)
            self._rows, self._row_starts = stencil_rows(self._offsets, self._starts)
            self._n = sim.n_robots
            self._out_shape = (sim.n_robots, *self.shape)
            self._moves = np.empty(sim.n_robots, dtype=np.int64)
        w = sim._walk
        nv = len(w.cells)
        if nv != know.local_known.shape[1]:
            know._size_victims(nv)
        k = int(self._starts[-1])
        parts = [np.concatenate([sim._next_by_move, sim._illegal_by_move]),
                 know._obstacles_flat, w._options.reshape(-1), w._step,
                 self._rows.reshape(-1), self._sigmas.view(np.int64), self._row_starts, self.chan,
                 np.zeros(k, dtype=np.int64), np.zeros(2 * sim.n_robots * nv, dtype=np.int64)]
        ends = np.cumsum([self.k.HEADER] + [len(p) for p in parts])
        pack = self._pack = np.zeros(ends[-1], dtype=np.int64)
        pack[:len(ends)] = ends
        for p, lo, hi in zip(parts, ends[:-1], ends[1:]):
            pack[lo:hi] = p
        lx, ly = sim.shape
        pack[self.k.LX], pack[self.k.LY], pack[self.k.RADIUS] = lx, ly, self.radius
        self._own = pack[pack[self.k.OWN]:pack[self.k.PAIRS]]
        self._pairs = pack[pack[self.k.PAIRS]:pack[self.k.END]].reshape(sim.n_robots * nv, 2)
        old = len(know._field_cells)
        self._own[:old] = know._field_cells
        pack[self.k.OLD] = old
        if not len(w._go):                              # no block drawn yet: empty, typed
            w._go, w._q = np.zeros((0, nv), dtype=bool), np.zeros((0, nv), dtype=np.int64)
        else:                                           # the types _draw gives them
            w._go = np.ascontiguousarray(w._go, dtype=bool)
            w._q = np.ascontiguousarray(w._q, dtype=np.int64)
        h = sim._health
        self._model = np.array(h.model)
        self._hrows = np.empty((1, nv))
        if len(h._rows):                                # the health's block computed already
            self._hrows = np.concatenate([sim.victim_health[None], h._rows])
            self._hrows[h._k] = sim.victim_health       # the row of now
            h._rows = self._hrows[1:]
        self._maps = (know._global_flat, know._local_flat, know._field, know._occupancy_flat,
                      w.cells, w._free)
        self._records = (know.seen_cell, know.seen_health, know.seen_step, know.local_known,
                         know.visited_mask)
        self._nv, self._ep_know = nv, know
        self._call = None                               # see _checked_call

    def windows(self, sim: Simulation) -> np.ndarray:
        """The egocentric windows ``(N, C, W, W)`` float32 of the simulation now (a new
        array), as :meth:`saropt.env.egocentric.EgoWindow.observe`."""
        know = sim.knowledge
        out = np.empty((sim.n_robots, *self.shape), dtype=np.float32)
        lx, ly = sim.shape
        self.k.windows(sim._cells, know._local_flat.reshape(sim.n_robots, -1),
                       know._occupancy_flat, know.local_known,
                       know.seen_cell, know.seen_health, self.chan, self.radius, lx, ly, out)
        return out
