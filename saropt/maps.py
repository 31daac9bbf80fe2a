"""The robots' knowledge: occupancy map W, certainty maps C and C_i, victim maps V and V_i."""

from __future__ import annotations

import numpy as np

from saropt.controllers.base import KnownVictim, MissionView
from saropt.sensor import Sensor, scan_window

__all__ = ["Knowledge"]


class Knowledge:
    """The maps of section 2, updated by :meth:`scan`, :meth:`perceive` and :meth:`visit`.

    - ``occupancy`` (W): obstacles seen so far.  Obstacles block movement, not sight:
      every obstacle inside a perception field is seen.
    - ``global_z``: uncertainty ``1 - C`` from every robot's scans (eq. 1-4);
      ``local_z[i]``: from robot i's own scans only.
    - V, every perceived victim with its last position, health and time, as arrays
      over the victims: ``seen`` ``(V,)`` bool, ``seen_pos`` ``(V, 2)``,
      ``seen_health`` ``(V,)``, ``seen_step`` ``(V,)``.
    - V_i, the paper's forgetting rule -- the victims in robot i's perception field
      now, plus the victims robot i has visited (shared a cell with); every other
      victim is forgotten when it leaves the field: ``local_known`` ``(N, V)`` bool,
      ``local_pos`` ``(N, V, 2)``, ``local_health`` ``(N, V)``, ``local_step``
      ``(N, V)`` (meaningful where ``local_known``).
    - ``visited[i]``: the victims robot i has shared a cell with.

    The victim arrays are sized by the first :meth:`perceive` (``(0, ...)`` before).
    """

    def __init__(self, z0: np.ndarray, sensors: tuple[Sensor, ...]) -> None:
        self.sensors = sensors
        self.radii = np.array([s.radius for s in sensors], dtype=float)
        self.occupancy = np.zeros(z0.shape, dtype=bool)
        self.global_z = np.array(z0, dtype=float)
        self.local_z = np.repeat(self.global_z[None], len(sensors), axis=0)
        self.visited: list[set[int]] = [set() for _ in sensors]
        self._size_victims(0)

    def _size_victims(self, nv: int) -> None:
        n = len(self.sensors)
        self.seen = np.zeros(nv, dtype=bool)
        self.seen_pos = np.zeros((nv, 2), dtype=int)
        self.seen_health = np.zeros(nv)
        self.seen_step = np.zeros(nv, dtype=int)
        self.local_known = np.zeros((n, nv), dtype=bool)
        self.local_pos = np.zeros((n, nv, 2), dtype=int)
        self.local_health = np.zeros((n, nv))
        self.local_step = np.zeros((n, nv), dtype=int)
        self.visited_mask = np.zeros((n, nv), dtype=bool)

    def scan(self, positions: np.ndarray, obstacles: np.ndarray) -> None:
        """Every robot scans from its cell: eq. 1-2 on C and C_i; W learns the obstacles seen."""
        shape = obstacles.shape
        for i, sensor in enumerate(self.sensors):
            sx, sy, sigma, field = scan_window(positions[i], sensor, shape)
            self.global_z[sx, sy] *= sigma
            self.local_z[i, sx, sy] *= sigma
            self.occupancy[sx, sy] |= obstacles[sx, sy] & field

    def perceive(self, step: int, positions: np.ndarray, victim_pos: np.ndarray,
                 victim_health: np.ndarray) -> None:
        """Record the victims inside each perception field (V and V_i), then apply forgetting."""
        nv = len(victim_pos)
        if nv != len(self.seen):
            self._size_victims(nv)
        if nv == 0:
            return
        diff = victim_pos[None, :, :] - np.asarray(positions)[:, None, :]
        inside = np.hypot(diff[..., 0], diff[..., 1]) <= self.radii[:, None]
        robots, victims = np.nonzero(inside)
        self.local_pos[robots, victims] = victim_pos[victims]
        self.local_health[robots, victims] = victim_health[victims]
        self.local_step[robots, victims] = step
        self.local_known = inside | (self.local_known & self.visited_mask)
        anyone = inside.any(axis=0)
        self.seen |= anyone
        self.seen_pos[anyone] = victim_pos[anyone]
        self.seen_health[anyone] = victim_health[anyone]
        self.seen_step[anyone] = step

    def visit(self, robot: int, victim: int) -> None:
        """Robot ``robot`` shared a cell with ``victim``: it keeps the victim in V_i."""
        self.visited[robot].add(victim)
        self.visited_mask[robot, victim] = True

    def known_victims(self, robot: int | None = None) -> tuple[KnownVictim, ...]:
        """V (``robot`` None) or V_i, in victim order."""
        if robot is None:
            idx, pos, health, step = (np.flatnonzero(self.seen), self.seen_pos,
                                      self.seen_health, self.seen_step)
        else:
            idx, pos, health, step = (np.flatnonzero(self.local_known[robot]), self.local_pos[robot],
                                      self.local_health[robot], self.local_step[robot])
        return tuple(KnownVictim(v, (x, y), h, s) for v, (x, y), h, s in
                     zip(idx.tolist(), pos[idx].tolist(), health[idx].tolist(), step[idx].tolist()))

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
