"""Reference implementation of the local fuzzy controller with scikit-fuzzy.

A Mamdani system built with ``skfuzzy.control`` from :data:`saropt.fuzzy.rules.RULES`
and a :class:`~saropt.fuzzy.membership.FuzzyConfig`: min for "and", activation by
clipping (min), max aggregation, centroid defuzzification.  The universes are
sampled (:func:`saropt.fuzzy.membership.universe`, trapezoid corners included).
It is slow (about 15 ms per ``compute()``, most of it scikit-fuzzy re-deriving
the rule order) and serves as the ground truth for :mod:`saropt.fuzzy.fast`.
``reference_priority`` reuses one simulation per configuration: not thread-safe.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache

import numpy as np
import skfuzzy as fuzz
from skfuzzy import control as ctrl

from saropt.errors import InternalError
from saropt.fuzzy.membership import INPUTS, FuzzyConfig, default_config, universe
from saropt.fuzzy.rules import RULES

__all__ = ["control_system", "reference_priorities", "reference_priority", "reference_simulation"]


@lru_cache(maxsize=16)
def control_system(config: FuzzyConfig) -> ctrl.ControlSystem:
    """The scikit-fuzzy control system for ``config`` (cached per config)."""
    antecedents = {}
    for name in INPUTS:
        var = ctrl.Antecedent(universe(config, name), name)
        for term, abcd in config.terms(name).items():
            var[term] = fuzz.trapmf(var.universe, list(abcd))
        antecedents[name] = var
    rho = ctrl.Consequent(universe(config, "rho"), "rho", defuzzify_method="centroid")
    for term, abcd in config.terms("rho").items():
        rho[term] = fuzz.trapmf(rho.universe, list(abcd))
    rules = [
        ctrl.Rule(
            antecedents["e_v"][e] & antecedents["h_v"][h] & antecedents["c"][c],
            rho[out],
            label=f"R{m}",
        )
        for m, (e, h, c, out) in enumerate(RULES, start=1)
    ]
    return ctrl.ControlSystem(rules)


def reference_simulation(config: FuzzyConfig | None = None) -> ctrl.ControlSystemSimulation:
    """A fresh simulation of the control system (scikit-fuzzy's default settings)."""
    return ctrl.ControlSystemSimulation(
        control_system(config if config is not None else default_config())
    )


@contextmanager
def _quiet() -> Iterator[None]:
    """Silence scikit-fuzzy 0.5's use of a NumPy API deprecated in NumPy 2 (np.maximum(a, b, out))."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"skfuzzy\.")
        yield


@lru_cache(maxsize=16)
def _simulation(config: FuzzyConfig) -> ctrl.ControlSystemSimulation:
    return reference_simulation(config)


def reference_priority(
    e_v: float, h_v: float, c: float, config: FuzzyConfig | None = None
) -> float:
    """The priority rho of one cell, computed by scikit-fuzzy (inputs clipped to their universes)."""
    sim = _simulation(config if config is not None else default_config())
    sim.input["e_v"] = float(e_v)
    sim.input["h_v"] = float(h_v)
    sim.input["c"] = float(c)
    with _quiet():
        sim.compute()
    if "rho" not in sim.output:  # no rule fired; excluded by FuzzyConfig's coverage check
        raise InternalError(f"no rule fires for e_v={e_v}, h_v={h_v}, c={c}")
    return float(sim.output["rho"])


def reference_priorities(
    e_v: np.ndarray, h_v: np.ndarray, c: np.ndarray, config: FuzzyConfig | None = None
) -> np.ndarray:
    """The priorities of many cells, computed by scikit-fuzzy's array mode (same arithmetic per cell)."""
    arrays = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (e_v, h_v, c)))
    shape = arrays[0].shape
    sim = ctrl.ControlSystemSimulation(
        control_system(config if config is not None else default_config())
    )
    for name, values in zip(INPUTS, arrays):
        sim.input[name] = np.array(values.reshape(-1), dtype=float)
    with _quiet():
        sim.compute()
    return np.asarray(sim.output["rho"], dtype=float).reshape(shape)
