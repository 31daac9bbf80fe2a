"""How much an exact per-cell coupling of the robots' sensing levels would tighten a large
group's LP bound, on dumped problems.

    python benchmarks/bench_team_coupling.py \
        benchmarks/out/teams/dumps/ten_robots_100x100/problem_00001_000.npz [--lp]

For each group of ``advanced.teams_from`` robots or more of a problem (dumped by
``bench_teams.py``) it runs the group's column generation to the LP optimum over every
path (as ``bench_team_relaxation.py`` does) and then, over the converged column pool:

1. *closure at the LP's weights*: per shared cell q, robot i's LP weights give a
   distribution over its level at q (the distinct log-factor coefficients ``log F_c(q)``
   of its columns).  The concave closure of the cell's certainty at these marginals is
   ``w2 z_q (1 - min E[exp(sum_i l_i)])``, the minimum over all joint distributions
   (couplings) with those marginals: an LP over joint level patterns, solved by
   generating patterns (pricing: a labelling over the robots on a grid of the sum of
   levels, rounded so that it bounds the smallest reduced cost from below; printed as
   an interval).  *First moments*: the same with only ``E[l_i]`` and ``E[1 - exp l_i]``
   of each robot's distribution kept (the closure under the cuts ``V_q <= b + sum_i
   (lam_qi l_i + sig_qi (1 - exp l_i))``: log-sum and union multipliers per robot and
   cell instead of per cell).  Printed: what the LP's columns at the LP's weights are
   worth under each closure (the strengthened LPs can re-weigh the columns, so they lie
   between this and the LP bound);
2. with ``--lp``, *the strengthened LPs* over the pool: path columns plus per cell q
   pattern variables ``mu_{q,P}``, ``sum_P mu_{q,P} = 1``, tied to the columns by the
   marginal rows ``sum_{P: P_i = k} mu_{q,P} = sum_{c of i, level k at q} x_c`` (full)
   or by the two moment rows per robot and cell (first moments), each cell worth ``sum_P
   mu_{q,P} w2 z_q (1 - exp(L(P)))``; patterns generated until none prices out, printed
   as [last restricted LP, upper end from the pricing's lower bound].  A choice of one
   path per robot is feasible in them with its exact value, so they bound every choice
   *from the pool* (paths are not priced against the new rows here).  The full LP has
   ~70 k rows on a 10-robot group and needs hours; the moment LP ~6 k.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.sparse as sp  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_team_relaxation import converged_groups  # noqa: E402

_MOMENTS = False  # closure at the LP's weights with first moments only (set by --moments)
_ROUND = 1e-12   # levels closer than this are one level
_TOL = 1e-9      # a pattern enters when its reduced cost is below -_TOL


_STEP = 1e-3      # grid of the pattern pricing's sum of levels
_FLOOR = -10.0    # sums below this count as -inf in the pricing's lower bound


def price_patterns(levels: list[np.ndarray], duals: list[np.ndarray], scale: float,
                   top: int) -> tuple[np.ndarray, float]:
    """Pricing of the patterns (one level index per robot) on ``scale exp(sum l) + sum
    duals``: ``(patterns, bound)``, up to ``top`` candidates and a lower bound on the
    smallest value over *all* patterns.

    A labelling over the robots on a grid of the sum of levels: each level is rounded
    down to the grid (so a bucket's sum is at most the true one, and ``scale exp`` of it
    a lower end), sums below ``_FLOOR`` merge into one bucket worth 0; per bucket the
    smallest sum of duals is kept with its pattern.
    """
    nb = int(round(-_FLOOR / _STEP)) + 1          # bucket b: sum = _FLOOR + b * _STEP
    best = np.full(nb, np.inf)
    best[-1] = 0.0
    steps = []
    idx = np.arange(nb)
    for lev, du in zip(levels, duals):
        shift = -np.floor(lev / _STEP).astype(np.int64)     # >= 0
        frm = idx[None, :] + shift[:, None]                  # (K, nb) source buckets
        over = frm >= nb
        cand = np.where(over, np.inf, best[np.minimum(frm, nb - 1)]) + du[:, None]
        # bucket 0 also takes every source at or below the shift (sums under the floor)
        prefix = np.minimum.accumulate(best)
        parg = np.zeros(nb, dtype=np.int64)
        run = np.flatnonzero(np.r_[True, best[1:] < prefix[:-1]])
        parg[run] = run
        parg = np.maximum.accumulate(parg)
        s0 = np.minimum(shift, nb - 1)
        low0 = prefix[s0] + du
        better0 = low0 < cand[:, 0]
        cand[better0, 0] = low0[better0]
        frm[better0, 0] = parg[s0[better0]]
        which = np.argmin(cand, axis=0).astype(np.int32)
        best = cand[which, idx]
        steps.append((which, frm[which, idx]))
    sums = _FLOOR + idx * _STEP
    val = scale * np.where(idx == 0, 0.0, np.exp(sums)) + best
    bound = float(val.min())
    order = np.argsort(val)[:top]
    order = order[np.isfinite(val[order])]
    pats = np.zeros((len(order), len(levels)), dtype=np.int32)
    for r, b in enumerate(order):
        for j in range(len(levels) - 1, -1, -1):
            which, src = steps[j]
            pats[r, j] = which[b]
            b = src[b]
    return pats, bound


def cell_levels(log_col: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct levels of one robot's columns at a cell and each column's level index."""
    r = np.round(log_col / _ROUND) * _ROUND
    lev, idx = np.unique(r, return_inverse=True)
    return lev, idx


