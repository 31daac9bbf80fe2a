"""The pure MPC baseline: the supervisory program every step, no local controllers."""

from __future__ import annotations

import numpy as np

from saropt.controllers.base import Decision, MissionView
from saropt.controllers.supervised import SupervisedController, SupervisorPort
from saropt.errors import InputError

__all__ = ["PureMpcController"]


class PureMpcController(SupervisedController):
    """Solves the supervisor's program at every step (section 4.1, "Pure MPC controller").

    The warm start is the previous step's solution shifted by one step (its first
    cell dropped; a robot whose shifted path is empty starts from staying put), as
    is common in MPC.  A failed solve keeps the shifted previous solution (repaired
    to feasibility).  ``faults.supervisor_down`` windows also apply: the robots
    then follow the shifted previous solution, or stay.
    """

    name = "pure_mpc"

    def __init__(self, scenario, rng: np.random.Generator,
                 supervisor: SupervisorPort | None = None) -> None:
        super().__init__(scenario, rng, supervisor)
        if scenario.supervisor.horizon == "local":
            raise InputError("supervisor.horizon: 'local' is the longest local path; controller "
                             "pure_mpc has no local paths (give a number of moves)")
        self.previous: tuple[np.ndarray, ...] | None = None

    def _shifted(self, view: MissionView) -> tuple[np.ndarray, ...]:
        out = []
        for i, pos in enumerate(view.positions):
            prev = None if self.previous is None else self.previous[i]
            if prev is not None and len(prev) > 1 and tuple(prev[1]) == tuple(pos):
                out.append(np.asarray(prev[1:], dtype=int))
            else:
                out.append(np.asarray(pos, dtype=int).reshape(1, 2))
        return tuple(out)

    def decide(self, view: MissionView) -> Decision:
        warm = self._shifted(view)
        if self.supervisor.is_down(view.step):
            self.previous = self.supervisor.repaired(view, warm)
            return Decision(paths=self.previous)
        paths, call = self.supervisor.plan(view, warm=warm)
        self.previous = paths
        return Decision(paths=paths, supervisor=call)
