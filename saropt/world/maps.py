"""The robots' knowledge: occupancy map W, certainty maps C and C_i, victim maps V and V_i."""

from __future__ import annotations

import numpy as np

from saropt.world.views import KnownVictim, MissionView
from saropt.world.sensor import Sensor, apply_scan, stencil

__all__ = ["Knowledge"]


class Knowledge:
    """The maps of section 2, updated by :meth:`scan`, :meth:`perceive` and :meth:`visit`.

    - ``occupancy`` (W): obstacles seen so far.  Obstacles block movement, not sight:
      every obstacle inside a perception field is seen.
    - ``global_z``: uncertainty ``1 - C`` from every robot's scans (eq. 1-4);
      ``local_z[i]``: from robot i's own scans only.
    - ``global_victims`` (V): every perceived victim, last position, health, time.
    - ``local_victims[i]`` (V_i): the paper's forgetting rule -- the victims in robot
      i's perception field now, plus the victims robot i has visited (shared a cell
      with); every other victim is forgotten when it leaves the field.
    """

    def __init__(self, z0: np.ndarray, sensors: tuple[Sensor, ...]) -> None:
        self.sensors = sensors
        self.occupancy = np.zeros(z0.shape, dtype=bool)
        self.global_z = np.array(z0, dtype=float)
        self.local_z = np.repeat(self.global_z[None], len(sensors), axis=0)
        self.global_victims: dict[int, KnownVictim] = {}
        self.local_victims: list[dict[int, KnownVictim]] = [{} for _ in sensors]
        self.visited: list[set[int]] = [set() for _ in sensors]

    def scan(self, positions: np.ndarray, obstacles: np.ndarray) -> None:
        """Every robot scans from its cell: eq. 1-2 on C and C_i; W learns the obstacles seen."""
        for i, (pos, sensor) in enumerate(zip(positions, self.sensors)):
            p = (int(pos[0]), int(pos[1]))
            apply_scan(self.global_z, p, sensor)
            apply_scan(self.local_z[i], p, sensor)
            st = stencil(float(sensor.radius), float(sensor.eta))
            x, y = p[0] + st.dx, p[1] + st.dy
            ok = (x >= 0) & (x < obstacles.shape[0]) & (y >= 0) & (y < obstacles.shape[1])
            self.occupancy[x[ok], y[ok]] |= obstacles[x[ok], y[ok]]

    def perceive(self, step: int, positions: np.ndarray, victim_pos: np.ndarray,
                 victim_health: np.ndarray) -> None:
        """Record the victims inside each perception field (V and V_i), then apply forgetting."""
        for i, (pos, sensor) in enumerate(zip(positions, self.sensors)):
            d = np.hypot(*(victim_pos - pos).T) if len(victim_pos) else np.zeros(0)
            inside = set(np.flatnonzero(d <= sensor.radius).tolist())
            local = self.local_victims[i]
            for v in inside:
                kv = KnownVictim(v, (int(victim_pos[v, 0]), int(victim_pos[v, 1])),
                                 float(victim_health[v]), step)
                local[v] = kv
                self.global_victims[v] = kv
            for v in list(local):
                if v not in inside and v not in self.visited[i]:
                    del local[v]

    def visit(self, robot: int, victim: int) -> None:
        """Robot ``robot`` shared a cell with ``victim``: it keeps the victim in V_i."""
        self.visited[robot].add(victim)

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
            global_victims=tuple(self.global_victims[v] for v in sorted(self.global_victims)),
            local_victims=tuple(tuple(d[v] for v in sorted(d)) for d in self.local_victims),
            visited=tuple(frozenset(s) for s in self.visited),
            conflict=conflict,
        )
