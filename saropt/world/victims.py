"""The victims' dynamics: random walk (section 2.3) and health, eq. 8-9."""

from __future__ import annotations

import numpy as np

from saropt.world.grid import free_neighbours

__all__ = ["health_step", "walk_step"]


def health_step(h: np.ndarray, alpha: float, beta: float, gamma: float, critical: float) -> np.ndarray:
    """h(k+1) = max(h + dh, 0) with dh = -alpha if h >= h_crit else beta*h - gamma (eq. 8-9)."""
    h = np.asarray(h, dtype=float)
    dh = np.where(h >= critical, -alpha, beta * h - gamma)  # eq. 8
    return np.maximum(h + dh, 0.0)  # eq. 9


def walk_step(pos: np.ndarray, alive: np.ndarray, obstacles: np.ndarray, stay: float,
              rng: np.random.Generator) -> np.ndarray:
    """One step of every living victim's random walk, in victim order.

    A victim stays with probability ``p_s``; otherwise it moves to one of its free
    8-neighbours (inside the grid, no obstacle, no other victim's cell) with equal
    probability ``(1 - p_s) / n_free``; with no free neighbour it stays.  Deceased
    victims (health 0) do not move.  Two draws per living victim, always, so the
    stream does not depend on the outcome.
    """
    pos = np.array(pos, dtype=int)
    occupied = {tuple(p) for p in pos}
    for v in range(len(pos)):
        u, w = rng.random(2)
        if not alive[v] or u < stay:
            continue
        cand = [c for c in map(tuple, free_neighbours(pos[v], obstacles)) if c not in occupied]
        if not cand:
            continue
        new = cand[min(int(w * len(cand)), len(cand) - 1)]
        occupied.discard(tuple(pos[v]))
        occupied.add(new)
        pos[v] = new
    return pos