def closure(levels: list[np.ndarray], probs: list[np.ndarray]) -> float:
    """``min E[exp(sum_i l_i)]`` over the couplings of the marginals ``probs`` on ``levels``."""
    import highspy

    from saropt.solvers.highs_engine import new_highs

    sizes = [len(v) for v in levels]
    off = np.concatenate([[0], np.cumsum(sizes)])
    nrow = int(off[-1]) + 1
    h = new_highs(verbose=False)
    h.setOptionValue("solver", "simplex")
    h.setOptionValue("presolve", "off")
    rhs = np.concatenate(probs + [np.ones(1)])
    h.addRows(nrow, rhs, rhs, 0, np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros(0))
    # start: the comonotone coupling of the marginals (always feasible)
    seen: dict[bytes, int] = {}
    order_seen = seen  # dicts keep insertion order: the LP's columns in order
    _add_new(h, _comonotone(probs), seen, levels, off, nrow - 1)
    for _ in range(10000):
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            raise RuntimeError("closure LP: " + h.modelStatusToString(h.getModelStatus()))
        y = np.asarray(h.getSolution().row_dual)
        duals = [-y[off[i]:off[i + 1]] for i in range(len(levels))]
        pat, low = price_patterns(levels, duals, 1.0, 8)
        value = float(h.getInfo().objective_function_value)
        if low - y[-1] >= -_TOL or not _add_new(h, pat, seen, levels, off, nrow - 1):
            break
    mu = np.asarray(h.getSolution().col_value)
    allp = np.array([np.frombuffer(b, dtype=np.int32) for b in order_seen])
    used = allp[mu > 1e-12]
    vals = np.stack([levels[i][used[:, i]] for i in range(len(levels))], axis=1)
    return value, value + min(0.0, low - y[-1]), vals


