"""The grid's neighbourhood: the 8 moves of a robot or a victim (section 2.2)."""

from __future__ import annotations

import numpy as np

__all__ = ["NEIGHBOURS", "free_neighbours"]

NEIGHBOURS = np.array(
    [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)], dtype=int
)
NEIGHBOURS.setflags(write=False)


def free_neighbours(pos: np.ndarray, blocked: np.ndarray) -> np.ndarray:
    """The 8-neighbours of ``pos`` inside the grid and not ``blocked``, as a ``(k, 2)`` array."""
    lx, ly = blocked.shape
    cand = np.asarray(pos, dtype=int) + NEIGHBOURS
    ok = (cand[:, 0] >= 0) & (cand[:, 0] < lx) & (cand[:, 1] >= 0) & (cand[:, 1] < ly)
    cand = cand[ok]
    return cand[~blocked[cand[:, 0], cand[:, 1]]]
