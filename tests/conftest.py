"""Shared fixtures: small scenarios built in code (not files of the repository)."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest

from saropt.world.grid import NEIGHBOURS
from saropt.world.scenario import parse_scenario


def simple_paths(problem, robot: int) -> list[np.ndarray]:
    """Every simple path of 0..H moves from the robot's start (8-neighbourhood, off obstacles),
    by plain recursion: the brute-force reference of the solver tests."""
    lx, ly = problem.shape
    out: list[np.ndarray] = []

    def grow(path: list[tuple[int, int]]) -> None:
        out.append(np.array(path))
        if len(path) - 1 == problem.horizon:
            return
        x, y = path[-1]
        for dx, dy in NEIGHBOURS.tolist():
            q = (x + dx, y + dy)
            if 0 <= q[0] < lx and 0 <= q[1] < ly and not problem.obstacles[q] and q not in path:
                grow(path + [q])

    grow([tuple(int(v) for v in problem.starts[robot])])
    return out


def small_scenario(**over) -> dict:
    """A small valid scenario as a dict: 12 x 10 grid, 2 robots, a few victims and obstacles."""
    data = {
        "name": "small",
        "seed": 5,
        "steps": 25,
        "grid": {"width": 12, "height": 10},
        "obstacles": {"cells": [[5, 5], [5, 6]], "rectangles": [[8, 1, 8, 3]], "random_count": 4},
        "initial_certainty": {"default": 0.1, "regions": [{"rectangle": [0, 0, 3, 3], "value": 0.6}]},
        "victims": {"placed": [{"position": [2, 7], "health": 25}], "random_count": 3},
        "robots": [
            {"start": [1, 1], "perception_radius": 3, "eta": 0.1},
            {"start": [10, 8], "perception_radius": 2.5, "eta": 0.4},
        ],
        "controller": "selfish",
        "solver": "local",
        "supervisor": {"tau_int": 5, "horizon": 3, "time_limit_s": 0.2},
    }
    data.update(over)
    return data


@pytest.fixture
def small():
    return parse_scenario(small_scenario(), "small")


@pytest.fixture
def expired_clock(monkeypatch):
    """``time.perf_counter`` jumps a day ahead at every read, so an opt-in wall-clock limit has
    run out at its first check: deterministic, whatever the machine's load (pytest keeps
    its own clock)."""
    real = time.perf_counter
    reads = itertools.count()
    monkeypatch.setattr(time, "perf_counter", lambda: real() + 86400.0 * next(reads))
