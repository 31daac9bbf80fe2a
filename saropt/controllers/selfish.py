"""The selfish (decentralised) controller: local fuzzy controllers only, no supervisor."""

from __future__ import annotations

import numpy as np

from saropt.controllers.base import Controller, Decision, MissionView
from saropt.controllers.local_flc import LocalPlanners

__all__ = ["SelfishController"]


class SelfishController(Controller):
    """Each robot follows the best path of its own local controller, re-planned every step."""

    name = "selfish"

    def __init__(self, scenario, rng: np.random.Generator) -> None:
        super().__init__(scenario, rng)
        self.local = LocalPlanners(scenario)

    def decide(self, view: MissionView) -> Decision:
        return Decision(paths=self.local.propose_all(view))
