"""The fuzzy controller's terms and trapezoidal membership functions as scenario configuration.

The paper's figure of the membership functions is lost, so saropt chooses its own
(see :class:`FuzzyConfig` for the defaults and why).  Universes:

=========  ==========  ====================================================
variable   universe    meaning
=========  ==========  ====================================================
``e_v``    [0, 1]      probability that a victim is in the cell
``h_v``    [0, 100]    health state of the potential victim
``c``      [0, 1]      scan certainty of the cell
``rho``    [0, 100]    search priority (output)
=========  ==========  ====================================================

The priority scale is [0, 100] on purpose, not [0, 1]: a path grows by one cell
at position j iff ``c2 * lambda**j * rho > c1``, and with the paper's
``c1 = 2, c2 = 5, lambda = 0.6`` a [0, 1] priority would make every path of three
or more cells worse than its own first move (docs/deviations.md).

Each term is a trapezoid ``[a, b, c, d]``: membership rises linearly from 0 at
``a`` to 1 at ``b``, stays 1 until ``c`` and falls to 0 at ``d``.  ``a == b`` (or
``c == d``) is a shoulder and is allowed only at the lower (upper) end of the
universe: a vertical edge inside the universe cannot be represented on the
sampled universes that scikit-fuzzy works with.
"""

from __future__ import annotations

import itertools
from functools import lru_cache
from typing import Annotated, Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationInfo, field_validator


__all__ = [
    "C_TERMS",
    "E_V_TERMS",
    "H_V_TERMS",
    "RHO_TERMS",
    "TERMS",
    "INPUTS",
    "INPUT_RESOLUTION",
    "UNIVERSES",
    "Corners",
    "FuzzyConfig",
    "default_config",
    "trapezoid",
]

Corners = tuple[float, float, float, float]
_StrictFloat = Annotated[float, Strict()]
StrictCorners = tuple[_StrictFloat, _StrictFloat, _StrictFloat, _StrictFloat]
"""Corners as read from a file: numbers only (a boolean is not a corner)."""

E_V_TERMS: tuple[str, ...] = ("low", "medium", "high")
"""Terms of ``e_v``, the probability that a victim is in the cell."""

H_V_TERMS: tuple[str, ...] = ("critical", "medium", "stable")
"""Terms of ``h_v``, the health state of the potential victim."""

C_TERMS: tuple[str, ...] = ("unknown", "partial", "known")
"""Terms of ``c``, the scan certainty of the cell."""

RHO_TERMS: tuple[str, ...] = ("very_low", "low", "medium", "high", "very_high")
"""Terms of the output ``rho``, the search priority of the cell."""

TERMS: dict[str, tuple[str, ...]] = {
    "e_v": E_V_TERMS,
    "h_v": H_V_TERMS,
    "c": C_TERMS,
    "rho": RHO_TERMS,
}
"""Term names per variable, in increasing order of the variable."""


UNIVERSES: dict[str, tuple[float, float]] = {
    "e_v": (0.0, 1.0),
    "h_v": (0.0, 100.0),
    "c": (0.0, 1.0),
    "rho": (0.0, 100.0),
}
"""The universe ``(low, high)`` of every fuzzy variable."""

INPUTS: tuple[str, ...] = ("e_v", "h_v", "c")
"""The input variables, in the order of the rule tuples."""

INPUT_RESOLUTION = 101
"""Evenly spaced points of the sampled input universes (the corners are added)."""


def _default_e_v() -> dict[str, Corners]:
    return {
        "low": (0.0, 0.0, 0.001, 0.003),
        "medium": (0.001, 0.003, 0.006, 0.015),
        "high": (0.006, 0.015, 1.0, 1.0),
    }


def _default_h_v() -> dict[str, Corners]:
    return {
        "critical": (0.0, 0.0, 20.0, 40.0),
        "medium": (20.0, 40.0, 60.0, 80.0),
        "stable": (60.0, 80.0, 100.0, 100.0),
    }


def _default_c() -> dict[str, Corners]:
    return {
        "unknown": (0.0, 0.0, 0.2, 0.45),
        "partial": (0.2, 0.45, 0.55, 0.8),
        "known": (0.55, 0.8, 1.0, 1.0),
    }


