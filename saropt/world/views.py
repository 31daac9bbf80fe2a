"""What the controllers read and return: the mission view, known victims, decisions."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from saropt.world.sensor import Sensor

__all__ = ["Decision", "KnownVictim", "MissionView", "SupervisorCall"]


@dataclass(frozen=True)
class KnownVictim:
    """A victim as a map remembers it: where and when last seen, with the health perceived."""

    index: int
    position: tuple[int, int]
    health: float
    seen_step: int


@dataclass(frozen=True)
class MissionView:
    """What the controllers may read at step ``step`` (arrays are read-only views).

    - ``positions`` ``(N, 2)``: robots' current cells; ``sensors``: their sensors;
    - ``occupancy`` ``(Lx, Ly)`` bool: obstacles seen so far (W);
    - ``global_z`` ``(Lx, Ly)``: global scan uncertainty ``1 - C``;
    - ``local_z`` ``(N, Lx, Ly)``: each robot's own scan uncertainty ``1 - C_i``;
    - ``global_victims``: every perceived victim (V); ``local_victims[i]``: robot i's
      victim map V_i (victims in its field now and target victims it visited);
    - ``visited[i]``: indices of victims robot i has shared a cell with;
    - ``conflict``: a search conflict, ``card(E_i & E_j) > tau_int`` for some pair.
    """

    step: int
    positions: np.ndarray
    sensors: tuple[Sensor, ...]
    occupancy: np.ndarray
    global_z: np.ndarray
    local_z: np.ndarray
    global_victims: tuple[KnownVictim, ...]
    local_victims: tuple[tuple[KnownVictim, ...], ...]
    visited: tuple[frozenset[int], ...]
    conflict: bool = False

    @property
    def n_robots(self) -> int:
        return len(self.positions)

    @property
    def shape(self) -> tuple[int, int]:
        return self.global_z.shape  # type: ignore[return-value]


@dataclass(frozen=True)
class SupervisorCall:
    """One call of a supervisory solver: what it returned, for metrics.json's solver_stats."""

    step: int
    solver: str
    status: str
    objective: float | None
    bound: float | None
    gap: float | None
    time_s: float
    failed: bool
    warm_objective: float | None = None
    message: str = ""
    work: int = 0


@dataclass(frozen=True)
class Decision:
    """Each robot's path (an ``(l, 2)`` int array starting at its current cell).

    The simulator moves robot i to ``paths[i][1]`` (or keeps it in place when the
    path has one cell).  ``supervisor`` records a supervisor call made this step.
    """

    paths: tuple[np.ndarray, ...]
    supervisor: SupervisorCall | None = None
    info: dict = field(default_factory=dict)
