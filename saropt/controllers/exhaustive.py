"""The exhaustive (random search) baseline of the paper's case study."""

from __future__ import annotations

import numpy as np

from saropt.controllers.base import Controller, Decision, MissionView
from saropt.world.grid import free_neighbours

__all__ = ["ExhaustiveController"]


class ExhaustiveController(Controller):
    """Random search: every step each robot moves to a uniformly drawn free 8-neighbour.

    Free means inside the grid and not a known obstacle (every neighbour is inside
    the perception field, so known).  With no free neighbour the robot stays.  The
    draws come from the controller's own generator (seeded by the run).
    """

    name = "exhaustive"

    def decide(self, view: MissionView) -> Decision:
        paths = []
        for pos in view.positions:
            cand = free_neighbours(pos, view.occupancy)
            if len(cand) == 0:
                paths.append(pos[None].copy())
            else:
                paths.append(np.vstack([pos, cand[self.rng.integers(len(cand))]]))
        return Decision(paths=tuple(paths))
