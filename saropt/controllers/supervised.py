"""Controllers that call a supervisory MPC level, and the interface that level offers them."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np

from saropt.controllers.base import Controller
from saropt.world.views import MissionView, SupervisorCall

__all__ = ["SupervisedController", "SupervisorPort"]


class SupervisorPort(Protocol):
    """The supervisory level as a controller sees it (built by :mod:`saropt.registry`)."""

    problem_sink: Callable | None

    def is_down(self, step: int) -> bool:
        """Whether ``faults.supervisor_down`` switches the supervisor off at ``step``."""

    def plan(self, view: MissionView, warm: Sequence[np.ndarray],
             fallback: Sequence[np.ndarray] | None = None
             ) -> tuple[tuple[np.ndarray, ...], SupervisorCall]:
        """The supervisor's paths at ``view`` (or ``fallback`` on a solver failure; None:
        the warm start repaired to feasibility) and the record of the call."""

    def repaired(self, view: MissionView, warm: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
        """``warm`` truncated to the horizon and repaired to feasibility at ``view``."""


class SupervisedController(Controller):
    """A controller that calls the supervisory solver (cooperative, pure MPC)."""

    needs_solver = True

    def __init__(self, scenario, rng: np.random.Generator,
                 supervisor: SupervisorPort | None = None) -> None:
        super().__init__(scenario, rng)
        if supervisor is None:
            raise TypeError(f"controller {self.name!r} needs a supervisor (see saropt.registry.build_controller)")
        self.supervisor = supervisor

    @property
    def problem_sink(self) -> Callable | None:
        """Receives every supervisor problem and its warm start (``--dump-problems``)."""
        return self.supervisor.problem_sink

    @problem_sink.setter
    def problem_sink(self, sink: Callable | None) -> None:
        self.supervisor.problem_sink = sink
