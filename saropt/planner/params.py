"""Parameters of the local path planner and the result type it returns.

The priority map ``rho`` is on the scale [0, 100] (the scale of health).  With the
paper's constants (``lam = 0.6, c1 = 2, c2 = 5``) adding the cell at position ``j``
changes the grade by ``5 * 0.6**j * rho - 2``, so for ``rho`` in the tens paths of
several cells beat a single greedy step: the coverage/time trade-off of eq. 10 is
alive.  On a [0, 1] scale every path of three or more cells would grade below
its own first move.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from saropt.errors import InputError

__all__ = ["METHODS", "PathResult", "PlannerParams", "check_inputs"]

METHODS = ("bnb", "yen")


def _is_int(value: object) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


@dataclass(frozen=True)
class PlannerParams:
    """Settings of a robot's local planner.

    - ``lam``: discount factor lambda in [0, 1] of eq. 8;
    - ``c1``, ``c2`` (> 0): weights of travel time and exploration in eq. 10;
    - ``k_paths``: number of Yen shortest simple paths per target cell (``method="yen"``);
    - ``method``: ``"bnb"`` (exact branch-and-bound over all simple paths, default)
      or ``"yen"`` (the paper's k-shortest-paths reference);
    - ``max_length``: optional cap on the number of cells of a path (``None``: no cap
      beyond what the region allows);
    - ``node_budget``: safeguard of the branch-and-bound, the maximum number of
      search nodes it expands before returning its best path so far, flagged as not
      proven optimal (``None``: unlimited).
    """

    lam: float = 0.6
    c1: float = 2.0
    c2: float = 5.0
    k_paths: int = 3
    method: str = "bnb"
    max_length: int | None = None
    node_budget: int | None = 100_000

    def __post_init__(self) -> None:
        for name in ("lam", "c1", "c2"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise InputError(f"PlannerParams.{name} must be a real number, got {value!r}")
            if not math.isfinite(float(value)):
                raise InputError(f"PlannerParams.{name} must be finite, got {value!r}")
        if not 0.0 <= float(self.lam) <= 1.0:
            raise InputError(f"PlannerParams.lam must lie in [0, 1], got {self.lam!r}")
        if float(self.c1) <= 0.0:
            raise InputError(f"PlannerParams.c1 must be > 0 (paper, eq. 10), got {self.c1!r}")
        if float(self.c2) <= 0.0:
            raise InputError(f"PlannerParams.c2 must be > 0 (paper, eq. 10), got {self.c2!r}")
        if not _is_int(self.k_paths) or self.k_paths < 1:
            raise InputError(f"PlannerParams.k_paths must be an integer >= 1, got {self.k_paths!r}")
        if self.method not in METHODS:
            raise InputError(f"PlannerParams.method must be one of {METHODS}, got {self.method!r}")
        if self.max_length is not None and (not _is_int(self.max_length) or self.max_length < 1):
            raise InputError(
                f"PlannerParams.max_length must be None or an integer >= 1 (cells of a path), "
                f"got {self.max_length!r}"
            )
        if self.node_budget is not None and (not _is_int(self.node_budget) or self.node_budget < 1):
            raise InputError(
                f"PlannerParams.node_budget must be None or an integer >= 1, got {self.node_budget!r}"
            )


class PathResult(tuple):
    """``(path, grade)`` of a planner call, unpackable as a pair, with extra attributes.

    - ``path``: ``(l, 2)`` int array, ``p_0`` = the start;
    - ``grade``: its grade g(P) (eq. 10, computed by ``path_grade``);
    - ``proven_optimal``: ``True`` if the path is proven to maximise the grade over all
      simple paths in the region (branch-and-bound finished within its node budget),
      ``False`` if the budget ran out, ``None`` for the Yen reference (optimal only
      among its candidates);
    - ``nodes``: search nodes expanded (B&B) or candidate paths graded (Yen).
    """

    path: np.ndarray
    grade: float
    proven_optimal: bool | None
    nodes: int

    def __new__(
        cls, path: np.ndarray, grade: float, proven_optimal: bool | None, nodes: int
    ) -> PathResult:
        self = super().__new__(cls, (path, grade))
        self.path = path
        self.grade = grade
        self.proven_optimal = proven_optimal
        self.nodes = nodes
        return self

    def __getnewargs__(self) -> tuple:
        return (self.path, self.grade, self.proven_optimal, self.nodes)

    def __repr__(self) -> str:
        return (
            f"PathResult(path={self.path.tolist()}, grade={self.grade!r}, "
            f"proven_optimal={self.proven_optimal!r}, nodes={self.nodes!r})"
        )


def check_inputs(
    rho: np.ndarray, free: np.ndarray, region: np.ndarray, start: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """Validate planner inputs; return ``(rho as float, allowed cells, start)``.

    A path may use the cells that are free and inside the region; the start cell is
    always allowed as ``p_0`` (the robot stands there).
    """
    rho = np.asarray(rho, dtype=float)
    free = np.asarray(free, dtype=bool)
    region = np.asarray(region, dtype=bool)
    if rho.ndim != 2:
        raise InputError(f"rho must be a 2-D (Lx, Ly) array, got shape {rho.shape}")
    if free.shape != rho.shape or region.shape != rho.shape:
        raise InputError(
            f"rho, free and region must have the same shape, got {rho.shape}, "
            f"{free.shape}, {region.shape}"
        )
    if not np.all(np.isfinite(rho)):
        raise InputError("rho must be finite")
    try:
        sx, sy = (int(v) for v in start)
    except (TypeError, ValueError) as exc:
        raise InputError(f"start must be an (x, y) pair of ints, got {start!r}") from exc
    if not (0 <= sx < rho.shape[0] and 0 <= sy < rho.shape[1]):
        raise InputError(f"start {start!r} lies outside the grid of shape {rho.shape}")
    allowed = free & region
    allowed[sx, sy] = True
    return rho, allowed, (sx, sy)
