"""The path-set formulation: per-robot path sets and J, feasibility and bounds from their pieces.

With each robot's paths enumerated (:mod:`path_enum`) the supervisor's program is
to choose one path per robot.  In terms of the pieces of the chosen paths
``P_1..P_N``, with ``g_i(q) = 1 - F_i(P_i)(q)`` the detection probabilities,

    J = C + sum_i a_i(P_i) - w2 * sum_q z_q [ sum_i g_i(q) - (1 - prod_i (1 - g_i(q))) ]

where ``C`` is J's constant (0 in the normalised form, ``w2 * (cells - sum z)``
for objective (11) verbatim).  The bracket -- the certainty that more than one
robot would add to the same cell, counted once too often -- is never negative,
so ``C + sum_i max a_i`` bounds J from above; for two robots it is
``g_1(q) g_2(q)``.  The paths are feasible for victim exclusivity (12c) when
their claim masks are pairwise disjoint (:mod:`path_claims`).

*Fixing test*: a path P of robot i with
``a_i(P) < J_inc - C - sum_{k != i} max a_k`` is in no solution better than a
known ``J_inc`` (the penalty only lowers J), so it can be dropped.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from saropt.formulations.path_claims import ClaimRule, claim_rule, masks_disjoint
from saropt.formulations.path_enum import RobotFrame, RobotPaths, enumerate_paths, robot_frame
from saropt.formulations.problem import SupervisorProblem

__all__ = [
    "FIX_TOL",
    "PathSet",
    "best_responses",
    "build_path_set",
    "constant_term",
    "fixing_threshold",
    "joint_value",
    "response_bounds",
    "separable_overlap_bounds",
    "shared_cells",
]

FIX_TOL = 1e-9  # relative slack of the fixing test: rounding never drops a path


def constant_term(problem: SupervisorProblem) -> float:
    """C: the part of J no path changes (0 when normalised)."""
    if problem.normalise:
        return 0.0
    return float(problem.w2 * (problem.z.size - problem.z.sum()))


def fixing_threshold(value_bounds: Sequence[float], robot: int, incumbent: float,
                     constant: float) -> float:
    """The least a_i(P) robot ``robot``'s path needs to be in a solution better than ``incumbent``."""
    others = sum(b for k, b in enumerate(value_bounds) if k != robot)
    thr = incumbent - constant - others
    return thr - FIX_TOL * (1.0 + abs(thr))


