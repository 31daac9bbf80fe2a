"""The initial world of a scenario: obstacles, victims, initial certainty (seeded)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from saropt.errors import InputError
from saropt.world.scenario import Scenario, fixed_obstacle_cells

__all__ = ["Layout", "build_layout", "initial_uncertainty"]

_EIGHT = np.ones((3, 3), dtype=int)


@dataclass(frozen=True)
class Layout:
    """Obstacles ``(Lx, Ly)`` bool, victims' start cells ``(V, 2)`` and health ``(V,)``, z0."""

    obstacles: np.ndarray
    victim_pos: np.ndarray
    victim_health: np.ndarray
    z0: np.ndarray


def initial_uncertainty(scn: Scenario) -> np.ndarray:
    """z0 = 1 - c(x, y, 0): the default certainty, then each region in file order."""
    c = np.full((scn.grid.width, scn.grid.height), scn.initial_certainty.default, dtype=float)
    for reg in scn.initial_certainty.regions:
        x0, y0, x1, y1 = reg.rectangle
        c[x0:x1 + 1, y0:y1 + 1] = reg.value
    return 1.0 - c


def _components(free: np.ndarray) -> int:
    return int(ndimage.label(free, structure=_EIGHT)[1])


def _ring_table() -> bytes:
    """Connected parts (8-neighbourhood) among a cell's free neighbours, for each of the 256
    neighbour masks (bit order of :data:`_RING`), the cell itself blocked."""
    out = bytearray(256)
    for mask in range(256):
        ring = np.zeros((3, 3), dtype=bool)
        for bit, (dx, dy) in enumerate(_RING):
            ring[1 + dx, 1 + dy] = bool(mask >> bit & 1)
        out[mask] = _components(ring)
    return bytes(out)


_RING = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))
_RING_PARTS = _ring_table()


def _parts_after_blocking(free: np.ndarray, x: int, y: int) -> int:
    """Distinct connected parts of the free cells (8-neighbourhood) that touch cell (x, y) once it
    is blocked; ``free`` is padded by one blocked cell on every side, (x, y) in padded indices.

    Labels a window around the cell, growing it until the answer is certain: parts that
    meet inside the window are connected, and a part that does not reach the window's
    edge is a whole component; at worst the window is the whole grid.
    """
    nx, ny = free.shape
    r = 4
    while True:
        x0, x1, y0, y1 = max(x - r, 0), min(x + r + 1, nx), max(y - r, 0), min(y + r + 1, ny)
        win = free[x0:x1, y0:y1].astype(bool)
        lab, _ = ndimage.label(win, structure=_EIGHT)
        cx, cy = x - x0, y - y0
        near = {int(v) for v in lab[max(cx - 1, 0):cx + 2, max(cy - 1, 0):cy + 2].ravel() if v}
        if len(near) <= 1:
            return len(near)
        whole = x0 == 0 and y0 == 0 and x1 == nx and y1 == ny
        if whole:
            return len(near)
        edge: set[int] = set()
        if x0 > 0:
            edge.update(np.unique(lab[0]).tolist())
        if x1 < nx:
            edge.update(np.unique(lab[-1]).tolist())
        if y0 > 0:
            edge.update(np.unique(lab[:, 0]).tolist())
        if y1 < ny:
            edge.update(np.unique(lab[:, -1]).tolist())
        if len(near & edge) <= 1:
            return len(near)
        r *= 4


def _place_obstacles(obst: np.ndarray, count: int, reserved: np.ndarray,
                     rng: np.random.Generator) -> np.ndarray:
    """Add ``count`` obstacles at random cells, never splitting the free cells into more parts.

    The candidates are tried in one random order; a candidate is kept unless blocking
    it leaves more connected parts of free cells than there were at the start.  The
    cost is linear in the grid: a candidate whose free neighbours stay connected
    within its 3 x 3 ring (a table look-up) needs nothing more; otherwise the parts
    it touches are counted in a window around it (:func:`_parts_after_blocking`),
    which grows only while the answer is uncertain.
    """
    obst = obst.copy()
    if count == 0:
        return obst
    base = current = _components(~obst)
    candidates = np.flatnonzero(~obst.ravel() & ~reserved.ravel())
    order = rng.permutation(candidates)
    lx, ly = obst.shape
    w = ly + 2
    padded = np.zeros((lx + 2, ly + 2), dtype=np.uint8)
    padded[1:-1, 1:-1] = ~obst
    flat = bytearray(padded.tobytes())
    view = np.frombuffer(flat, dtype=np.uint8).reshape(lx + 2, ly + 2)  # shares ``flat``
    offsets = [dx * w + dy for dx, dy in _RING]
    o0, o1, o2, o3, o4, o5, o6, o7 = offsets
    table = _RING_PARTS
    placed = 0
    for cell in order.tolist():
        x, y = divmod(cell, ly)
        i = (x + 1) * w + y + 1
        parts = table[flat[i + o0] | flat[i + o1] << 1 | flat[i + o2] << 2 | flat[i + o3] << 3
                      | flat[i + o4] << 4 | flat[i + o5] << 5 | flat[i + o6] << 6 | flat[i + o7] << 7]
        flat[i] = 0
        if parts == 0:  # an isolated free cell: blocking it removes a component
            new = current - 1
        elif parts == 1:
            new = current
        else:
            new = current + _parts_after_blocking(view, x + 1, y + 1) - 1
        if new > base:
            flat[i] = 1
            continue
        current = new
        placed += 1
        if placed == count:
            return view[1:-1, 1:-1] == 0
    raise InputError(f"obstacles.random_count: only {placed} of {count} random obstacles can be "
                     "placed while keeping every free cell reachable")


def build_layout(scn: Scenario, rng: np.random.Generator) -> Layout:
    """Obstacles, victims and z0 of ``scn``; random parts drawn from ``rng``."""
    shape = (scn.grid.width, scn.grid.height)
    obst = np.zeros(shape, dtype=bool)
    for c in fixed_obstacle_cells(scn):
        obst[c] = True
    reserved = np.zeros(shape, dtype=bool)
    for r in scn.robots:
        reserved[tuple(r.start)] = True
    placed = [tuple(v.position) for v in scn.victims.placed]
    for c in placed:
        reserved[c] = True
    obst = _place_obstacles(obst, scn.obstacles.random_count, reserved, rng)

    free = np.flatnonzero(~obst.ravel() & ~reserved.ravel())
    n_rand = scn.victims.random_count
    if n_rand > len(free):
        raise InputError(f"victims.random_count: {n_rand} random victims do not fit in "
                         f"{len(free)} free cells")
    picks = rng.choice(free, size=n_rand, replace=False) if n_rand else np.zeros(0, dtype=int)
    rand_pos = np.column_stack(np.unravel_index(picks, shape)) if n_rand else np.zeros((0, 2), int)
    lo, hi = scn.victims.random_health
    rand_h = rng.uniform(lo, hi, size=n_rand)
    pos = np.vstack([np.array(placed, dtype=int).reshape(-1, 2), rand_pos.astype(int)])
    health = np.concatenate([[v.health for v in scn.victims.placed], rand_h]).astype(float)
    return Layout(obstacles=obst, victim_pos=pos, victim_health=health,
                  z0=initial_uncertainty(scn))
