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


def _place_obstacles(obst: np.ndarray, count: int, reserved: np.ndarray,
                     rng: np.random.Generator) -> np.ndarray:
    """Add ``count`` obstacles at random cells, never splitting the free cells into more parts."""
    obst = obst.copy()
    if count == 0:
        return obst
    base = _components(~obst)
    candidates = np.flatnonzero(~obst.ravel() & ~reserved.ravel())
    order = rng.permutation(candidates)
    placed = 0
    for flat in order:
        x, y = np.unravel_index(flat, obst.shape)
        obst[x, y] = True
        # a new obstacle can only split the free area locally: check the 3x3 ring first
        ring = ~obst[max(x - 1, 0):x + 2, max(y - 1, 0):y + 2]
        if _components(ring) > 1 and _components(~obst) > base:
            obst[x, y] = False
            continue
        placed += 1
        if placed == count:
            return obst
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
