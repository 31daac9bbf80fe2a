"""The local level of the hierarchy: each robot's fuzzy priority map and best path (section 3.1)."""

from __future__ import annotations

import numpy as np

from saropt.controllers.base import MissionView
from saropt.planner.local import best_path
from saropt.planner.params import PlannerParams
from saropt.priority import fuzzy_inputs, priority_on
from saropt.world.scenario import Scenario
from saropt.world.sensor import perception_mask

__all__ = ["LocalPlanners", "planner_params"]


def planner_params(scn: Scenario) -> PlannerParams:
    p = scn.planner
    return PlannerParams(lam=p.lam, c1=p.c1, c2=p.c2, k_paths=p.k_paths, method=p.method)


class LocalPlanners:
    """One fuzzy controller and path planner per robot, on the robot's *local* maps only."""

    def __init__(self, scn: Scenario) -> None:
        self.scn = scn
        self.params = planner_params(scn)
        self.fuzzy = scn.fuzzy

    def propose(self, view: MissionView, robot: int) -> np.ndarray:
        """Robot ``robot``'s best path inside its perception field (eq. 8-10 on its FLC map)."""
        pos = view.positions[robot]
        sensor = view.sensors[robot]
        field = perception_mask(view.shape, (int(pos[0]), int(pos[1])), sensor.radius)
        inputs = fuzzy_inputs(view.shape, pos, sensor, view.local_z[robot],
                              view.local_victims[robot], view.visited[robot],
                              self.fuzzy.e_v_floor)
        rho = priority_on(field, inputs, view.occupancy, self.fuzzy)
        region = field & ~view.occupancy
        path, _ = best_path(rho, ~view.occupancy, region, (int(pos[0]), int(pos[1])), self.params)
        return np.asarray(path, dtype=int).reshape(-1, 2)

    def propose_all(self, view: MissionView) -> tuple[np.ndarray, ...]:
        return tuple(self.propose(view, i) for i in range(view.n_robots))
