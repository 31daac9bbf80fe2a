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
from saropt.env.batch import joined_stencils
from saropt.world.victims import _THRESHOLDS

__all__ = ["CompiledStep", "load_kernels"]

_NO_GO = np.zeros(0, dtype=bool)                 # the walk's rows of a world without victims
_NO_Q = np.zeros(0, dtype=np.int64)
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
        self._ep: tuple | None = None               # see _episode
        self._ep_know = None
        self._offsets: np.ndarray | None = None     # the stencils, see _episode
        self._old = 0                               # the last fields' length (step_windows)
        self._empty: list[StepResult] = []          # see _nothing
        self._moves: np.ndarray | None = None       # see _moves_of, _episode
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
        self._walk(sim, health.astype(bool))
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

    def _walk(self, sim: Simulation, alive: np.ndarray) -> None:
        """The victims' walk step (:meth:`saropt.world.victims.VictimWalk.step`): the same
        blocks of draws from the walk's generator, the moves by the kernel."""
        w = sim._walk
        k = w._drawn
        if k == len(w._go):
            if not len(w.cells):
                return
            draws = w.rng.random((w._block, len(w.cells), 2))
            w._go = draws[..., 0] >= w.stay
            w._q = _THRESHOLDS.searchsorted(draws[..., 1], "right") * 256
            k = 0
        w._drawn = k + 1
        self.k.walk(w.cells, w._free, w._options, w._step, w._go[k], w._q[k], alive)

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
        ep = self._episode(sim)
        w, h = sim._walk, sim._health
        row = w._drawn
        if ep[2]:                                       # victims: the walk's row of draws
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
        n = self._n
        cells, illegal, gain = np.empty(n, dtype=np.int64), np.empty(n, dtype=bool), np.empty(n)
        out = np.zeros(self._out_shape, dtype=np.float32)
        maps, records = ep[0], ep[1]
        m = self.k.step_windows(
            self._pack, buf, sim._cells, maps[0], maps[1], maps[2], maps[3], maps[4], maps[5],
            self._goq, row, self._hrows, hrow, sim._frozen, bool(sim.found), records[0],
            records[1], records[2], records[3], records[4], k, cells, illegal, gain, out)
        know = sim.knowledge
        know._field_cells = self._own[:self._pack[self.k.OLD]]
        know.last_scan, know.new_obstacles = None, _NO_CELLS
        sim._cells, sim._cell_list = cells, cells.tolist()
        sim._positions = sim._legal_now = sim._victim_positions = None
        sim.victim_health = self._hrows[hrow + 1]
        if not m:
            return self._nothing(k), illegal, gain, out
        pairs = self._pairs
        return sim._detect(k, pairs[:m, 0], pairs[:m, 1]), illegal, gain, out

    def _draw(self, w) -> None:
        """The walk's next block of draws (:meth:`saropt.world.victims.VictimWalk.step`: the
        same numbers, the same state left in the walk), and ``_goq`` ``(block, 2, V)`` of
        them for :func:`saropt.env.kernels.step_windows`."""
        draws = w.rng.random((w._block, len(w.cells), 2))
        w._go = draws[..., 0] >= w.stay
        w._q = _THRESHOLDS.searchsorted(draws[..., 1], "right") * 256
        goq = self._goq = np.empty((w._block, 2, len(w.cells)), dtype=np.int64)
        goq[:, 0] = w._go
        goq[:, 1] = w._q

    def _health_block(self, sim: Simulation) -> None:
        """The health trajectory's next block by :func:`saropt.env.kernels.health_block`
        (the numbers and the state :meth:`saropt.world.victims.HealthTrajectory.next`
        leaves), in ``_hrows`` ``(block + 1, V)``: row 0 the health now, then the block
        (the trajectory's rows)."""
        h = sim._health
        rows = self._hrows = np.empty((h._block + 1, len(h._last)))
        rows[0] = sim.victim_health
        self.k.health_block(h._last, np.array(h.model), rows[1:])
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

    def _moves_of(self, moves: list[int]) -> np.ndarray:
        """``moves`` in an int64 buffer rewritten at every step (the kernel only reads it)."""
        buf = self._moves
        if buf is None or len(buf) != len(moves):
            buf = self._moves = np.empty(len(moves), dtype=np.int64)
        buf[:] = moves
        return buf

    def _nothing(self, k: int) -> StepResult:
        """``StepResult(k, (), ())``, the result of a step without detections (immutable:
        made once per step number and shared)."""
        empty = self._empty
        while len(empty) <= k:
            empty.append(StepResult(len(empty), (), ()))
        return empty[k]

    def _episode(self, sim: Simulation) -> tuple:
        """What :meth:`step_windows` passes unchanged through an episode (kept until the
        simulation's knowledge is replaced by a reset): the flat maps, the victim records
        and the number of victims; and ``_pack``, the kernel's tables of the episode
        (:func:`saropt.env.kernels.step_windows`)."""
        know = sim.knowledge
        if self._ep is not None and self._ep_know is know:
            return self._ep
        if self._offsets is None:
            self._offsets, self._sigmas, self._starts = joined_stencils(sim)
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
                 self._offsets.reshape(-1), self._sigmas.view(np.int64), self._starts, self.chan,
                 np.zeros(k, dtype=np.int64), np.zeros(2 * sim.n_robots * nv, dtype=np.int64)]
        ends = np.cumsum([self.k.HEADER] + [len(p) for p in parts])
        pack = self._pack = np.zeros(ends[-1], dtype=np.int64)
        pack[:len(parts)] = ends[:-1]
        for p, lo, hi in zip(parts, ends[:-1], ends[1:]):
            pack[lo:hi] = p
        lx, ly = sim.shape
        pack[self.k.LX], pack[self.k.LY], pack[self.k.RADIUS] = lx, ly, self.radius
        self._own = pack[pack[self.k.OWN]:pack[self.k.PAIRS]]
        self._pairs = pack[pack[self.k.PAIRS]:].reshape(sim.n_robots * nv, 2)
        old = len(know._field_cells)
        self._own[:old] = know._field_cells
        pack[self.k.OLD] = old
        self._goq = np.zeros((0, 2, nv), dtype=np.int64)
        if len(w._go):                                  # the walk's block drawn already
            self._goq = np.stack([w._go, w._q], axis=1).astype(np.int64)
        h = sim._health
        self._hrows = np.empty((1, nv))
        if len(h._rows):                                # the health's block computed already
            self._hrows = np.concatenate([sim.victim_health[None], h._rows])
            self._hrows[h._k] = sim.victim_health       # the row of now
            h._rows = self._hrows[1:]
        maps = (know._global_flat, know._local_flat, know._field, know._occupancy_flat,
                w.cells, w._free)
        records = (know.seen_cell, know.seen_health, know.seen_step, know.local_known,
                   know.visited_mask)
        self._ep, self._ep_know = (maps, records, nv), know
        return self._ep

    def windows(self, sim: Simulation) -> np.ndarray:
        """The egocentric windows ``(N, C, W, W)`` float32 of the simulation now (a new
        array), as :meth:`saropt.env.egocentric.EgoWindow.observe`."""
        know = sim.knowledge
        out = np.zeros((sim.n_robots, *self.shape), dtype=np.float32)
        lx, ly = sim.shape
        self.k.windows(sim._cells, know._local_flat.reshape(sim.n_robots, -1),
                       know._occupancy_flat, know.local_known,
                       know.seen_cell, know.seen_health, self.chan, self.radius, lx, ly, out)
        return out
