"""Shared fixtures: small scenarios built in code (not files of the repository)."""

from __future__ import annotations

import pytest

from saropt.world.scenario import parse_scenario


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
