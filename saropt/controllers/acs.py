"""The ant-colony (ACS) baseline: node counting after Koenig et al., "Ant robotics".

Koenig, Szymanski and Liu's node counting lets each ant mark the cells it visits
(the pheromone is a visit count, u(s) <- u(s) + 1) and move to the neighbouring
cell with the least pheromone.  As the paper says, saropt's ACS uses the global
scan certainty map C as the pheromone map: scanning is the marking (it raises C
around the robot, eq. 1-4), and the rule is

    move to the free 8-neighbour n of the robot's cell with the smallest C(n),

ties (within 1e-12) broken uniformly at random by the controller's seeded
generator.  Robots decide in index order; a robot avoids a neighbour another robot
has already chosen this step when it has an equally good alternative.  The robot
never stays unless it has no free neighbour (node counting always moves).
"""

from __future__ import annotations

import numpy as np

from saropt.controllers.base import Controller, Decision, MissionView
from saropt.world.grid import free_neighbours

__all__ = ["AntColonyController"]


class AntColonyController(Controller):
    """Node counting on the global certainty map (see the module docstring)."""

    name = "acs"

    def decide(self, view: MissionView) -> Decision:
        certainty = 1.0 - view.global_z
        taken: set[tuple[int, int]] = set()
        paths = []
        for pos in view.positions:
            cand = free_neighbours(pos, view.occupancy)
            if len(cand) == 0:
                paths.append(pos[None].copy())
                continue
            values = certainty[cand[:, 0], cand[:, 1]]
            best = cand[values <= values.min() + 1e-12]
            free_best = [c for c in best if tuple(c) not in taken]
            pool = free_best if free_best else list(best)
            choice = pool[int(self.rng.integers(len(pool)))]
            taken.add((int(choice[0]), int(choice[1])))
            paths.append(np.vstack([pos, choice]))
        return Decision(paths=tuple(paths))
