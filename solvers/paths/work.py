"""The work the ``paths`` search counts, and the clock it reads.

:class:`Work` holds the counters of every stage (prefixes, pairs, response bounds,
master nodes, master rounds, column-generation LPs; for branch-and-price, pricing labels,
its LPs, the simplex work of those LPs (:func:`lp_work`), branch-and-bound nodes and the
neighbourhood search's work: their sum is the backend's work)
and the opt-in wall clock: the search's :class:`~saropt.solvers.base.SearchContext`,
whose ``out_of_time()`` is never true without ``time_limit_s``.
"""

from __future__ import annotations

from typing import Protocol

__all__ = ["LP_UNIT_NONZEROS", "Clock", "Work", "lp_iterations_within", "lp_work"]

COUNTERS = ("prefixes", "pairs", "response_bounds", "master_nodes", "master_rounds",
            "dual_rounds", "labels", "lp_rounds", "lp_work", "nodes", "lns_work")

#: Nonzeros of an LP's constraint matrix that one simplex iteration counts as one unit.
LP_UNIT_NONZEROS = 1000


def lp_work(iterations: int, nonzeros: int) -> int:
    """The work of ``iterations`` simplex iterations on an LP whose constraint matrix has
    ``nonzeros`` nonzeros: ``ceil(iterations * nonzeros / LP_UNIT_NONZEROS)`` (an
    iteration's pricing and update pass over the matrix, so its cost grows with it)."""
    return -(-int(iterations) * max(int(nonzeros), 1) // LP_UNIT_NONZEROS)


def lp_iterations_within(work: int, nonzeros: int) -> int:
    """The most simplex iterations an LP with ``nonzeros`` nonzeros may run within ``work``
    units of :func:`lp_work` (0 when not even one fits)."""
    return max(int(work), 0) * LP_UNIT_NONZEROS // max(int(nonzeros), 1)


class Clock(Protocol):
    """What the searches read of the opt-in wall clock (a ``SearchContext`` is one)."""

    deadline: float | None

    def out_of_time(self) -> bool: ...

    def time_left(self) -> float: ...


class Work:
    """Work counters and whether the wall clock stopped the search (``timed_out``)."""

    def __init__(self, clock: Clock | None) -> None:
        self.clock = clock
        self.count = dict.fromkeys(COUNTERS, 0)
        self.timed_out = False

    def __getitem__(self, key: str) -> int:
        return self.count[key]

    def __setitem__(self, key: str, value: int) -> None:
        self.count[key] = value

    def total(self) -> int:
        return int(sum(self.count.values()))

    def expired(self) -> bool:
        """Whether the wall clock has run out (remembered in ``timed_out``)."""
        if self.clock is not None and self.clock.out_of_time():
            self.timed_out = True
        return self.timed_out
