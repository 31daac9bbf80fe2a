"""The robots' knowledge: occupancy map W, certainty maps C and C_i, victim maps V and V_i."""

from __future__ import annotations

import numpy as np

from saropt.world.sensor import ScanPlans, Sensor, scan_window
from saropt.world.views import KnownVictim, MissionView

__all__ = ["Knowledge"]

_NO_CELLS = np.zeros(0, dtype=np.intp)
_NO_CELLS.setflags(write=False)
_NO_PAIRS = (_NO_CELLS, _NO_CELLS)


class _EpisodePlans(dict):
    """Robot ``robot``'s scan plans by flat cell for one episode (:meth:`ScanPlans.plan`),
    fetched on the first scan from a cell, whose field cells are then appended to ``first``."""

    __slots__ = ("plans", "robot", "first")

    def __init__(self, plans: ScanPlans, robot: int, first: list) -> None:
        super().__init__()
        self.plans, self.robot, self.first = plans, robot, first

    def __missing__(self, cell: int) -> np.ndarray:
        p = self[cell] = self.plans.plan(self.robot, cell)
        self.first.append(p[0])
        return p


class Knowledge:
    """The maps of section 2, updated by :meth:`scan`, :meth:`perceive` and :meth:`visit`.

    - ``occupancy`` (W): obstacles seen so far.  Obstacles block movement, not sight:
      every obstacle inside a perception field is seen.
    - ``global_z``: uncertainty ``1 - C`` from every robot's scans (eq. 1-4);
      ``local_z[i]``: from robot i's own scans only.  Both are views of one array
      ``(N + 1, Lx, Ly)``, changed in place, never replaced.
    - V_i, the paper's forgetting rule -- the victims in robot i's perception field
      now, plus the victims robot i has visited (shared a cell with); every other
      victim is forgotten when it leaves the field: ``local_known`` ``(N, V)`` bool.
    - Robot i's latest perception of victim v, kept when V_i forgets it:
      ``seen_cell`` ``(N, V)`` (flat cell ``x * Ly + y``; ``seen_pos`` ``(N, V, 2)`` the
      same as cells), ``seen_health`` ``(N, V)``, ``seen_step`` ``(N, V)`` (-1: never
      seen).  V_i is these records where ``local_known``.
    - V, every perceived victim with its last position, health and time: for each
      victim, the latest record over the robots (:meth:`known_victims`).
    - ``visited[i]`` (and ``visited_mask``): the victims robot i has shared a cell with.

    Two implementations of the updates: :meth:`scan` and :meth:`perceive_cells`
    (vectorised, what the simulator runs) and :meth:`scan_reference` and
    :meth:`perceive` (the equations written out plainly; ``reference=True`` makes
    :meth:`scan` and :meth:`perceive_cells` call them); the tests check that they leave
    the same maps, bit for bit.  After :meth:`scan`: ``last_scan`` ``(own, before,
    after, plans)`` (the robot-major cells ``i * Lx * Ly + cell`` of ``local_z`` it
    changed, their values before and after, and each robot's :meth:`ScanPlans.plan`, in
    robot order, whose lengths say where each robot's part begins), :meth:`scan_changes`,
    :meth:`scan_gain`, and ``new_obstacles`` (the obstacles inside the fields scanned
    from a cell for the first time in the episode, W True there; may repeat cells).

    The victim arrays are sized by the first perception (``(N, 0)`` before).
    """

    def __init__(self, z0: np.ndarray, sensors: tuple[Sensor, ...],
                 plans: ScanPlans | None = None, reference: bool = False) -> None:
        self.sensors = sensors
        self.reference = bool(reference)
        n = len(sensors)
        shape = z0.shape
        self.plans = plans if plans is not None else ScanPlans(sensors, shape)
        self.radii = np.array([s.radius for s in sensors], dtype=float)[:, None]
        self.occupancy = np.zeros(shape, dtype=bool)
        self._size = int(z0.size)
        maps = np.empty((n + 1, *shape))
        maps[:] = z0
        self.global_z = maps[0]
        self.local_z = maps[1:]
        self._global_flat = self.global_z.reshape(-1)
        self._local_flat = self.local_z.reshape(-1)
        self._occupancy_flat = self.occupancy.reshape(-1)
        self._ly = shape[1]
        self.visited: list[set[int]] = [set() for _ in sensors]
        self._obstacles: np.ndarray | None = None
        self._obstacles_flat: np.ndarray | None = None
        self._first: list[np.ndarray] = []      # the fields scanned from a cell for the first time
        self._plans_now = [_EpisodePlans(self.plans, i, self._first) for i in range(n)]
        # field[i, cell]: cell in robot i's perception field at its last scan (robot-major)
        self._field = np.zeros(n * self._size, dtype=bool)
        self._fields = self._field.reshape(n, self._size)
        self._field_cells = _NO_CELLS
        self.last_scan: tuple | None = None
        self.new_obstacles = _NO_CELLS
        self._size_victims(0)

    def _size_victims(self, nv: int) -> None:
        n = len(self.sensors)
        self.local_known = np.zeros((n, nv), dtype=bool)
        self.seen_cell = np.zeros((n, nv), dtype=np.intp)
        self.seen_health = np.zeros((n, nv))
        self.seen_step = np.full((n, nv), -1, dtype=int)
        self.visited_mask = np.zeros((n, nv), dtype=bool)

    @property
    def seen_pos(self) -> np.ndarray:
        """``(N, V, 2)``: ``seen_cell`` as ``(x, y)`` (a new array)."""
        return np.stack(np.divmod(self.seen_cell, self._ly), axis=-1)

    # ------------------------------------------------------------------ scans (eq. 1-4)
    def scan(self, positions: np.ndarray, obstacles: np.ndarray) -> None:
        """Every robot scans from its cell: eq. 1-2 on C and C_i; W learns the obstacles seen.

        ``positions`` ``(N, 2)``, or the flat cells ``x * Ly + y`` as a list of N ints;
        ``obstacles`` is the true obstacle map, the same on every call.  The robots'
        factors multiply into C in robot order (``np.multiply.at``), as
        :meth:`scan_reference` does one robot after the other.
        """
        if obstacles is not self._obstacles:
            self._obstacles, self._obstacles_flat = obstacles, obstacles.reshape(-1)
        if self.reference:
            if not isinstance(positions, np.ndarray):
                positions = np.array(np.divmod(positions, self._ly)).T.reshape(-1, 2)
            return self.scan_reference(positions, obstacles)
        if isinstance(positions, np.ndarray):
            positions = (positions[:, 0] * self._ly + positions[:, 1]).tolist()
        packs = [plans[cell] for plans, cell in zip(self._plans_now, positions)]
        plan = packs[0] if len(packs) == 1 else np.concatenate(packs, axis=1)
        cells, own, sigma = plan[0], plan[1], plan[2].view(np.float64)
        np.multiply.at(self._global_flat, cells, sigma)        # eq. 1-2, in robot order
        before = self._local_flat[own]
        after = before * sigma
        self._local_flat[own] = after
        self.last_scan = (own, before, after, packs)
        field = self._field
        field[self._field_cells] = False
        field[own] = True
        self._field_cells = own
        first = self._first
        if first:                        # W learns the obstacles of a field once
            seen = first[0] if len(first) == 1 else np.concatenate(first)
            first.clear()
            new = seen[self._obstacles_flat[seen]]
            self._occupancy_flat[new] = True
            self.new_obstacles = new
        else:
            self.new_obstacles = _NO_CELLS

    def scan_reference(self, positions: np.ndarray, obstacles: np.ndarray) -> None:
        """:meth:`scan` written out: for each robot in turn, its window times sigma_i (eq. 1-3)."""
        for i, (x, y) in enumerate(np.asarray(positions).tolist()):
            sx, sy, sigma, field = scan_window((x, y), self.sensors[i], obstacles.shape)
            self.occupancy[sx, sy] |= obstacles[sx, sy] & field
            self.global_z[sx, sy] *= sigma
            self.local_z[i, sx, sy] *= sigma
        self.last_scan = None
        self.new_obstacles = _NO_CELLS
        self._field_cells = _NO_CELLS

    def scan_changes(self) -> tuple[np.ndarray, np.ndarray] | None:
        """What the last :meth:`scan` changed in the robots' own maps: ``(cells, values)``,
        the robot-major flat cells ``i * Lx * Ly + x * Ly + y`` of ``local_z`` and their new
        values; None after :meth:`scan_reference`."""
        if self.last_scan is None:
            return None
        own, _, after, _ = self.last_scan
        return own, after

    def scan_gain(self) -> np.ndarray | None:
        """``(N,)``: the uncertainty the last :meth:`scan` removed from each robot's own map
        (the certainty C_i gained, summed over the cells of its field); None after
        :meth:`scan_reference`."""
        scan = self.last_scan
        if scan is None:
            return None
        _, before, after, packs = scan
        if len(packs) == 1:
            return (before - after).sum(keepdims=True)
        starts = [0]
        for p in packs[:-1]:
            starts.append(starts[-1] + p.shape[1])
        return np.add.reduceat(before - after, starts)

    # ------------------------------------------------------------------ victims
    def perceive(self, step: int, positions: np.ndarray, victim_pos: np.ndarray,
                 victim_health: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Record the victims inside each perception field (V and V_i), then apply forgetting.

        Returns the (robot, victim) index pairs that share a cell, robot-major (a
        victim in the robot's cell is inside its field, so it is kept in V_i this
        step whether or not :meth:`visit` is called before).  The reference of
        :meth:`perceive_cells`.
        """
        nv = len(victim_pos)
        if nv != self.local_known.shape[1]:
            self._size_victims(nv)
        diff = victim_pos[None, :, :] - positions[:, None, :]
        dist = np.hypot(diff[..., 0], diff[..., 1])
        inside = dist <= self.radii
        cells = victim_pos[:, 0] * self._ly + victim_pos[:, 1]
        np.copyto(self.seen_cell, cells, where=inside)
        np.copyto(self.seen_health, victim_health, where=inside)
        np.copyto(self.seen_step, step, where=inside)
        self.local_known = inside | (self.local_known & self.visited_mask)
        return np.nonzero(dist == 0)

    def perceive_cells(self, step: int, robot_cells: np.ndarray, victim_cells: np.ndarray,
                       victim_health: np.ndarray, shared: bool = True
                       ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`perceive` after :meth:`scan` from the same cells, with the robots' and
        victims' flat cells ``x * Ly + y``: the fields are the cells that scan acted on.
        ``shared=False``: the caller knows that no robot shares a cell with a victim.
        With ``reference=True``, :meth:`perceive` on the same cells.

        V_i is the victims inside the field plus the visited ones (``visited_mask``:
        a visited victim was inside the field when visited, so it is in V_i since, and
        ``inside | (local_known & visited_mask)`` is ``inside | visited_mask``).
        """
        if self.reference:
            ly = self._ly
            return self.perceive(step, np.stack(np.divmod(robot_cells, ly), axis=-1),
                                 np.stack(np.divmod(victim_cells, ly), axis=-1), victim_health)
        nv = len(victim_cells)
        if nv != self.local_known.shape[1]:
            self._size_victims(nv)
        inside = self._fields.take(victim_cells, axis=1)
        np.putmask(self.seen_cell, inside, victim_cells)          # (V,) repeats over the robots
        np.putmask(self.seen_health, inside, victim_health)
        np.putmask(self.seen_step, inside, step)
        np.bitwise_or(inside, self.visited_mask, out=self.local_known)     # in place
        if not shared:
            return _NO_PAIRS
        return (victim_cells == robot_cells[:, None]).nonzero()

    def visit(self, robot: int, victim: int) -> None:
        """Robot ``robot`` shared a cell with ``victim``: it keeps the victim in V_i."""
        self.visited[robot].add(victim)
        self.visited_mask[robot, victim] = True

    def known_victims(self, robot: int | None = None) -> tuple[KnownVictim, ...]:
        """V (``robot`` None: each victim's latest record over the robots) or V_i, in victim order."""
        if robot is None:
            latest = self.seen_step.argmax(axis=0) if self.seen_step.size else np.zeros(0, int)
            cols = np.arange(self.seen_step.shape[1])
            idx = np.flatnonzero(self.seen_step[latest, cols] >= 0)
            who = latest[idx]
        else:
            idx = np.flatnonzero(self.local_known[robot])
            who = np.full(len(idx), robot)
        cell, health = self.seen_cell[who, idx], self.seen_health[who, idx]
        step = self.seen_step[who, idx]
        ly = self._ly
        return tuple(KnownVictim(v, divmod(c, ly), h, s) for v, c, h, s in
                     zip(idx.tolist(), cell.tolist(), health.tolist(), step.tolist()))

    def view(self, step: int, positions: np.ndarray, conflict: bool = False) -> MissionView:
        """A read-only snapshot for the controllers."""

        def ro(a: np.ndarray) -> np.ndarray:
            v = a.view()
            v.setflags(write=False)
            return v

        return MissionView(
            step=step,
            positions=ro(np.array(positions, dtype=int)),
            sensors=self.sensors,
            occupancy=ro(self.occupancy),
            global_z=ro(self.global_z),
            local_z=ro(self.local_z),
            global_victims=self.known_victims(),
            local_victims=tuple(self.known_victims(i) for i in range(len(self.sensors))),
            visited=tuple(frozenset(s) for s in self.visited),
            conflict=conflict,
        )
