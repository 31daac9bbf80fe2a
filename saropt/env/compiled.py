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

import numpy as np

from saropt.errors import InputError
from saropt.extras import install_line, missing_modules
from saropt.simulation import Simulation, StepResult
from saropt.world.victims import _THRESHOLDS

__all__ = ["CompiledStep", "load_kernels"]


def load_kernels():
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
        stepped = sim._health.next()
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

    def windows(self, sim: Simulation) -> np.ndarray:
        """The egocentric windows ``(N, C, W, W)`` float32 of the simulation now (a new
        array), as :meth:`saropt.env.egocentric.EgoWindow.observe`."""
        know = sim.knowledge
        out = np.zeros((sim.n_robots, *self.shape), dtype=np.float32)
        lx, ly = sim.shape
        self.k.windows(sim._cells, know._local_flat, know._occupancy_flat, know.local_known,
                       know.seen_cell, know.seen_health, self.chan, self.radius, lx, ly, out)
        return out