def _default_rho() -> dict[str, Corners]:
    return {
        "very_low": (0.0, 0.0, 5.0, 20.0),
        "low": (5.0, 20.0, 30.0, 45.0),
        "medium": (30.0, 45.0, 55.0, 70.0),
        "high": (55.0, 70.0, 80.0, 95.0),
        "very_high": (80.0, 95.0, 100.0, 100.0),
    }


def trapezoid(x: np.ndarray | float, corners: Corners) -> np.ndarray:
    """Membership of ``x`` in the trapezoid ``corners = (a, b, c, d)``."""
    a, b, c, d = (float(v) for v in corners)
    x = np.asarray(x, dtype=float)
    y = np.zeros_like(x)
    rising = (x > a) & (x < b)
    falling = (x > c) & (x < d)
    y[(x >= b) & (x <= c)] = 1.0
    if b > a:
        y[rising] = (x[rising] - a) / (b - a)
    if d > c:
        y[falling] = (d - x[falling]) / (d - c)
    return y


def _first_uncovered(lo: float, hi: float, terms: dict[str, Corners]) -> float | None:
    """A point of [lo, hi] where every term has zero membership, or None.

    Memberships are linear between consecutive corners, so a term that is positive
    anywhere inside such an interval is positive at its midpoint and everywhere
    inside it: testing the breakpoints and the midpoints is exact.
    """
    points = sorted({lo, hi, *(v for abcd in terms.values() for v in abcd)})
    points = [p for p in points if lo <= p <= hi]
    probes = points + [0.5 * (p + q) for p, q in itertools.pairwise(points)]
    probe = np.asarray(probes, dtype=float)
    best = np.max([trapezoid(probe, abcd) for abcd in terms.values()], axis=0)
    bad = probe[best <= 0.0]
    return float(bad[0]) if bad.size else None