def moment_closure(levels: list[np.ndarray], probs: list[np.ndarray]) -> tuple[float, float]:
    """``min E[exp(sum_i l_i)]`` over the joint distributions on the levels whose robot
    marginals keep only the first moments ``E[l_i]`` and ``E[1 - exp(l_i)]`` of ``probs``:
    the cell's closure under the cuts ``V <= b + sum_i (a_i l_i + c_i (1 - exp l_i))``
    (robot-specific log-sum and union multipliers).  ``(value, lower end)``."""
    import highspy

    from saropt.solvers.highs_engine import new_highs

    r = len(levels)
    m1 = np.array([p @ v for v, p in zip(levels, probs)])
    m2 = np.array([p @ -np.expm1(v) for v, p in zip(levels, probs)])
    rhs = np.concatenate([m1, m2, [1.0]])
    h = new_highs(verbose=False)
    h.setOptionValue("solver", "simplex")
    h.setOptionValue("presolve", "off")
    h.addRows(2 * r + 1, rhs, rhs, 0, np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros(0))
    seen: dict[bytes, int] = {}

    def add(pats):
        fresh = [p for p in pats if p.tobytes() not in seen]
        for p in fresh:
            seen[p.tobytes()] = len(seen)
        if not fresh:
            return False
        pats = np.array(fresh)
        n = len(pats)
        lv = np.stack([levels[i][pats[:, i]] for i in range(r)], axis=1)
        a = np.hstack([lv, -np.expm1(lv), np.ones((n, 1))])
        rows = np.tile(np.arange(2 * r + 1, dtype=np.int32), n)
        h.addCols(n, np.exp(lv.sum(axis=1)), np.zeros(n), np.full(n, np.inf), int(a.size),
                  (np.arange(n) * (2 * r + 1)).astype(np.int32), rows, a.ravel())
        return True

    add(_comonotone(probs))
    low = -np.inf
    for _ in range(10000):
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            raise RuntimeError("moment closure LP: " + h.modelStatusToString(h.getModelStatus()))
        y = np.asarray(h.getSolution().row_dual)
        duals = [-(y[i] * levels[i] + y[r + i] * -np.expm1(levels[i])) for i in range(r)]
        pat, low = price_patterns(levels, duals, 1.0, 8)
        value = float(h.getInfo().objective_function_value)
        if low - y[-1] >= -_TOL or not add(pat):
            break
    return value, value + min(0.0, low - y[-1])


def _comonotone(probs: list[np.ndarray]) -> np.ndarray:
    """Patterns of the comonotone coupling (quantile k of every robot together)."""
    cuts = np.unique(np.concatenate([np.cumsum(p)[:-1] for p in probs] + [[0.0, 1.0]]))
    mid = 0.5 * (cuts[:-1] + cuts[1:])
    mid = mid[cuts[1:] - cuts[:-1] > 0]
    out = [np.minimum(np.searchsorted(np.cumsum(p), mid, side="right"), len(p) - 1)
           for p in probs]
    return np.stack(out, axis=1).astype(np.int32)


def _add_new(h, pats: np.ndarray, seen: dict, levels, off, conv_row: int) -> bool:
    """Add the patterns not yet in ``seen`` (kept in the order added); whether any was new."""
    fresh = [p for p in pats if p.tobytes() not in seen]
    for p in fresh:
        seen[p.tobytes()] = len(seen)
    if fresh:
        _add_patterns(h, np.array(fresh), levels, off, conv_row, cost_scale=1.0)
    return bool(fresh)


def _add_patterns(h, pats: np.ndarray, levels, off, conv_row: int, cost_scale: float,
                  sign: float = 1.0, value_const: float = 0.0) -> None:
    n, r = pats.shape
    s = np.zeros(n)
    for i in range(r):
        s += levels[i][pats[:, i]]
    cost = cost_scale * np.exp(s) + value_const
    rows = np.hstack([pats + off[:-1][None, :], np.full((n, 1), conv_row)]).astype(np.int32)
    vals = np.hstack([np.full((n, r), sign), np.ones((n, 1))])
    starts = (np.arange(n) * (r + 1)).astype(np.int32)
    h.addCols(n, cost, np.zeros(n), np.full(n, np.inf), int(rows.size), starts,
              rows.ravel(), vals.ravel())


