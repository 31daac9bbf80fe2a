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

    ``supervisor.call_on: always`` calls at every step instead of at conflicts only;
    ``supervisor.call_every: k`` makes a step that would call do so only if the last
    call (failed ones included) was ``k`` or more steps before.  The defaults
    (``conflict``, 1) are the paper's controller.
    """

    name = "cooperative"

    def __init__(self, scenario, rng: np.random.Generator,
                 supervisor: SupervisorPort | None = None) -> None:
        super().__init__(scenario, rng, supervisor)
        self.local = LocalPlanners(scenario)
        self.call_on = scenario.supervisor.call_on
        self.call_every = scenario.supervisor.call_every
        self.last_call: int | None = None

    def calls_at(self, view: MissionView) -> bool:
        """Whether the supervisor is called at ``view.step`` (call_on, call_every, faults)."""
        wanted = view.conflict or self.call_on == "always"
        due = self.last_call is None or view.step - self.last_call >= self.call_every
        return wanted and due and not self.supervisor.is_down(view.step)

    def decide(self, view: MissionView) -> Decision:
        proposals = self.local.propose_all(view)
        if not self.calls_at(view):
            return Decision(paths=proposals)
        self.last_call = view.step
        paths, call = self.supervisor.plan(view, warm=proposals, fallback=proposals)
        return Decision(paths=paths, supervisor=call)
