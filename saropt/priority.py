"""Inputs of the fuzzy controller per cell, and the priority maps built from them.

For robot i the fuzzy inputs of a cell are (docs/model.md, "Local fuzzy controller"):

- ``e_v``: the probability that a victim is in the cell: ``(1 - eta_i) * exp(-r)``
  (the proximal factor of eq. 3) at the cell of a victim the robot knows, with ``r``
  the robot's distance to that cell; elsewhere the configured floor ``e_v_floor``;
- ``h_v``: that victim's perceived health; 100 (stable) where no victim is known;
- ``c``: the scan certainty of the cell.

Victims robot i has already visited (shared a cell with) are served: they stay in
its victim map V_i, as the paper says, and it uses them to not be drawn back to
them -- their cells take the floor like any empty cell.  Obstacles get priority 0.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from saropt.world.views import KnownVictim
from saropt.fuzzy.fast import priority_map
from saropt.fuzzy.membership import FuzzyConfig
from saropt.world.sensor import Sensor

__all__ = ["fuzzy_inputs", "priority_on"]


def fuzzy_inputs(shape: tuple[int, int], pos: np.ndarray, sensor: Sensor, z: np.ndarray,
                 victims: Iterable[KnownVictim], served: frozenset[int] | set[int],
                 floor: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The maps (e_v, h_v, c) of robot at ``pos`` for the victims it knows."""
    e_v = np.full(shape, floor)
    h_v = np.full(shape, 100.0)
    for v in victims:
        if v.index in served:
            continue
        r = float(np.hypot(v.position[0] - pos[0], v.position[1] - pos[1]))
        p = (1.0 - sensor.eta) * np.exp(-r)
        if p > e_v[v.position]:
            e_v[v.position] = p
            h_v[v.position] = v.health
    return e_v, h_v, 1.0 - z


def priority_on(mask: np.ndarray, inputs: tuple[np.ndarray, np.ndarray, np.ndarray],
                obstacles: np.ndarray, config: FuzzyConfig) -> np.ndarray:
    """rho on the cells of ``mask`` (0 elsewhere and on obstacles), evaluated only there."""
    rho = np.zeros(mask.shape)
    e_v, h_v, c = inputs
    rho[mask] = priority_map(e_v[mask], h_v[mask], c[mask], config, obstacles=obstacles[mask])
    return rho