def shared_cells(a: RobotFrame, b: RobotFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Grid cells with z > 0 in both windows: their window ids in ``a``, in ``b``, and z."""
    ca = np.flatnonzero((a.cell_of >= 0) & (a.z > 0))
    cb = np.flatnonzero((b.cell_of >= 0) & (b.z > 0))
    common, ia, ib = np.intersect1d(a.cell_of[ca], b.cell_of[cb], assume_unique=True,
                                    return_indices=True)
    return ca[ia], cb[ib], a.z[ca[ia]]


@dataclass(frozen=True, eq=False)
class PathSet:
    """Every robot's paths for one problem (``robots[i]`` is robot i's :class:`RobotPaths`)."""

    problem: SupervisorProblem
    rule: ClaimRule
    robots: tuple[RobotPaths, ...]
    constant: float

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    def value_bounds(self) -> list[float]:
        """An upper bound on a_i over every path of robot i (the exact max when complete)."""
        return [r.value_bound for r in self.robots]

    def upper_bound(self) -> float:
        """C + sum_i max a_i: an upper bound on J."""
        return self.constant + sum(self.value_bounds())

    def fixing_keep(self, incumbent: float) -> list[np.ndarray]:
        """Per robot, the indices of the paths the fixing test keeps for ``incumbent``."""
        vb = self.value_bounds()
        return [np.flatnonzero(r.value >= fixing_threshold(vb, i, incumbent, self.constant))
                for i, r in enumerate(self.robots)]

    def paths(self, choice: Sequence[int]) -> list[np.ndarray]:
        """The chosen paths (one index per robot) as global ``(l, 2)`` cells."""
        return [r.path(int(k)) for r, k in zip(self.robots, choice)]

    def feasible(self, choice: Sequence[int]) -> bool:
        """Whether the chosen paths claim no relevant victim twice (12c)."""
        masks = [r.claims[int(k)] for r, k in zip(self.robots, choice)]
        return all(bool(masks_disjoint(masks[i], masks[j]))
                   for i in range(len(masks)) for j in range(i + 1, len(masks)))

    def objective(self, choice: Sequence[int]) -> float:
        """J of the chosen paths from their grades and sensing products (objective (11))."""
        lx, ly = self.problem.shape
        fac = np.ones(lx * ly)
        grade = 0.0
        for r, k in zip(self.robots, choice):
            k = int(k)
            fr = r.frame
            on = fr.cell_of >= 0
            fac[fr.cell_of[on]] *= r.factors([k])[0][on]
            grade += float(r.grade[k])
        z = self.problem.z.ravel()
        gain = float(z.sum() - (z * fac).sum())
        return self.constant + self.robots[0].frame.grade_weight * grade + self.problem.w2 * gain

    def objective_from_values(self, choice: Sequence[int]) -> float:
        """The same J as C + sum a_i minus the overlap penalty (the form the searches use)."""
        return self.constant + joint_value(self.problem, self.robots, choice)


def joint_value(problem: SupervisorProblem, columns: Sequence[RobotPaths],
                choice: Sequence[int]) -> float:
    """``sum_i a_i(P_i)`` minus the overlap penalty for one chosen column per entry of
    ``columns`` (robots of one group; J without C when the group is every robot)."""
    lx, ly = problem.shape
    det_sum = np.zeros(lx * ly)
    miss = np.ones(lx * ly)
    total = 0.0
    for r, k in zip(columns, choice):
        k = int(k)
        fr = r.frame
        on = fr.cell_of >= 0
        g = r.footprints([k])[0][on]
        det_sum[fr.cell_of[on]] += g
        miss[fr.cell_of[on]] *= 1.0 - g
        total += float(r.value[k])
    z = problem.z.ravel()
    return total - problem.w2 * float(z @ (det_sum - (1.0 - miss)))


def build_path_set(problem: SupervisorProblem, thresholds: Sequence[float] | None = None,
                   max_nodes: int | None = None, dominance: bool = True) -> PathSet:
    """Every robot's paths with stand-alone value >= its threshold (default: all paths)."""
    rule = claim_rule(problem)
    robots = []
    for i in range(problem.n_robots):
        thr = -np.inf if thresholds is None else float(thresholds[i])
        fr = robot_frame(problem, i, rule)
        robots.append(enumerate_paths(problem, i, threshold=thr, max_nodes=max_nodes, frame=fr,
                                      dominance=dominance))
    return PathSet(problem, rule, tuple(robots), constant_term(problem))


