"""Benchmarking measures of the optimisation literature: performance profiles, shifted geometric means.

- Performance profile (Dolan & More, Math. Program. 91, 2002): with t[s, p] the time of
  solver s on problem p (inf where s did not solve p), the ratio r[s, p] = t[s, p] /
  min_s t[s, p] and rho_s(tau) = |{p : r[s, p] <= tau}| / n_problems, the share of the
  problems that s solves within a factor tau of the fastest solver.  A problem no solver
  solves has r = inf for every solver.
- Shifted geometric mean: exp(mean(log(t + shift))) - shift, which damps the weight of
  the very short times (the shift is a number of seconds, stated with the result).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from saropt.errors import InputError

__all__ = ["TIME_FLOOR_S", "charge_failures", "performance_profile", "performance_ratios",
           "shifted_geometric_mean"]

TIME_FLOOR_S = 1e-6
"""Times below this are raised to it before ratios are taken (a zero time has no ratio)."""


def performance_ratios(times: Mapping[str, Sequence[float]]) -> dict[str, np.ndarray]:
    """r[s, p] = t[s, p] / min over the solvers of t[., p]; inf where s did not solve p."""
    names = list(times)
    t = np.array([np.asarray(times[s], dtype=float) for s in names], ndmin=2)
    if t.size and np.any(np.isnan(t) | (t < 0)):
        raise InputError("times must be non-negative numbers or inf")
    t = np.maximum(t, TIME_FLOOR_S)
    best = t.min(axis=0) if t.size else t
    with np.errstate(invalid="ignore"):
        r = np.where(np.isfinite(t), t / best, np.inf)
    return {s: r[k] for k, s in enumerate(names)}


def performance_profile(times: Mapping[str, Sequence[float]]
                        ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(taus, rho): rho[s][k] = share of the problems with r[s, p] <= taus[k].

    ``taus`` are the finite ratios that occur (with 1), sorted: rho_s is a right-continuous
    step function that changes only there.
    """
    ratios = performance_ratios(times)
    finite = np.concatenate([r[np.isfinite(r)] for r in ratios.values()] + [np.ones(1)])
    taus = np.unique(finite)
    rho = {s: (np.searchsorted(np.sort(r), taus, side="right") / max(len(r), 1))
           for s, r in ratios.items()}
    return taus, rho


def shifted_geometric_mean(values: Sequence[float], shift: float = 1.0) -> float:
    """exp(mean(log(v + shift))) - shift over ``values`` (non-negative, finite); shift > 0."""
    v = np.asarray(values, dtype=float)
    if shift <= 0 or v.size == 0 or not np.all(np.isfinite(v)) or np.any(v < 0):
        raise InputError("shifted_geometric_mean needs finite values >= 0 and a shift > 0")
    return float(np.exp(np.mean(np.log(v + shift))) - shift)


def charge_failures(times: Sequence[float], solved: Sequence[bool], limit: float) -> np.ndarray:
    """``times`` with every unsolved entry replaced by ``limit`` (the usual charge of a failure)."""
    return np.where(np.asarray(solved, dtype=bool), np.asarray(times, dtype=float), float(limit))
