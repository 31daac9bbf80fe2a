"""The cooperative controller: local fuzzy controllers + supervisory MPC on search conflicts."""

from __future__ import annotations

import numpy as np

from saropt.controllers.base import Decision, MissionView
from saropt.controllers.local_flc import LocalPlanners
from saropt.controllers.supervised import SupervisedController, SupervisorPort

__all__ = ["CooperativeController"]


class CooperativeController(SupervisedController):
    """The paper's hierarchical controller (section 3).

    Every step each robot's local controller proposes a path.  When a search
    conflict exists (``card(E_i & E_j) > tau_int``) and the supervisor is not down
    (``faults.supervisor_down``), the supervisor solves its program from the global
    maps, warm-started with the proposals (truncated to the horizon and repaired
    to feasibility), and its paths replace the proposals.  A failed call leaves the
    proposals in force.  With the supervisor down for the whole run the controller
    behaves exactly as ``selfish``.
    """

    name = "cooperative"

    def __init__(self, scenario, rng: np.random.Generator,
                 supervisor: SupervisorPort | None = None) -> None:
        super().__init__(scenario, rng, supervisor)
        self.local = LocalPlanners(scenario)

    def decide(self, view: MissionView) -> Decision:
        proposals = self.local.propose_all(view)
        if not view.conflict or self.supervisor.is_down(view.step):
            return Decision(paths=proposals)
        paths, call = self.supervisor.plan(view, warm=proposals, fallback=proposals)
        return Decision(paths=paths, supervisor=call)