def separable_overlap_bounds(g1: np.ndarray, g2: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Lower bounds on the overlap penalty of two robots' paths that separate into a term per path.

    ``g1`` ``(n1, k)``: the detection probabilities of robot 1's paths on the k cells
    both robots sense; ``g2`` ``(n2, k)``: robot 2's, each cell's column times
    ``w2 z_q``.  The penalty of a pair is ``pen(P, Q) = g1[P] . g2[Q]`` (the overlap
    term of J, :func:`joint_value`).  With ``m1``, ``m2`` the column minima over the
    paths, ``(g1 - m1)(g2 - m2) >= 0`` cell by cell, so

        pen(P, Q) >= c1[P] + c2[Q] - c0,  c1 = g1 m2,  c2 = g2 m1,  c0 = m1 . m2,

    and ``v(P, Q) <= (a_1(P) - c1[P]) + (a_2(Q) - c2[Q]) + c0``: a bound of the same
    form as ``a_1 + a_2``, tighter by what every pair of the two sets must share.
    Returns ``(c1, c2, c0)``.
    """
    m1, m2 = g1.min(axis=0), g2.min(axis=0)
    return g1 @ m2, g2 @ m1, float(m1 @ m2)


def response_bounds(columns: RobotPaths, other: RobotFrame, idx: np.ndarray | None = None,
                    chunk: int = 4096) -> np.ndarray:
    """Per column P of ``columns`` (robot i), an upper bound on robot j's best response.

    Robot j (``other``) adds to J at most the stand-alone value of its best path
    on the map ``z F_i(P)`` that P leaves (its certainty on cells P senses shrinks
    by ``z g_P``; other robots and victim exclusivity only lower it further).  The
    bound is the prefix bound of :mod:`path_enum` at robot j's start on that map:
    the stay path's value plus, for each index k = 1..H, the most one cell within
    k moves can add -- grade ``w1/G (c2 lam^k rho_j(c) - c1)`` plus, for k = 1, the
    exact first-scan gain on ``z F_i(P)`` and, for k >= 2, an upper bound on the
    gain after a scan from a neighbour (its reduction by P's footprint taken with
    the smallest factor any neighbour's scan leaves).  So for every pair,
    ``J(P, Q) <= a_i(P) + response_bounds(P)`` (plus the other robots' bounds).
    """
    fr_i, fr_j = columns.frame, other
    idx = np.arange(len(columns)) if idx is None else np.asarray(idx, dtype=int)
    wi, wj, zq = shared_cells(fr_i, fr_j)
    cand = np.flatnonzero(fr_j.free & (fr_j.box_bit >= 0))
    sx, sy = divmod(fr_j.start, fr_j.width)
    cx, cy = np.divmod(cand, fr_j.width)
    dist = np.maximum(np.abs(cx - sx), np.abs(cy - sy))
    h = fr_j.horizon
    stay = fr_j.grade_weight * (-fr_j.c1 + fr_j.c2 * fr_j.rho[fr_j.start])
    base = [fr_j.grade_weight * (fr_j.c2 * fr_j.lam ** k * fr_j.rho[cand] - fr_j.c1)
            + fr_j.w2 * (fr_j.g0[cand] if k == 1 else fr_j.g1[cand]) for k in range(1, h + 1)]
    near = [dist <= k for k in range(1, h + 1)]
    out = np.empty(len(idx))
    if len(wi) == 0:
        total = stay + sum(max(0.0, float(b[m].max())) if m.any() else 0.0
                           for b, m in zip(base, near))
        out[:] = total
        return out
    logs = fr_j.scan_log[cand][:, wj].toarray()  # (cand, shared): log sigma_j(c -> q)
    first = (-np.expm1(logs)).T * zq[:, None]  # weight of q in a first scan from c, times z
    nb = cand[:, None] + fr_j.moves[None, :]
    low = np.ones_like(logs)
    for k in range(8):
        low = np.minimum(low, np.exp(fr_j.scan_log[nb[:, k]][:, wj].toarray()))
    later = first * low.T  # ... in a scan right after any neighbour's scan, at least
    for lo in range(0, len(idx), chunk):
        sel = idx[lo:lo + chunk]
        g = columns.footprints(sel, wi)
        d_first = g @ first
        d_later = g @ later
        acc = np.full(len(sel), stay)
        for k in range(1, h + 1):
            if not near[k - 1].any():
                continue
            red = d_first if k == 1 else d_later
            vals = base[k - 1][None, near[k - 1]] - fr_j.w2 * red[:, near[k - 1]]
            acc += np.maximum(vals.max(axis=1), 0.0)
        out[lo:lo + chunk] = acc
    return out


def best_responses(columns: RobotPaths, other: RobotPaths, w2: float,
                   idx: np.ndarray | None = None, block: int = 512,
                   budget: int | None = None) -> tuple[np.ndarray, int]:
    """Per column P of ``columns`` (robot i): ``max_Q a_j(Q) - w2 sum_q z_q g_P(q) g_Q(q)``
    over the columns Q of ``other`` (robot j, sorted by value), claims ignored.

    With several robots, ``J <= a_i(P) + sum_{j != i} best_responses_j(P)``: the
    certainty all robots add is at most P's plus, for each other robot, what it adds
    on the cells P leaves (Hunter's bound on a union along the star centred on i).
    The columns Q are scanned best first, and a block of P stops as soon as no
    further Q can beat its best response so far (the penalty is never negative).
    Returns the bounds and the pairs evaluated; past ``budget`` pairs the remaining
    rows get the trivial bound ``max_Q a_j(Q)``.
    """
    idx = np.arange(len(columns)) if idx is None else np.asarray(idx, dtype=int)
    out = np.full(len(idx), -np.inf)
    if not len(other) or not len(idx):
        return out, 0
    wi, wj, zq = shared_cells(columns.frame, other.frame)
    b = other.value
    out[:] = b[0]
    if not len(wi):
        return out, 0
    pairs = 0
    gq_cache: dict[int, np.ndarray] = {}
    for lo in range(0, len(idx), block):
        if budget is not None and pairs >= budget:
            break
        sel = idx[lo:lo + block]
        gp = columns.footprints(sel, wi) * (w2 * zq)
        best = np.full(len(sel), -np.inf)
        for qlo in range(0, len(b), block):
            active = np.flatnonzero(best < b[qlo])  # rows a further Q may still improve
            if not active.size:
                break
            if qlo not in gq_cache:
                gq_cache[qlo] = other.footprints(np.arange(qlo, min(qlo + block, len(b))), wj)
            vals = b[None, qlo:qlo + block] - gp[active] @ gq_cache[qlo].T
            pairs += vals.size
            best[active] = np.maximum(best[active], vals.max(axis=1))
        out[lo:lo + block] = best
    return out, pairs
