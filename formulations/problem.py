"""The supervisor's problem at one step, as plain data (no simulator objects)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from saropt.errors import InputError

__all__ = ["SupervisorProblem"]

_ARRAYS = (
    "starts",
    "radius",
    "eta",
    "priority",
    "z",
    "obstacles",
    "victim_pos",
    "victim_age",
    "victim_health",
)
_SCALARS = (
    "horizon",
    "w1",
    "w2",
    "lam",
    "c1",
    "c2",
    "rho_max",
    "normalise",
    "chance_epsilon",
    "stay_probability",
    "step",
)


@dataclass(frozen=True, eq=False)
class SupervisorProblem:
    """Everything a supervisory program needs at step ``step``.

    Arrays (N robots, grid ``Lx x Ly``, V known victims):

    - ``starts`` ``(N, 2)`` int: the robots' current cells (p_0 of every path);
    - ``radius``, ``eta`` ``(N,)``: the robots' sensors (eq. 3);
    - ``priority`` ``(N, Lx, Ly)``: each robot's priority map rho (fuzzy controller);
    - ``z`` ``(Lx, Ly)``: the global scan uncertainty ``1 - C``;
    - ``obstacles`` ``(Lx, Ly)`` bool: the known obstacles (occupancy map W);
    - ``victim_pos`` ``(V, 2)`` int, ``victim_age`` ``(V,)`` int (steps since last
      seen), ``victim_health`` ``(V,)``: the global victim map V.

    Scalars: ``horizon`` H (a path has at most H moves, H + 1 cells), the weights
    ``w1, w2`` of J, the grade constants ``lam, c1, c2``, ``rho_max`` (the top of the
    priority scale, used by the normalisation), ``normalise``, ``chance_epsilon``
    (None: hard victim exclusivity), the victims' ``stay_probability`` (for the
    chance version), and the simulation ``step``.
    """

    starts: np.ndarray
    radius: np.ndarray
    eta: np.ndarray
    priority: np.ndarray
    z: np.ndarray
    obstacles: np.ndarray
    victim_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=int))
    victim_age: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    victim_health: np.ndarray = field(default_factory=lambda: np.zeros(0))
    horizon: int = 6
    w1: float = 1.0
    w2: float = 0.05
    lam: float = 0.6
    c1: float = 2.0
    c2: float = 5.0
    rho_max: float = 100.0
    normalise: bool = True
    chance_epsilon: float | None = None
    stay_probability: float = 0.6
    step: int = 0

    def __post_init__(self) -> None:
        conv = {
            "starts": int,
            "radius": float,
            "eta": float,
            "priority": float,
            "z": float,
            "obstacles": bool,
            "victim_pos": int,
            "victim_age": int,
            "victim_health": float,
        }
        for name, dt in conv.items():
            arr = np.array(getattr(self, name), dtype=dt)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "starts", self.starts.reshape(-1, 2))
        object.__setattr__(self, "victim_pos", self.victim_pos.reshape(-1, 2))
        n = len(self.starts)
        if self.radius.shape != (n,) or self.eta.shape != (n,):
            raise InputError("radius and eta need one entry per robot")
        if self.priority.shape != (n, *self.z.shape) or self.obstacles.shape != self.z.shape:
            raise InputError("priority must be (N, Lx, Ly) and obstacles (Lx, Ly)")
        if self.horizon < 1:
            raise InputError("horizon must be at least 1")

    @property
    def n_robots(self) -> int:
        return len(self.starts)

    @property
    def shape(self) -> tuple[int, int]:
        return self.z.shape  # type: ignore[return-value]

    @property
    def n_victims(self) -> int:
        return len(self.victim_pos)

    def save(self, path: str | Path, warm_start=None) -> None:
        """Write the problem (and optionally a warm start) to one ``.npz`` file."""
        meta = {k: getattr(self, k) for k in _SCALARS}
        meta["normalise"] = bool(meta["normalise"])
        warm = {}
        if warm_start is not None:
            warm = {f"warm_{i}": np.asarray(p, dtype=int).reshape(-1, 2)
                    for i, p in enumerate(warm_start)}
        np.savez_compressed(
            path,
            meta=np.array(json.dumps(meta)),
            **{k: getattr(self, k) for k in _ARRAYS},
            **warm,
        )

    @staticmethod
    def load_warm_start(path: str | Path) -> list[np.ndarray] | None:
        """The warm start stored beside a problem by :meth:`save`, or None."""
        with np.load(path, allow_pickle=False) as data:
            keys = sorted((k for k in data.files if k.startswith("warm_")),
                          key=lambda k: int(k.split("_")[1]))
            return [data[k] for k in keys] if keys else None

    @classmethod
    def load(cls, path: str | Path) -> SupervisorProblem:
        """Read a problem written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {k: data[k] for k in _ARRAYS}
        return cls(**arrays, **meta)
