"""Lagrangian bounds of the master program over path columns, and reduced-cost fixing.

The master program of a group (:mod:`path_master`) with the certainty on a shared
cell taken exactly, ``u_q <= 1 - exp(L_q)``, is

    max  sum_c cost_c x_c + w2 * sum_q z_q u_q
    s.t. one column per robot, x binary;
         sum_{c claims v} x_c <= 1                          (victim rows, 12c)
         L_q = sum_c log F_c(q) x_c                          (log-sum rows, eq. 2-3)
         u_q <= sum_c g_c(q) x_c                             (union rows)
         L_q in [l_lower_q, 0],  0 <= u_q <= 1 - exp(L_q).

Dualising the victim rows with ``pi >= 0``, the log-sum rows with ``lam`` (free) and
the union rows with ``sig >= 0`` leaves a problem that splits into one choice per
robot and one two-variable problem per shared cell:

    LR(lam, sig, pi) = sum_v pi_v + sum_i max_{c of i} r_c + sum_q h_q(lam_q, sig_q),
    r_c = cost_c + sum_q lam_q log F_c(q) + sum_q sig_q g_c(q) - sum_v pi_v claims_cv,
    h_q = max_{L in [l_lower_q, 0], 0 <= u <= 1 - e^L} (w2 z_q - sig_q) u - lam_q L.

For *any* multipliers of the right signs LR is an upper bound on the group's best
exact value over the columns (weak duality); no solver tolerance enters it, the
multipliers only decide how tight it is.  ``h_q`` is in closed form: with
``c = w2 z_q - sig_q``, u = 0 when ``c <= 0`` (then L sits at the end that
maximises ``-lam L``), otherwise ``u = 1 - e^L`` and L maximises the concave
``c (1 - e^L) - lam L``, at ``log(-lam / c)`` clipped to the box.

*Reduced-cost fixing*: a choice that uses column c of robot i is worth at most
``LR - (max_{c' of i} r_c' - r_c)``, so a column whose reduced value falls short of
its robot's best by more than ``LR - target`` is in no choice worth ``target``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from saropt.formulations.path_master import MasterModel
from saropt.formulations.path_set import FIX_TOL
from saropt.errors import InternalError

__all__ = ["LagrangianBound", "cell_terms", "lagrangian_bound", "reduced_cost_keep",
           "reduced_values"]


@dataclass(frozen=True)
class LagrangianBound:
    """``bound`` = LR(lam, sig, pi); ``reduced`` the reduced value r_c of every column,
    ``best`` per robot of the group the largest r_c of its columns."""

    bound: float
    reduced: np.ndarray
    best: np.ndarray


def cell_terms(model: MasterModel, lam: np.ndarray, sig: np.ndarray) -> np.ndarray:
    """``h_q(lam_q, sig_q)`` of every shared cell (see the module docstring)."""
    lam = np.asarray(lam, dtype=float)
    c = model.w2 * model.z - np.asarray(sig, dtype=float)
    low = model.l_lower
    idle = np.maximum(0.0, -lam * low)           # u = 0: L at 0 or at its lower end
    pos = c > 0
    ratio = np.divide(-lam, c, out=np.zeros_like(c), where=pos & (lam < 0))
    with np.errstate(divide="ignore"):
        at = np.where(ratio > 0, np.log(np.where(ratio > 0, ratio, 1.0)), -np.inf)
    at = np.clip(at, low, 0.0)                   # the concave maximiser, clipped to the box
    sensing = np.where(pos, c * -np.expm1(at) - lam * at, -np.inf)
    return np.maximum(idle, sensing)


def reduced_values(model: MasterModel, lam: np.ndarray, sig: np.ndarray,
                   pi: np.ndarray) -> np.ndarray:
    """r_c of every column for multipliers ``lam`` (log-sum rows), ``sig`` (union rows)
    and ``pi`` (victim rows)."""
    r = model.cost + model.log_coef.T @ np.asarray(lam, dtype=float) \
        + model.det_coef.T @ np.asarray(sig, dtype=float)
    if model.claim_rows.shape[0]:
        r = r - model.claim_rows.T @ np.asarray(pi, dtype=float)
    return np.asarray(r, dtype=float)


def lagrangian_bound(model: MasterModel, lam: np.ndarray, sig: np.ndarray,
                     pi: np.ndarray) -> LagrangianBound:
    """LR(lam, sig, pi), an upper bound on the group's best value over the model's columns.

    ``sig`` and ``pi`` must be non-negative (ValueError otherwise): with a negative
    one the value is not a bound.
    """
    sig = np.asarray(sig, dtype=float)
    pi = np.asarray(pi, dtype=float)
    if (sig < 0).any() or (pi < 0).any():
        raise InternalError("the multipliers of the union and victim rows must be non-negative")
    r = reduced_values(model, lam, sig, pi)
    k = len(model.robots)
    best = np.full(k, -np.inf)
    np.maximum.at(best, model.col_robot, r)
    bound = float(pi.sum() + best.sum() + cell_terms(model, lam, sig).sum())
    return LagrangianBound(bound, r, best)


def reduced_cost_keep(lb: LagrangianBound, col_robot: np.ndarray, target: float) -> np.ndarray:
    """Columns that can be in a choice worth at least ``target`` under the bound ``lb``."""
    slack = lb.bound - target
    need = lb.best[col_robot] - lb.reduced
    return need <= slack + FIX_TOL * (1.0 + abs(lb.bound))
