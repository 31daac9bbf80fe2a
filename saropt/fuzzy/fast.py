"""Vectorised local fuzzy controller: the priority of many cells at once.

It reproduces :mod:`saropt.fuzzy.reference` (scikit-fuzzy's Mamdani inference)
to rounding error, for arrays of inputs of any broadcastable shape:

* fuzzification by the trapezoids themselves, which equals scikit-fuzzy's
  linear interpolation of the sampled memberships because every corner is a
  point of the sampled universe (out-of-universe inputs are clamped, as
  ``ControlSystemSimulation`` does with ``clip_to_bounds``);
* rule strength = min of the three memberships; the cut of every output term is
  the max of the strengths of its rules;
* scikit-fuzzy's centroid: the aggregated output
  ``F(x) = max_k min(cut_k, mf_k(x))`` is sampled on the output universe *plus*
  the points where each term's edges cross its cut (scikit-fuzzy inserts these
  with ``_interp_universe_fast``), and the piecewise-linear interpolant through
  these samples is integrated exactly.  Here the integral on the fixed universe
  is a matrix product, and the at most ten inserted points per cell correct the
  few universe segments that contain them.

No rule ever goes without firing: the input terms cover their universes and
Table 2 holds all 27 term combinations (see ``FuzzyConfig``), so the aggregated
output is never empty.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from saropt.errors import InternalError
from saropt.fuzzy.membership import (
    INPUTS,
    UNIVERSES,
    FuzzyConfig,
    default_config,
    memberships,
    universe,
)
from saropt.fuzzy.rules import RULES, TERMS

__all__ = ["priority", "priority_map"]

_CHUNK = 512  # cells per block of the vectorised computation (keeps the work arrays in cache)


@dataclass(frozen=True)
class _Tables:
    """Everything of the inference that depends only on the configuration."""

    inputs: tuple[tuple[float, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray], ...]
    # per input: universe (lo, hi) and, per term (column vectors), the rising edge
    # (x - rise_a) / rise_w and the falling edge (fall_d - x) / fall_w; shoulders never bind
    # per output term: its rules, as flat indices e * 9 + h * 3 + c of the term triples
    rules_of: tuple[np.ndarray, ...]
    x: np.ndarray  # sampled output universe, (N,)
    mf: np.ndarray  # output memberships, (K, N)
    slope: np.ndarray  # (K, N - 1) slopes of the output memberships between universe points
    support: tuple[slice, ...]  # per output term: universe indices where mf > 0
    weights: np.ndarray  # (N, 2): area and first moment of the interpolant, linear in F
    rise_a: np.ndarray  # (K,) rising edge: crossing of level y at rise_a + y * rise_w
    rise_w: np.ndarray
    fall_d: np.ndarray  # (K,) falling edge: crossing of level y at fall_d - y * fall_w
    fall_w: np.ndarray


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@lru_cache(maxsize=16)
def _tables(config: FuzzyConfig) -> _Tables:
    inputs = []
    for v in INPUTS:
        lo, hi = UNIVERSES[v]
        a, b, c, d = np.array([config.terms(v)[term] for term in TERMS[v]], dtype=float).T
        edge = (
            np.where(a < b, a, lo - 1.0),
            np.where(a < b, b - a, 1.0),
            np.where(c < d, d, hi + 1.0),
            np.where(c < d, d - c, 1.0),
        )
        inputs.append((lo, hi, *(_readonly(col[:, None]) for col in edge)))

    out_terms = TERMS["rho"]
    n_h, n_c = len(TERMS["h_v"]), len(TERMS["c"])
    rules_of = []
    for term in out_terms:
        flat = [
            (TERMS["e_v"].index(e) * n_h + TERMS["h_v"].index(h)) * n_c + TERMS["c"].index(c)
            for e, h, c, out in RULES
            if out == term
        ]
        if not flat:
            raise InternalError(f"no rule concludes rho is {term}")
        rules_of.append(_readonly(np.array(flat, dtype=np.intp)))

    x = universe(config, "rho")
    mf = memberships(config, "rho")
    support = []
    for row in mf:
        nz = np.flatnonzero(row > 0.0)
        support.append(slice(int(nz[0]), int(nz[-1]) + 1))

    # Integral of the piecewise-linear interpolant y(x) through (x_i, y_i):
    #   area   = sum_i dx_i (y_i + y_{i+1}) / 2
    #   moment = sum_i dx_i / 6 (x_i (2 y_i + y_{i+1}) + x_{i+1} (y_i + 2 y_{i+1}))
    # both linear in y, hence y @ weights.
    dx = np.diff(x)
    w = np.zeros((x.size, 2))
    w[:-1, 0] += 0.5 * dx
    w[1:, 0] += 0.5 * dx
    w[:-1, 1] += dx / 6.0 * (2.0 * x[:-1] + x[1:])
    w[1:, 1] += dx / 6.0 * (x[:-1] + 2.0 * x[1:])

    corners = np.array([config.terms("rho")[t] for t in out_terms], dtype=float)
    a, b, c, d = corners.T
    return _Tables(
        inputs=tuple(inputs),
        rules_of=tuple(rules_of),
        x=_readonly(x),
        mf=_readonly(mf),
        slope=_readonly(np.diff(mf, axis=1) / np.diff(x)),
        support=tuple(support),
        weights=_readonly(w),
        rise_a=_readonly(a),
        rise_w=_readonly(b - a),
        fall_d=_readonly(d),
        fall_w=_readonly(d - c),
    )


def _pieces(
    x1: np.ndarray, y1: np.ndarray, x2: np.ndarray, y2: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Area and first moment of the linear pieces from (x1, y1) to (x2, y2)."""
    dx = x2 - x1
    area = 0.5 * dx * (y1 + y2)
    moment = dx / 6.0 * (x1 * (2.0 * y1 + y2) + x2 * (y1 + 2.0 * y2))
    return area, moment


