"""The controller interface: given what the robots know at step k, choose every robot's path."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from saropt.world.views import Decision, KnownVictim, MissionView, SupervisorCall

if TYPE_CHECKING:  # pragma: no cover
    from saropt.world.scenario import Scenario

__all__ = ["Controller", "Decision", "KnownVictim", "MissionView", "SupervisorCall"]


class Controller(ABC):
    """Decides every robot's path at each step; one instance per simulation run.

    ``rng`` is the controller's own generator (a child of the run's seed), so
    controllers that draw random numbers stay reproducible and independent of the
    world's draws.
    """

    name: ClassVar[str]
    needs_solver: ClassVar[bool] = False

    def __init__(self, scenario: Scenario, rng: np.random.Generator) -> None:
        self.scenario = scenario
        self.rng = rng

    @abstractmethod
    def decide(self, view: MissionView) -> Decision:
        """The paths for step ``view.step``."""
