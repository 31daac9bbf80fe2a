"""Where a known victim may be: its position distribution under the random-walk model.

A victim stays with probability ``p_s`` and otherwise moves to one of its free
8-neighbours (known obstacles excluded) with equal probability.  Starting from a
point mass where it was last seen, ``age`` steps ago, the distribution is pushed
forward ``age + j`` steps for every path index ``j`` of the horizon.  Other
victims' cells are not excluded (the supervisor does not know where they are
now); this slightly over-spreads the distribution.
"""

from __future__ import annotations

import numpy as np

from saropt.world.grid import NEIGHBOURS

__all__ = ["NEIGHBOURS", "free_neighbour_count", "position_distributions", "walk_step"]



def _shift(a: np.ndarray, dx: int, dy: int) -> np.ndarray:
    """``out[x, y] = a[x - dx, y - dy]`` with zeros shifted in."""
    out = np.zeros_like(a)
    lx, ly = a.shape[-2:]
    xs = slice(max(dx, 0), lx + min(dx, 0))
    xd = slice(max(-dx, 0), lx + min(-dx, 0))
    ys = slice(max(dy, 0), ly + min(dy, 0))
    yd = slice(max(-dy, 0), ly + min(-dy, 0))
    out[..., xs, ys] = a[..., xd, yd]
    return out


def free_neighbour_count(obstacles: np.ndarray) -> np.ndarray:
    """n_free(x, y): how many of a cell's 8 neighbours are inside the grid and free."""
    free = (~obstacles).astype(float)
    return sum(_shift(free, -dx, -dy) for dx, dy in NEIGHBOURS)


def walk_step(p: np.ndarray, obstacles: np.ndarray, stay: float) -> np.ndarray:
    """One step of the victims' random walk applied to distribution(s) ``p`` (..., Lx, Ly)."""
    free = ~obstacles
    nfree = free_neighbour_count(obstacles)
    move = np.where(nfree > 0, (1.0 - stay) / np.maximum(nfree, 1), 0.0)
    stay_mass = np.where(nfree > 0, stay, 1.0)
    out = p * stay_mass
    outflow = p * move
    for dx, dy in NEIGHBOURS:
        out += _shift(outflow, dx, dy) * free
    return out


def position_distributions(
    victim_pos: np.ndarray,
    victim_age: np.ndarray,
    obstacles: np.ndarray,
    stay: float,
    horizon: int,
) -> np.ndarray:
    """pi[v, j] for j = 0..horizon: victim v's distribution ``age_v + j`` steps after last seen."""
    victim_pos = np.asarray(victim_pos, dtype=int).reshape(-1, 2)
    n = len(victim_pos)
    out = np.zeros((n, horizon + 1, *obstacles.shape))
    if n == 0:
        return out
    p = np.zeros((n, *obstacles.shape))
    p[np.arange(n), victim_pos[:, 0], victim_pos[:, 1]] = 1.0
    age = np.asarray(victim_age, dtype=int)
    for t in range(int(age.max()) if n else 0):
        stepped = walk_step(p, obstacles, stay)
        p = np.where((t < age)[:, None, None], stepped, p)
    out[:, 0] = p
    for j in range(1, horizon + 1):
        p = walk_step(p, obstacles, stay)
        out[:, j] = p
    return out