def _cuts(t: _Tables, e_v: np.ndarray, h_v: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Cut level of every output term, shape (K, M)."""
    mu = []
    for values, (lo, hi, rise_a, rise_w, fall_d, fall_w) in zip((e_v, h_v, c), t.inputs):
        x = np.clip(values, lo, hi)  # as ControlSystemSimulation(clip_to_bounds=True)
        m = np.minimum((x - rise_a) / rise_w, (fall_d - x) / fall_w)
        mu.append(np.clip(m, 0.0, 1.0, out=m))
    e, h, cc = mu
    strength = np.minimum(np.minimum(e[:, None, None], h[None, :, None]), cc[None, None, :])
    strength = strength.reshape(-1, strength.shape[-1])  # (27, M), product order of the terms
    return np.stack([strength[rules].max(axis=0) for rules in t.rules_of])


def _centroid(t: _Tables, cuts: np.ndarray) -> np.ndarray:
    """scikit-fuzzy's centroid of the clipped, max-aggregated output, shape (M,)."""
    m = cuts.shape[1]
    x, mf = t.x, t.mf
    n = x.size

    # F on the fixed universe, (N, M), and its integrals.
    f = np.zeros((n, m))
    for k, sl in enumerate(t.support):
        part = f[sl]
        np.maximum(part, np.minimum(cuts[k], mf[k, sl, None]), out=part)
    area, moment = t.weights.T @ f

    # Points inserted by scikit-fuzzy: the crossings of every term's edges with its cut
    # (they fall on universe points when the cut is 0 or 1 or the edge is a shoulder).
    cut_t = cuts.T
    q = np.concatenate((t.rise_a + cut_t * t.rise_w, t.fall_d - cut_t * t.fall_w), axis=1)
    q.sort(axis=1)
    seg = np.searchsorted(x, q, side="right") - 1
    np.clip(seg, 0, n - 2, out=seg)
    xl = x[seg]
    xr = x[seg + 1]
    # F at the inserted points: interpolate every term inside its universe segment
    # (np.interp's arithmetic), clip, aggregate.
    mq = np.take(mf, seg, axis=1)
    mq += (q - xl) * np.take(t.slope, seg, axis=1)
    np.minimum(mq, cuts[:, :, None], out=mq)
    fq = mq.max(axis=0)
    cols = np.arange(m)[:, None]
    fl = f[seg, cols]
    fr = f[seg + 1, cols]

    new_seg = np.ones(q.shape, dtype=bool)  # first inserted point of its segment
    np.not_equal(seg[:, 1:], seg[:, :-1], out=new_seg[:, 1:])
    end_seg = np.ones(q.shape, dtype=bool)  # last inserted point of its segment
    end_seg[:, :-1] = new_seg[:, 1:]
    left_x = q.copy()
    left_x[:, 1:] = q[:, :-1]
    left_f = fq.copy()
    left_f[:, 1:] = fq[:, :-1]
    np.copyto(left_x, xl, where=new_seg)
    np.copyto(left_f, fl, where=new_seg)

    # The refined segment [xl, q_1, ..., q_j, xr] replaces [xl, xr].
    a_in, m_in = _pieces(left_x, left_f, q, fq)
    a_end, m_end = _pieces(q, fq, xr, fr)
    a_old, m_old = _pieces(xl, fl, xr, fr)
    area += (a_in + a_end * end_seg - a_old * new_seg).sum(axis=1)
    moment += (m_in + m_end * end_seg - m_old * new_seg).sum(axis=1)

    if np.any(area <= 0.0):  # impossible for a validated FuzzyConfig; scikit-fuzzy raises here
        raise InternalError("empty aggregated output: no rule fires")
    return moment / area


def priority(
    e_v: np.ndarray | float,
    h_v: np.ndarray | float,
    c: np.ndarray | float,
    config: FuzzyConfig | None = None,
) -> np.ndarray:
    """Search priority rho in [0, 100] for every cell; the inputs broadcast against each other (NaN gives NaN)."""
    t = _tables(config if config is not None else default_config())
    arrays = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (e_v, h_v, c)))
    shape = arrays[0].shape
    flat = [a.reshape(-1) for a in arrays]
    size = flat[0].size
    if size <= _CHUNK:
        return _centroid(t, _cuts(t, *flat)).reshape(shape) if size else np.zeros(shape)
    out = np.empty(size)
    for lo in range(0, size, _CHUNK):  # bounds the (universe x cells) work array
        part = [a[lo : lo + _CHUNK] for a in flat]
        out[lo : lo + _CHUNK] = _centroid(t, _cuts(t, *part))
    return out.reshape(shape)


def priority_map(
    e_v_map: np.ndarray,
    h_v_map: np.ndarray,
    c_map: np.ndarray,
    config: FuzzyConfig | None = None,
    obstacles: np.ndarray | None = None,
) -> np.ndarray:
    """Priority of every cell of a map; cells where ``obstacles`` is true get 0 (inaccessible)."""
    rho = priority(e_v_map, h_v_map, c_map, config)
    if obstacles is not None:
        mask = np.broadcast_to(np.asarray(obstacles, dtype=bool), rho.shape)
        rho = np.where(mask, 0.0, rho)
    return rho