def _closure_at_weights(team, pool, gen) -> tuple[float, float, int]:
    """(LP certainty on the shared cells, closure at the LP's weights, cells coupled)."""
    m = team.n_cells
    logs, ws = [], []
    for k in range(team.size):
        _, log_coef, _, _ = team.coefficients(k, pool.cols[k])
        logs.append(log_coef.tocsr())
        ws.append(gen.weights[k])
    ell = sum(lc @ w for lc, w in zip(logs, ws))
    det = sum((-np.expm1(lc.toarray())) @ w for lc, w in zip(logs, ws))
    wz = team.w2 * team.z
    lp_cells = wz * np.minimum(np.minimum(1.0, det), -np.expm1(ell))
    clos = np.zeros(m)
    clos_hi = np.zeros(m)
    start: dict[int, tuple[list[int], np.ndarray]] = {}
    coupled = 0
    for q in range(m):
        levels, probs, rob = [], [], []
        for k in range(team.size):
            sup = np.flatnonzero(ws[k] > 1e-12)
            row = logs[k][q, sup].toarray().ravel()
            lev, idx = cell_levels(row)
            p = np.bincount(idx, weights=ws[k][sup], minlength=len(lev))
            p = p / p.sum()
            if len(lev) > 1 or lev[0] != 0.0:
                levels.append(lev)
                probs.append(p)
                rob.append(k)
        if len(levels) <= 1:
            clos[q] = wz[q] * (1.0 - sum(float(p @ np.exp(v)) for v, p in zip(levels, probs))
                               if levels else 0.0)
            clos_hi[q] = clos[q]
            continue
        coupled += 1
        if _MOMENTS:
            value, low = moment_closure(levels, probs)
        else:
            value, low, used = closure(levels, probs)
            start[q] = (rob, used)
        clos[q] = wz[q] * (1.0 - value)
        clos_hi[q] = wz[q] * (1.0 - low)
    return float(lp_cells.sum()), float(clos.sum()), float(clos_hi.sum()), coupled, start


class _CellRows:
    """Per shared cell q the robots whose pool columns sense it, their levels there and
    the row of each nonzero level in the strengthened LP (level 0 has no row: it is
    implied by the assignment and convexity rows)."""

    def __init__(self, team, logs: list[sp.csr_matrix], first_row: int) -> None:
        self.robots, self.levels, self.rows = [], [], []
        self.entries = [([], []) for _ in range(team.size)]   # per robot (rows, cols)
        row = first_row
        for q in range(team.n_cells):
            rob, levs, rws = [], [], []
            for k in range(team.size):
                col = logs[k][q].toarray().ravel()
                if not (col < 0).any():
                    continue
                lev, idx = cell_levels(np.concatenate([[0.0], col]))
                idx = idx[1:]
                zero = int(np.searchsorted(lev, 0.0))
                r = np.full(len(lev), -1)
                nz = np.flatnonzero(lev != 0.0)
                r[nz] = row + np.arange(len(nz))
                row += len(nz)
                on = np.flatnonzero(idx != zero)
                self.entries[k][0].append(r[idx[on]])
                self.entries[k][1].append(on)
                rob.append(k)
                levs.append(lev)
                rws.append(r)
            self.robots.append(rob)
            self.levels.append(levs)
            self.rows.append(rws)
        self.n_level_rows = row - first_row
        self.conv0 = row


