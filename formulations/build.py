"""Building the supervisor's problem from the global maps (section 3.2)."""

from __future__ import annotations

import numpy as np

from saropt.world.views import MissionView
from saropt.formulations.problem import SupervisorProblem
from saropt.fuzzy.membership import UNIVERSES
from saropt.priority import fuzzy_inputs, priority_on
from saropt.world.scenario import Scenario

__all__ = ["build_problem", "reach_mask"]


def reach_mask(shape: tuple[int, int], pos: np.ndarray, horizon: int) -> np.ndarray:
    """Cells within Chebyshev distance ``horizon`` of ``pos`` (where a path can go)."""
    m = np.zeros(shape, dtype=bool)
    x0, y0 = max(pos[0] - horizon, 0), max(pos[1] - horizon, 0)
    m[x0:pos[0] + horizon + 1, y0:pos[1] + horizon + 1] = True
    return m


def build_problem(view: MissionView, scn: Scenario, horizon: int | None = None) -> SupervisorProblem:
    """The SupervisorProblem at ``view.step``: global maps, per-robot priority maps, known victims.

    ``horizon``: H of this call (None: ``scn.horizon``, the fixed horizon).

    Robot i's priority map is its fuzzy controller evaluated on the *global* maps:
    the global certainty C and every victim of the global map V (those robot i has
    visited excluded), within the cells its paths can reach.
    """
    h = scn.horizon if horizon is None else int(horizon)
    sup = scn.supervisor
    shape = view.shape
    prio = np.zeros((view.n_robots, *shape))
    for i in range(view.n_robots):
        pos = view.positions[i]
        inputs = fuzzy_inputs(shape, pos, view.sensors[i], view.global_z, view.global_victims,
                              view.visited[i], scn.fuzzy.e_v_floor)
        prio[i] = priority_on(reach_mask(shape, pos, h), inputs, view.occupancy, scn.fuzzy)
    vic = view.global_victims
    return SupervisorProblem(
        starts=np.array(view.positions),
        radius=np.array([s.radius for s in view.sensors]),
        eta=np.array([s.eta for s in view.sensors]),
        priority=prio,
        z=np.array(view.global_z),
        obstacles=np.array(view.occupancy),
        victim_pos=np.array([v.position for v in vic], dtype=int).reshape(-1, 2),
        victim_age=np.array([view.step - 1 - v.seen_step for v in vic], dtype=int),
        victim_health=np.array([v.health for v in vic], dtype=float),
        horizon=h,
        w1=sup.w1,
        w2=sup.w2,
        lam=scn.planner.lam,
        c1=scn.planner.c1,
        c2=scn.planner.c2,
        rho_max=UNIVERSES["rho"][1],
        normalise=sup.normalise,
        chance_epsilon=sup.chance_epsilon,
        stay_probability=scn.victims.stay_probability,
        step=view.step,
    )
