"""Sampled universes and membership degrees of the local fuzzy controller's variables.

The terms and trapezoids themselves are scenario configuration
(:mod:`saropt.world.fuzzy_terms`); this module evaluates them.
"""

from __future__ import annotations

import numpy as np

from saropt.world.fuzzy_terms import (
    INPUT_RESOLUTION,
    INPUTS,
    UNIVERSES,
    Corners,
    FuzzyConfig,
    default_config,
    trapezoid,
)

__all__ = [
    "INPUTS",
    "INPUT_RESOLUTION",
    "UNIVERSES",
    "Corners",
    "FuzzyConfig",
    "default_config",
    "memberships",
    "trapezoid",
    "universe",
]


def universe(config: FuzzyConfig, variable: str) -> np.ndarray:
    """The sampled universe of ``variable``: evenly spaced points plus all trapezoid corners."""
    lo, hi = UNIVERSES[variable]
    n = config.rho_resolution if variable == "rho" else INPUT_RESOLUTION
    corners = [v for abcd in config.terms(variable).values() for v in abcd]
    return np.union1d(np.linspace(lo, hi, n), corners)


def memberships(config: FuzzyConfig, variable: str, x: np.ndarray | None = None) -> np.ndarray:
    """Memberships of every term of ``variable`` at ``x`` (default: its universe), shape (terms, len(x))."""
    pts = universe(config, variable) if x is None else np.asarray(x, dtype=float)
    return np.stack([trapezoid(pts, abcd) for abcd in config.terms(variable).values()])