def strengthened_lp(team, pool, start: dict, max_rounds: int = 400
                    ) -> tuple[float, float, int, int]:
    """The LP over the pool's columns with per-cell pattern variables (module docstring):
    ``(value, upper end, LPs, patterns)``, the value of the last restricted LP and an upper
    bound on the strengthened LP over the pool (value plus each cell's smallest reduced
    cost from the pricing's lower bound)."""
    import highspy

    from saropt.solvers.highs_engine import new_highs

    k, nv, m = team.size, len(team.victims), team.n_cells
    coefs = [team.coefficients(i, pool.cols[i]) for i in range(k)]
    logs = [c[1].tocsr() for c in coefs]
    cr = _CellRows(team, logs, k + nv)
    nrow = cr.conv0 + m
    h = new_highs(verbose=False)
    h.setOptionValue("solver", "simplex")
    h.setOptionValue("presolve", "off")
    inf = highspy.kHighsInf
    sensed = np.array([bool(r) for r in cr.robots], dtype=float)   # no pattern: no row
    lo = np.concatenate([np.ones(k), np.full(nv, -inf), np.zeros(cr.n_level_rows), sensed])
    up = np.concatenate([np.ones(k), np.ones(nv), np.zeros(cr.n_level_rows), sensed])
    h.addRows(nrow, lo, up, 0, np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros(0))
    for i in range(k):
        cost, _, _, claims = coefs[i]
        n = len(cost)
        rr = np.concatenate(cr.entries[i][0]) if cr.entries[i][0] else np.zeros(0, int)
        cc = np.concatenate(cr.entries[i][1]) if cr.entries[i][1] else np.zeros(0, int)
        cl = sp.coo_matrix(claims)
        rows = np.concatenate([np.full(n, i), k + cl.row, rr])
        cols = np.concatenate([np.arange(n), cl.col, cc])
        vals = np.concatenate([np.ones(n), cl.data, np.ones(len(rr))])
        a = sp.csc_matrix((vals, (rows, cols)), shape=(nrow, n))
        a.sort_indices()
        h.addCols(n, -cost.astype(float), np.zeros(n), np.ones(n), int(a.nnz),
                  a.indptr[:-1].astype(np.int32), a.indices.astype(np.int32),
                  a.data.astype(float))
    wz = team.w2 * team.z
    seen = [set() for _ in range(m)]
    npat = 0
    # start: the pattern of every pool column (each robot's column c with the others' 0th),
    # which holds the incumbent's (column 0 of every robot)
    for q in range(m):
        rob = cr.robots[q]
        if not rob:
            continue
        pats = _first_patterns(cr, logs, start, q)
        npat += _add_cell_patterns(h, q, np.array(pats, dtype=np.int32), cr, wz[q], seen[q])
    rounds, value, upper = 0, np.nan, np.nan
    while rounds < max_rounds:
        h.run()
        rounds += 1
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            raise RuntimeError("strengthened LP: " + h.modelStatusToString(h.getModelStatus()))
        y = np.asarray(h.getSolution().row_dual)
        value = -float(h.getInfo().objective_function_value)
        added, slack = 0, 0.0
        for q in range(m):
            rob = cr.robots[q]
            if not rob:
                continue
            duals = [np.where(r >= 0, y[np.maximum(r, 0)], 0.0) for r in cr.rows[q]]
            pats, low = price_patterns(cr.levels[q], duals, wz[q], 4)
            red = low - wz[q] - y[cr.conv0 + q]
            if red < -_TOL:
                slack += red
                added += _add_cell_patterns(h, q, pats, cr, wz[q], seen[q])
        upper = value - slack
        npat += added
        print(f"    LP {rounds}: {value:.5f} (upper end {upper:.5f}), {added} patterns added",
              flush=True)
        if not added:
            break
    return value, upper, rounds, npat


