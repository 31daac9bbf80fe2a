"""The victims' dynamics: random walk (section 2.3) and health, eq. 5-6."""

from __future__ import annotations

import numpy as np

from saropt.world.grid import NEIGHBOURS

__all__ = ["health_step", "neighbour_table", "walk_step"]

_STEPS = tuple(map(tuple, NEIGHBOURS.tolist()))


def health_step(h: np.ndarray, alpha: float, beta: float, gamma: float, critical: float) -> np.ndarray:
    """h(k+1) = max(h + dh, 0) with dh = -alpha if h >= h_crit else beta*h - gamma (eq. 5-6)."""
    h = np.asarray(h, dtype=float)
    dh = np.where(h >= critical, -alpha, beta * h - gamma)  # eq. 5
    return np.maximum(h + dh, 0.0)  # eq. 6


def neighbour_table(obstacles: np.ndarray) -> np.ndarray:
    """``(Lx * Ly, 8)`` int: row ``x * Ly + y`` holds the 8 neighbours of cell (x, y) as flat
    indices, -1 where off the grid or an obstacle (:data:`saropt.world.grid.NEIGHBOURS` order)."""
    lx, ly = obstacles.shape
    free = np.zeros((lx + 2, ly + 2), dtype=bool)
    free[1:-1, 1:-1] = ~obstacles
    ok = np.stack([free[1 + dx:1 + dx + lx, 1 + dy:1 + dy + ly] for dx, dy in _STEPS], axis=-1)
    flat = np.arange(lx * ly).reshape(lx, ly, 1) + (NEIGHBOURS @ np.array([ly, 1]))
    return np.where(ok, flat, -1).reshape(lx * ly, 8)


def walk_step(pos: np.ndarray, alive: np.ndarray, obstacles: np.ndarray, stay: float,
              rng: np.random.Generator, neighbours: np.ndarray | None = None
              ) -> np.ndarray:
    """One step of every living victim's random walk, in victim order.

    A victim stays with probability ``p_s``; otherwise it moves to one of its free
    8-neighbours (inside the grid, no obstacle, no other victim's cell) with equal
    probability ``(1 - p_s) / n_free``; with no free neighbour it stays.  Deceased
    victims (health 0) do not move.  Two draws per victim, living or not, always,
    so the stream does not depend on the outcome.

    ``neighbours``: optionally :func:`neighbour_table` of ``obstacles``, for repeated
    calls on one obstacle map (otherwise the movers' neighbours are computed here).
    """
    pos = np.array(pos, dtype=int)
    nv = len(pos)
    if nv == 0:
        return pos
    draws = rng.random((nv, 2)).tolist()  # the same numbers as nv successive rng.random(2)
    movers = [v for v, (u, _), living in zip(range(nv), draws, np.asarray(alive).tolist())
              if living and u >= stay]
    if not movers:
        return pos
    lx, ly = obstacles.shape
    flat = [x * ly + y for x, y in pos.tolist()]
    if neighbours is None:
        cand = pos[movers][:, None, :] + NEIGHBOURS
        ok = (cand[..., 0] >= 0) & (cand[..., 0] < lx) & (cand[..., 1] >= 0) & (cand[..., 1] < ly)
        ok[ok] = ~obstacles[cand[ok][:, 0], cand[ok][:, 1]]
        rows = np.where(ok, cand[..., 0] * ly + cand[..., 1], -1).tolist()
    else:
        rows = neighbours[[flat[v] for v in movers]].tolist()
    occupied = set(flat)
    occupied.add(-1)  # so that "not in occupied" also drops the blocked neighbours
    discard, add = occupied.discard, occupied.add
    moved: list[int] = []
    # in victim order: a victim that moved frees its cell and takes the new one
    for v, options in zip(movers, rows):
        w = draws[v][1]
        cells = [c for c in options if c not in occupied]
        if cells:
            n = len(cells)
            new = cells[min(int(w * n), n - 1)]
            discard(flat[v])
            add(new)
            flat[v] = new
            moved.append(v)
    if moved:
        pos[moved] = [divmod(flat[v], ly) for v in moved]
    return pos
