"""The anytime trace of the tangent-cut MILP: the library's incumbents and dual bound as it reports them.

A :class:`RoundTracer` is what a :class:`~saropt.solvers.tangent_milp.MilpEngine`
hands its library's callbacks (HiGHS: ``cbMipImprovingSolution`` and
``cbMipInterrupt``; SCIP: an event handler on ``BESTSOLFOUND`` and ``NODESOLVED``).
It only observes: nothing it sees changes the search or the result.  Each entry it
writes through ``ctx.progress`` (the result's ``info["trace"]``, the same form as
every anytime backend's) holds

- ``value``: the largest exact J (the evaluator's) of the start and of every
  incumbent the library has reported so far (the tangents' error can make the library
  rank an earlier incumbent below its final one; the tracer keeps the best by exact J,
  :attr:`RoundTracer.best`, and the backend returns it, so the trace's last value is
  the returned J);
- ``bound``: the smallest dual bound reported so far plus the model's truncation
  error, a valid upper bound on the optimum of J (None before the first one);
- ``work``: the nodes of the finished rounds plus the library's node count.

An entry is written when the value rises or the bound falls (by more than
:data:`RESOLUTION` relative), not at every callback; with ``record=False`` nothing is
written and the tracer only keeps the best incumbent.  An exception raised inside a
callback is kept and raised again by :meth:`RoundTracer.check` once the library
returns (a bug propagates; the library never sees it).
"""

from __future__ import annotations

import numpy as np
from saropt.formulations.evaluator import evaluate
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.time_expanded import TimeExpandedModel
from saropt.solvers.base import SearchContext

__all__ = ["RESOLUTION", "RoundTracer"]

RESOLUTION = 1e-9
"""The relative change of value or bound that makes a new trace entry."""


class RoundTracer:
    """The trace of one solve's library runs (see the module docstring)."""

    def __init__(self, problem: SupervisorProblem, model: TimeExpandedModel,
                 ctx: SearchContext, value: float, record: bool = True) -> None:
        self.problem, self.model, self.ctx, self.record = problem, model, ctx, record
        self.value = float(value)
        self.best: tuple[np.ndarray, ...] | None = None
        """The library's incumbent of largest exact J above the start's (None: none)."""
        self.bound = np.inf
        self.stage = "start"
        self.nodes_before = 0
        self.nodes = 0
        self.error: BaseException | None = None

    def start_round(self, rnd: int, nodes_before: int) -> None:
        """The library's run of round ``rnd`` starts after ``nodes_before`` nodes."""
        self.stage, self.nodes_before, self.nodes = f"round {rnd}", int(nodes_before), 0

    def mark(self, stage: str, value: float, bound: float, work: int) -> None:
        """An entry from the driver (start, LP bound, end of a round): its exact J and bound."""
        self.value = max(self.value, float(value))
        self.bound = min(self.bound, float(bound))
        self._emit(stage, int(work))

    def solution(self, y: np.ndarray) -> None:
        """The library found a new incumbent with binaries ``y`` (rounded to 0 / 1 here)."""
        try:
            paths = tuple(self.model.decode(np.round(np.asarray(y, dtype=float))))
            ev = evaluate(self.problem, paths)
            if ev.feasible and ev.objective > self.value + RESOLUTION * max(1.0, abs(self.value)):
                self.value, self.best = float(ev.objective), paths
                self._emit(self.stage, self.nodes_before + self.nodes)
        except BaseException as exc:  # noqa: BLE001 - raised again by check()
            self.error = self.error or exc

    def dual(self, upper: float, nodes: int) -> None:
        """The library's dual bound, as an upper bound on J_model (+inf: none), after ``nodes``."""
        try:
            self.nodes = max(self.nodes, int(nodes))
            bound = float(upper) + self.model.truncation_error
            if np.isfinite(bound) and bound < self.bound - RESOLUTION * max(1.0, abs(bound)):
                self.bound = bound
                self._emit(self.stage, self.nodes_before + self.nodes)
        except BaseException as exc:  # noqa: BLE001 - raised again by check()
            self.error = self.error or exc

    def check(self) -> None:
        """Raise the first exception a callback met (then forget it)."""
        if self.error is not None:
            exc, self.error = self.error, None
            raise exc

    def _emit(self, stage: str, work: int) -> None:
        if self.record:
            self.ctx.progress(stage, self.value, self.bound if np.isfinite(self.bound) else None,
                              work)
