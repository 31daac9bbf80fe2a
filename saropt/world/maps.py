"""The robots' knowledge: occupancy map W, certainty maps C and C_i, victim maps V and V_i."""

from __future__ import annotations

import numpy as np

from saropt.world.sensor import Sensor, scan_window
from saropt.world.views import KnownVictim, MissionView

__all__ = ["Knowledge"]


class Knowledge:
    """The maps of section 2, updated by :meth:`scan`, :meth:`perceive` and :meth:`visit`.

    - ``occupancy`` (W): obstacles seen so far.  Obstacles block movement, not sight:
      every obstacle inside a perception field is seen.
    - ``global_z``: uncertainty ``1 - C`` from every robot's scans (eq. 1-4);
      ``local_z[i]``: from robot i's own scans only.
    - V_i, the paper's forgetting rule -- the victims in robot i's perception field
      now, plus the victims robot i has visited (shared a cell with); every other
      victim is forgotten when it leaves the field: ``local_known`` ``(N, V)`` bool.
    - Robot i's latest perception of victim v, kept when V_i forgets it:
      ``seen_pos`` ``(N, V, 2)``, ``seen_health`` ``(N, V)``, ``seen_step``
      ``(N, V)`` (-1: never seen).  V_i is these records where ``local_known``.
    - V, every perceived victim with its last position, health and time: for each
      victim, the latest record over the robots (:meth:`known_victims`).
    - ``visited[i]`` (and ``visited_mask``): the victims robot i has shared a cell with.

    The victim arrays are sized by the first :meth:`perceive` (``(N, 0)`` before).
    """

    def __init__(self, z0: np.ndarray, sensors: tuple[Sensor, ...]) -> None:
        self.sensors = sensors
        self.radii = np.array([s.radius for s in sensors], dtype=float)[:, None]
        self.occupancy = np.zeros(z0.shape, dtype=bool)
        self.global_z = np.array(z0, dtype=float)
        self.local_z = np.repeat(self.global_z[None], len(sensors), axis=0)
        self.visited: list[set[int]] = [set() for _ in sensors]
        self._obstacles: np.ndarray | None = None
        self._windows: dict = {}
        self._size_victims(0)

    def _size_victims(self, nv: int) -> None:
        n = len(self.sensors)
        self.local_known = np.zeros((n, nv), dtype=bool)
        self.seen_pos = np.zeros((n, nv, 2), dtype=int)
        self.seen_health = np.zeros((n, nv))
        self.seen_step = np.full((n, nv), -1, dtype=int)
        self.visited_mask = np.zeros((n, nv), dtype=bool)

    def scan(self, positions: np.ndarray, obstacles: np.ndarray) -> None:
        """Every robot scans from its cell: eq. 1-2 on C and C_i; W learns the obstacles seen.

        ``obstacles`` is the true obstacle map, the same on every call.  The windows
        of the maps around each (robot, cell) are cached as views, so the maps are
        changed in place and never replaced.
        """
        if obstacles is not self._obstacles:
            self._obstacles, self._windows = obstacles, {}
        windows = self._windows
        multiply = np.multiply
        for i, (x, y) in enumerate(positions.tolist()):
            w = windows.get((i, x, y))
            if w is None:
                # first scan of robot i from this cell: W learns the obstacles in its field
                # (obstacles are static, so a later scan from here would add nothing)
                sx, sy, sigma, field = scan_window((x, y), self.sensors[i], obstacles.shape)
                self.occupancy[sx, sy] |= obstacles[sx, sy] & field
                w = windows[(i, x, y)] = (self.global_z[sx, sy], self.local_z[i, sx, sy], sigma)
            gz, lz, sigma = w
            multiply(gz, sigma, out=gz)
            multiply(lz, sigma, out=lz)

    def perceive(self, step: int, positions: np.ndarray, victim_pos: np.ndarray,
                 victim_health: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Record the victims inside each perception field (V and V_i), then apply forgetting.

        Returns the (robot, victim) index pairs that share a cell, robot-major (a
        victim in the robot's cell is inside its field, so it is kept in V_i this
        step whether or not :meth:`visit` is called before).
        """
        nv = len(victim_pos)
        if nv != self.local_known.shape[1]:
            self._size_victims(nv)
        diff = victim_pos[None, :, :] - positions[:, None, :]
        dist = np.hypot(diff[..., 0], diff[..., 1])
        inside = dist <= self.radii
        np.copyto(self.seen_pos, victim_pos[None], where=inside[..., None])
        np.copyto(self.seen_health, victim_health, where=inside)
        np.copyto(self.seen_step, step, where=inside)
        self.local_known = inside | (self.local_known & self.visited_mask)
        return np.nonzero(dist == 0)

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
        pos, health, step = self.seen_pos[who, idx], self.seen_health[who, idx], self.seen_step[who, idx]
        return tuple(KnownVictim(v, (x, y), h, s) for v, (x, y), h, s in
                     zip(idx.tolist(), pos.tolist(), health.tolist(), step.tolist()))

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