def moment_lp(team, pool, start: dict, max_rounds: int = 400) -> tuple[float, float, int]:
    """The LP over the pool's columns where each shared cell's certainty is the closure
    under robot-level first moments: patterns ``mu_{q,P}`` over the robots' pool levels at
    q with ``sum_P mu l_{P_i} = sum_c log F_c(q) x_c`` (free multiplier ``lam_{q,i}``) and
    ``sum_P mu (1 - exp l_{P_i}) <= sum_c g_c(q) x_c`` (``sig_{q,i} >= 0``).  Its
    Lagrangian dual is the bound with robot-specific log-sum and union multipliers.
    ``(value, upper end, LPs)``."""
    import highspy

    from saropt.solvers.highs_engine import new_highs

    k, nv, m = team.size, len(team.victims), team.n_cells
    coefs = [team.coefficients(i, pool.cols[i]) for i in range(k)]
    logs = [c[1].tocsr() for c in coefs]
    cr = _CellRows(team, logs, k + nv)
    pair = {}          # (q, robot) -> first of its two rows
    row = k + nv
    for q in range(m):
        for i in cr.robots[q]:
            pair[q, i] = row
            row += 2
    conv0 = row
    nrow = conv0 + m
    inf = highspy.kHighsInf
    sensed = np.array([bool(r) for r in cr.robots], dtype=float)
    two = np.tile([0.0, 0.0], (conv0 - k - nv) // 2)
    two_up = np.tile([0.0, inf], (conv0 - k - nv) // 2)
    lo = np.concatenate([np.ones(k), np.full(nv, -inf), two, sensed])
    up = np.concatenate([np.ones(k), np.ones(nv), two_up, sensed])
    h = new_highs(verbose=False)
    h.setOptionValue("solver", "simplex")
    h.setOptionValue("presolve", "off")
    h.addRows(nrow, lo, up, 0, np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros(0))
    for i in range(k):
        cost, log_coef, det_coef, claims = coefs[i]
        n = len(cost)
        lc, dc = log_coef.tocoo(), det_coef.tocoo()
        base = np.array([pair.get((q, i), -1) for q in range(m)])
        cl = sp.coo_matrix(claims)
        rows = np.concatenate([np.full(n, i), k + cl.row, base[lc.row], base[dc.row] + 1])
        cols = np.concatenate([np.arange(n), cl.col, lc.col, dc.col])
        vals = np.concatenate([np.ones(n), cl.data, lc.data, dc.data])
        a = sp.csc_matrix((vals, (rows, cols)), shape=(nrow, n))
        a.sum_duplicates()
        a.sort_indices()
        h.addCols(n, -cost.astype(float), np.zeros(n), np.ones(n), int(a.nnz),
                  a.indptr[:-1].astype(np.int32), a.indices.astype(np.int32),
                  a.data.astype(float))
    wz = team.w2 * team.z
    seen = [dict() for _ in range(m)]

    def add(q, pats):
        fresh = [p for p in np.asarray(pats, dtype=np.int32) if p.tobytes() not in seen[q]]
        if not fresh:
            return 0
        for p in fresh:
            seen[q][p.tobytes()] = 1
        pats = np.array(fresh, dtype=np.int32)
        n, r = pats.shape
        lv = np.stack([cr.levels[q][j][pats[:, j]] for j in range(r)], axis=1)
        rows = np.array([[pair[q, i], pair[q, i] + 1] for i in cr.robots[q]]).ravel()
        rows = np.concatenate([rows, [conv0 + q]]).astype(np.int32)
        vals = np.hstack([np.stack([-lv, np.expm1(lv)], axis=2).reshape(n, 2 * r),
                          np.ones((n, 1))])
        h.addCols(n, wz[q] * np.expm1(lv.sum(axis=1)), np.zeros(n), np.full(n, inf),
                  int(vals.size), (np.arange(n) * (2 * r + 1)).astype(np.int32),
                  np.tile(rows, n), vals.ravel())
        return n

    for q in range(m):
        rob = cr.robots[q]
        if not rob:
            continue
        pats = _first_patterns(cr, logs, start, q)
        add(q, pats)
    rounds, value, upper = 0, np.nan, np.nan
    while rounds < max_rounds:
        h.run()
        rounds += 1
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            raise RuntimeError("moment LP: " + h.modelStatusToString(h.getModelStatus()))
        y = np.asarray(h.getSolution().row_dual)
        value = -float(h.getInfo().objective_function_value)
        added, slack = 0, 0.0
        for q in range(m):
            rob = cr.robots[q]
            if not rob:
                continue
            duals = [y[pair[q, i]] * lv + y[pair[q, i] + 1] * -np.expm1(lv)
                     for i, lv in zip(rob, cr.levels[q])]
            pats, low = price_patterns(cr.levels[q], duals, wz[q], 4)
            red = low - wz[q] - y[conv0 + q]
            if red < -_TOL:
                slack += red
                added += add(q, pats)
        upper = value - slack
        print(f"    moment LP {rounds}: {value:.5f} (upper end {upper:.5f}), {added} patterns",
              flush=True)
        if not added:
            break
    return value, upper, rounds


def _first_patterns(cr: _CellRows, logs, start: dict, q: int) -> list[list[int]]:
    """Cell q's first patterns (level index per robot of the cell): each pool level of one
    robot with the others at level 0, the solution's levels (column 0 of every robot), and
    the patterns ``start`` holds for the cell."""
    rob, levels = cr.robots[q], cr.levels[q]
    zero = [int(np.searchsorted(lv, 0.0)) for lv in levels]
    pats = []
    for j, i in enumerate(rob):
        col = np.round(logs[i][q].toarray().ravel() / _ROUND) * _ROUND
        for c in np.unique(np.searchsorted(levels[j], col)):
            p = list(zero)
            p[j] = int(c)
            pats.append(p)
    pats.append([int(np.searchsorted(levels[j], np.round(logs[i][q, 0] / _ROUND) * _ROUND))
                 for j, i in enumerate(rob)])
    if q in start:
        srob, vals = start[q]
        for row in vals:
            p = list(zero)
            for t, i in enumerate(srob):
                j = rob.index(i)
                p[j] = int(np.searchsorted(levels[j], row[t]))
            pats.append(p)
    return pats


def _add_cell_patterns(h, q: int, pats: np.ndarray, cr: _CellRows, wz: float,
                       seen: set) -> int:
    """Add cell q's patterns not in ``seen``; how many."""
    fresh = [p for p in pats if p.tobytes() not in seen]
    if not fresh:
        return 0
    for p in fresh:
        seen.add(p.tobytes())
    pats = np.array(fresh, dtype=np.int32)
    n, r = pats.shape
    s = np.zeros(n)
    rows, vals, starts = [], [], []
    for t in range(n):
        starts.append(len(rows))
        for j in range(r):
            s[t] += cr.levels[q][j][pats[t, j]]
            row = cr.rows[q][j][pats[t, j]]
            if row >= 0:
                rows.append(row)
                vals.append(-1.0)
        rows.append(cr.conv0 + q)
        vals.append(1.0)
    cost = -wz * -np.expm1(s)
    h.addCols(n, cost, np.zeros(n), np.full(n, np.inf), len(rows),
              np.array(starts, dtype=np.int32), np.array(rows, dtype=np.int32),
              np.array(vals, dtype=float))
    return n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("problems", nargs="+", type=Path)
    ap.add_argument("--lp", action="store_true",
                    help="also solve the strengthened LPs over the pool (slow: minutes to "
                         "hours on a 10-robot group)")
    args = ap.parse_args()
    for p in args.problems:
        if not p.is_file():
            print(f"bench_team_coupling: no such problem file: {p}", file=sys.stderr)
            sys.exit(2)
    for p in args.problems:
        diagnose(p, args.lp)


def _incumbent_value(team, pool) -> float:
    """The exact value on the group of the solution's paths (column 0 of every robot)."""
    total, ell = 0.0, np.zeros(team.n_cells)
    for k in range(team.size):
        cost, log_coef, _, _ = team.coefficients(k, pool.cols[k].subset(np.array([0])))
        total += float(cost[0])
        ell += log_coef.toarray().ravel()
    return total + float((team.w2 * team.z * -np.expm1(ell)).sum())


def diagnose(path: Path, strengthened: bool) -> None:
    """Print the numbers of the module docstring for every large group of one problem."""
    global _MOMENTS
    for team, pool, gen in converged_groups(path):
        lr = gen.best.bound
        print(f" group of {team.size} robots, {team.n_cells} shared cells, pool "
              f"{[len(c) for c in pool.cols]}: LR {lr:.5f} (converged {gen.converged}), "
              f"the solution's paths worth {_incumbent_value(team, pool):.5f} on the group",
              flush=True)
        start = {}
        for moments, label in ((True, "first moments"), (False, "full marginals")):
            _MOMENTS = moments
            t0 = time.process_time()
            lp_cert, clos, clos_hi, coupled, got = _closure_at_weights(team, pool, gen)
            start = got or start
            print(f"  closure at the LP weights ({label}): certainty {lp_cert:.5f} -> "
                  f"[{clos:.5f}, {clos_hi:.5f}]; the LP's columns at their weights are worth "
                  f"at most {lr - lp_cert + clos_hi:.5f} ({coupled} coupled cells, "
                  f"{time.process_time() - t0:.1f} s)", flush=True)
        if strengthened:
            for name, fn in (("first moments", moment_lp), ("full marginals", strengthened_lp)):
                t0 = time.process_time()
                got = fn(team, pool, start)
                print(f"  strengthened LP over the pool ({name}): [{got[0]:.5f}, "
                      f"{got[1]:.5f}] ({got[2]} LPs, {time.process_time() - t0:.1f} s)",
                      flush=True)


if __name__ == "__main__":
    main()
