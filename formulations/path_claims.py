"""Which known victims a path claims, for victim exclusivity (constraint (12c)), as bitmasks.

Robot i *claims* victim v with path P when

- hard exclusivity (``chance_epsilon`` None): v's last-seen cell is on P after p_0;
- chance version: the meeting bound ``m_iv = sum_{j >= 1} pi_v(j, p_j)`` exceeds
  ``epsilon + 1e-9`` (the evaluator's test, :func:`~saropt.formulations.evaluator.check_feasible`).

A set of paths is feasible for (12c) exactly when no victim is claimed by two
robots.  Only victims that two or more robots *can* claim constrain anything;
they are the *relevant* victims, numbered 0..R-1 and packed into ``words``
64-bit words per path.  "Can claim" is decided conservatively (it may include a
victim no path actually claims, never the reverse):

- hard: the victim's cell is free and at Chebyshev distance 1..H from the start;
- chance: ``sum_{j=1..H} max_{c within j moves of the start} pi_v(j, c) > epsilon + 1e-9``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import victim_distributions

__all__ = ["CHANCE_TOL", "ClaimRule", "claim_rule", "masks_disjoint", "pack_bits"]

CHANCE_TOL = 1e-9  # the evaluator's slack on epsilon


@dataclass(frozen=True, eq=False)
class ClaimRule:
    """The relevant victims of a problem and how a path claims them.

    ``victims`` are the problem's indices of the relevant victims (bit r stands for
    ``victims[r]``); ``words`` the number of uint64 words of a mask (at least 1);
    ``chance`` whether the chance version applies; ``cells`` ``(R, 2)`` the victims'
    cells (hard); ``pi`` ``(R, H + 1, Lx, Ly)`` their position distributions
    (chance, else None); ``epsilon`` the chance threshold.
    """

    victims: np.ndarray
    words: int
    claimable: np.ndarray
    chance: bool
    cells: np.ndarray
    pi: np.ndarray | None
    epsilon: float

    @property
    def n(self) -> int:
        return len(self.victims)


def pack_bits(bits: np.ndarray, words: int) -> np.ndarray:
    """Boolean ``(n, R)`` claims as ``(n, words)`` uint64 masks (bit r of word r // 64)."""
    bits = np.asarray(bits, dtype=bool)
    n, r = bits.shape
    out = np.zeros((n, words), dtype=np.uint64)
    for w in range(words):
        chunk = bits[:, 64 * w: 64 * (w + 1)]
        if chunk.shape[1] == 0:
            continue
        weights = np.left_shift(np.uint64(1), np.arange(chunk.shape[1], dtype=np.uint64))
        out[:, w] = (chunk.astype(np.uint64) * weights[None, :]).sum(axis=1, dtype=np.uint64)
    return out


def masks_disjoint(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """True where masks ``a`` and ``b`` (broadcast, last axis the words) share no bit."""
    return ~np.any(np.bitwise_and(a, b) != 0, axis=-1)


def _reach_max(values: np.ndarray, start: np.ndarray, steps: int, free: np.ndarray) -> float:
    """Max of ``values`` over free cells within Chebyshev distance ``steps`` of ``start``."""
    lx, ly = values.shape
    x0, x1 = max(start[0] - steps, 0), min(start[0] + steps + 1, lx)
    y0, y1 = max(start[1] - steps, 0), min(start[1] + steps + 1, ly)
    block = np.where(free[x0:x1, y0:y1], values[x0:x1, y0:y1], 0.0)
    return float(block.max()) if block.size else 0.0


def claim_rule(problem: SupervisorProblem) -> ClaimRule:
    """The relevant victims of ``problem`` (see the module docstring)."""
    chance = problem.chance_epsilon is not None
    eps = float(problem.chance_epsilon) if chance else 0.0
    free = ~problem.obstacles
    h = problem.horizon
    pi_all = victim_distributions(problem) if chance else None
    keep, who = [], []
    for v in range(problem.n_victims):
        cell = problem.victim_pos[v]
        claimers = []
        for s in problem.starts:
            if chance:
                reach = sum(_reach_max(pi_all[v, j], s, j, free) for j in range(1, h + 1))
                can = reach > eps + CHANCE_TOL
            else:
                d = int(np.abs(cell - s).max())
                can = 1 <= d <= h and bool(free[cell[0], cell[1]])
            claimers.append(bool(can))
        if sum(claimers) >= 2:
            keep.append(v)
            who.append(claimers)
    victims = np.array(keep, dtype=int)
    words = max(1, -(-len(victims) // 64))
    cells = problem.victim_pos[victims] if len(victims) else np.zeros((0, 2), dtype=int)
    pi = pi_all[victims] if (chance and len(victims)) else None
    claimable = np.array(who, dtype=bool).reshape(len(victims), problem.n_robots)
    return ClaimRule(victims=victims, words=words, claimable=claimable, chance=chance and len(victims) > 0,
                     cells=np.asarray(cells, dtype=int).reshape(-1, 2), pi=pi, epsilon=eps)