class FuzzyConfig(BaseModel):
    """Membership functions and discretisation of the local fuzzy controller.

    Each of ``e_v``, ``h_v``, ``c`` and ``rho`` maps every term of the variable
    (see :mod:`saropt.fuzzy.rules`) to trapezoid corners ``[a, b, c, d]`` with
    ``a <= b <= c <= d`` inside the variable's universe.  Defaults:

    ``e_v`` in [0, 1] (probability of a victim in the cell)
        low ``[0, 0, 0.001, 0.003]``, medium ``[0.001, 0.003, 0.006, 0.015]``,
        high ``[0.006, 0.015, 1, 1]``.  A perceived victim at distance ``r`` from a
        robot with sensor parameter ``eta`` has ``e_v = (1 - eta) * exp(-r)``
        (eq. 3's proximal factor; ``eta`` near 0 is the accurate sensor), which
        spans three decades over a perception field: for ``eta = 0.1`` it is 0.9
        at ``r = 0``, 0.045 at ``r = 3``, 0.0165 at ``r = 4`` (all high), 0.006 at
        ``r = 5`` (medium) and 0.0022 at ``r = 6`` (medium 0.6, low 0.4); for
        ``eta = 0.3``, 0.0128 at ``r = 4`` (high 0.76).  The terms are therefore
        set on that compressed scale: a victim perceived within about four cells
        is "high", one at the edge of a large field "medium", and the floor
        ``e_v_floor = 0.0005`` (no victim perceived) purely "low".  With linear
        terms over [0, 1] every victim more than two cells away would be "low",
        and by Table 2 a critical victim in a known area would then rank with an
        empty unexplored cell (rules 5 and 8 both give "low").
    ``h_v`` in [0, 100] (health; 100 where no victim is perceived)
        critical ``[0, 0, 20, 40]``, medium ``[20, 40, 60, 80]``,
        stable ``[60, 80, 100, 100]``; the critical/medium crossover is at the
        paper's ``h_crit = 30``.
    ``c`` in [0, 1] (scan certainty)
        unknown ``[0, 0, 0.2, 0.45]``, partial ``[0.2, 0.45, 0.55, 0.8]``,
        known ``[0.55, 0.8, 1, 1]``.
    ``rho`` in [0, 100] (priority, output)
        very_low ``[0, 0, 5, 20]``, low ``[5, 20, 30, 45]``,
        medium ``[30, 45, 55, 70]``, high ``[55, 70, 80, 95]``,
        very_high ``[80, 95, 100, 100]``: five evenly spaced trapezoids.

    The input terms cover their universes (every input value has a term with
    positive membership, checked on validation); since Table 2 holds all 27 input
    combinations, at least one rule always fires and the priority is always
    defined.  With these defaults a term core gives the centroid of its rule's
    consequent (very_low 7, low 25, medium 50, high 75, very_high 93), so the
    priority ranges over [7, 93]; a victim-free stable cell scores 7 once known and
    25 while unknown.  Max aggregation makes the priority non-monotone where two
    adjacent input terms share a shoulder consequent (very_low or very_high): it
    bulges by up to 1.27 in their overlap (e.g. 8.27 for a victim-free cell at
    ``c = 0.675``).  ``rho_resolution`` is the number of evenly spaced points of the
    discretised output universe (the corners are added to it), ``e_v_floor`` the
    ``e_v`` of a cell where no victim is perceived.

    The model is frozen and hashable (by value), so it can key caches; do not
    mutate its dicts in place.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    e_v: dict[str, StrictCorners] = Field(
        default_factory=_default_e_v, description="terms low, medium, high of e_v in [0, 1], the "
        "probability of a victim in the cell: trapezoid corners [a, b, c, d]")
    h_v: dict[str, StrictCorners] = Field(
        default_factory=_default_h_v, description="terms critical, medium, stable of h_v in "
        "[0, 100], the health of the potential victim: trapezoid corners [a, b, c, d]")
    c: dict[str, StrictCorners] = Field(
        default_factory=_default_c, description="terms unknown, partial, known of c in [0, 1], "
        "the scan certainty of the cell: trapezoid corners [a, b, c, d]")
    rho: dict[str, StrictCorners] = Field(
        default_factory=_default_rho, description="terms very_low, low, medium, high, very_high "
        "of the output priority rho in [0, 100]: trapezoid corners [a, b, c, d]")
    rho_resolution: int = Field(default=201, ge=2, le=100_001, strict=True,
                                description="points of the discretised output universe")
    e_v_floor: float = Field(default=0.0005, ge=0.0, le=1.0, strict=True,
                             description="e_v of a cell where no victim is perceived")

    @field_validator("e_v", "h_v", "c", "rho")
    @classmethod
    def _check_terms(cls, value: dict[str, Corners], info: ValidationInfo) -> dict[str, Corners]:
        name = info.field_name
        assert name is not None
        expected = TERMS[name]
        if set(value) != set(expected):
            raise ValueError(f"{name}: terms must be exactly {list(expected)}, got {sorted(value)}")
        lo, hi = UNIVERSES[name]
        for term, (a, b, c, d) in value.items():
            if not all(np.isfinite(v) for v in (a, b, c, d)):
                raise ValueError(f"{name}.{term}: corners must be finite")
            if not a <= b <= c <= d:
                raise ValueError(f"{name}.{term}: need a <= b <= c <= d, got {[a, b, c, d]}")
            if a < lo or d > hi:
                raise ValueError(
                    f"{name}.{term}: corners {[a, b, c, d]} leave the universe [{lo}, {hi}]"
                )
            if a == d:
                raise ValueError(f"{name}.{term}: empty support {[a, b, c, d]}")
            if (a == b and a > lo) or (c == d and d < hi):
                raise ValueError(
                    f"{name}.{term}: vertical edge inside the universe {[a, b, c, d]}; "
                    "only shoulders at the universe bounds may have a == b or c == d"
                )
        if name != "rho":
            hole = _first_uncovered(lo, hi, value)
            if hole is not None:
                raise ValueError(f"{name}: no term has positive membership at {hole}")
        return {term: tuple(float(v) for v in value[term]) for term in expected}

    def cache_key(self) -> tuple[Any, ...]:
        """A hashable summary of the whole configuration (equal configs, equal keys)."""
        return (
            tuple(tuple(getattr(self, n).items()) for n in TERMS),
            self.rho_resolution,
            self.e_v_floor,
        )

    def __hash__(self) -> int:
        return hash(self.cache_key())

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FuzzyConfig):
            return NotImplemented
        return self.cache_key() == other.cache_key()

    def terms(self, variable: str) -> dict[str, Corners]:
        """The trapezoids of ``variable`` ("e_v", "h_v", "c" or "rho"), in term order."""
        if variable not in TERMS:
            raise KeyError(variable)
        return dict(getattr(self, variable))


@lru_cache(maxsize=1)
def default_config() -> FuzzyConfig:
    """The default configuration (built once)."""
    return FuzzyConfig()
