"""The search-conflict indicator of section 3.2: card(E_i & E_j) > tau_int for a pair i, j."""

from __future__ import annotations

import numpy as np

from saropt.world.sensor import Sensor, perception_mask

__all__ = ["overlap_counts", "search_conflict"]


def overlap_counts(positions: np.ndarray, sensors: tuple[Sensor, ...],
                   shape: tuple[int, int]) -> np.ndarray:
    """card(E_i & E_j) for every pair, an ``(N, N)`` int array (diagonal: card(E_i))."""
    masks = np.stack([perception_mask(shape, (int(p[0]), int(p[1])), s.radius)
                      for p, s in zip(positions, sensors)]).reshape(len(sensors), -1)
    m = masks.astype(np.int32)
    return m @ m.T


def search_conflict(positions: np.ndarray, sensors: tuple[Sensor, ...],
                    shape: tuple[int, int], tau_int: int) -> bool:
    """True if the perception fields of some pair of robots share more than ``tau_int`` cells."""
    if len(sensors) < 2:
        return False
    counts = overlap_counts(positions, sensors, shape)
    iu = np.triu_indices(len(sensors), k=1)
    return bool((counts[iu] > tau_int).any())
