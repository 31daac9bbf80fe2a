"""The time-expanded binary model of the supervisory program (eq. 11-12) over grid moves.

Variables (one vector ``y`` of length ``n_vars``, all binary):

- ``x[i, j, p]`` for robot i, step ``j = 1..H`` and every cell p that robot i can
  reach from its start in at most j moves (8-neighbourhood, off known obstacles,
  never back on its start, which is fixed at ``j = 0``): "robot i is at p after j
  moves".  Columns ``0 .. n_x - 1``; the maps ``x_robot, x_step, x_cell`` give
  (i, j, flat cell ``x * Ly + y``) of every column and :meth:`TimeExpandedModel.x_col`
  the inverse.
- ``b[i, v]`` (chance version only) for the (robot, victim) pairs listed in
  ``chance_pairs``: "robot i may meet victim v with probability above epsilon".
  Columns ``n_x .. n_vars - 1``.

Visit indicators ``n[i, p] = sum_j x[i, j, p]`` are the linear image ``n = S @ y``
(``visit_matrix``, ``n_visit x n_vars``); ``visit_robot, visit_cell`` name its rows.

Linear constraints ``row_lower <= A @ y <= row_upper`` (``row_groups`` names the
row ranges):

- ``one_cell``: ``sum_p x[i, j, p] <= 1`` -- at most one cell per robot and step;
- ``predecessor``: ``x[i, j, p] <= sum_{p' in N(p)} x[i, j-1, p']`` for ``j >= 2``
  (for j = 1 the reachable cells are the start's neighbours).  A path thus has
  variable length: it ends at the first step with no cell chosen, and stays ended;
- ``simple``: ``n[i, p] <= 1`` -- no cell twice on a robot's path (only for cells
  that appear in two or more steps);
- ``victim``: hard exclusivity, ``sum_i n[i, q] <= 1`` for every known victim's
  last-seen cell q that two or more robots can reach (only when ``chance_epsilon``
  is None);
- ``chance_link``: ``m_iv - (mbig_iv - rhs) * b_iv <= rhs`` with the meeting bound
  ``m_iv = sum_{j,p} pi_v(j, p) x[i, j, p]``, ``rhs = max(epsilon - CHANCE_MARGIN, 0)``
  and ``mbig_iv`` the largest ``m_iv`` any path can reach;
- ``chance_one``: ``sum_i b_iv <= 1``.

Pairs whose ``mbig_iv <= rhs`` cannot exceed epsilon and get no binary; a victim
with fewer than two such robots gets no rows.  Entries ``pi_v(j, p) < pi_cutoff``
(default 1e-12) are dropped: a path meets at most one cell per step, so the dropped
mass is below ``H * pi_cutoff``, far under the evaluator's 1e-9 feasibility
tolerance.  ``CHANCE_MARGIN`` (1e-6, the solvers' feasibility tolerance) keeps a
solution at the edge of the solver tolerance feasible for the exact check; it
excludes only paths with ``m_iv`` within 1e-6 below epsilon.

Objective, maximised (the evaluator's J, normalised or not)::

    J(y) = objective_const + objective_linear @ y
           + certainty_weight * sum_q z_q * (1 - exp(L_q(y))),   L = sensing @ y

- grade term: ``sum_i g(P_i) = grade_const + grade_coef @ y`` exactly, with
  ``grade_const = sum_i (c2 * rho_i(p_0) - c1)`` (the start cell counts in the path
  length l and in eps with ``lambda**0``) and ``grade_coef = c2 * lam**j * rho_i(p) - c1``
  for x[i, j, p]; ``objective_linear = grade_coef * w1 / G`` (G of the evaluator);
- certainty term: for every cell q in ``sensed_cells`` (flat ids; ``z_sensed`` their
  uncertainty) ``L_q = sum_{i,p} n[i, p] log sigma_i(q | robot at p)`` so
  ``z_pred(q) = z_q exp(L_q)``.  ``sensing_visit`` is that matrix over visit
  indicators (``n_sensed x n_visit``) and ``sensing = sensing_visit @ visit_matrix``
  the same over ``y``.  ``L_lower[q]`` is a lower bound on ``L_q`` over all feasible
  y (each robot visits at most H cells).  Cells outside ``sensed_cells`` keep their
  uncertainty.

Truncation (``sensing_cutoff``, default 1e-9): sensing entries with
``|log sigma| < sensing_cutoff`` are dropped, and cells whose largest possible gain
``z_q (1 - exp(L_lower[q]))`` is below ``sensing_cutoff`` (in particular ``z_q = 0``)
are left out.  The model's J then differs from the evaluator's by at most
``truncation_error`` (>= 0; the model's J is never above the exact one by more than
0 and never below it by more than this), computed per problem as ``w2 * sum_q z_q min(1, D_q)`` (``D_q`` = H times the
largest dropped ``|log sigma|`` per robot, summed over robots) plus the largest
gain of the left-out cells.  A solver that reports an upper bound from this model
adds ``truncation_error`` to keep the bound valid.

Other attributes: ``distance`` (N, Lx, Ly) moves from each start (-1 beyond H);
``x_visit`` (visit row of every x column); ``meeting`` / ``meeting_pairs`` (the
``m_iv`` rows over x for every (robot, victim) pair, chance version);
``chance_rhs``; ``col_lower, col_upper, integrality`` of y;
``n_x, n_vars, n_visit, n_sensed, n_rows``.  Methods: ``x_col, encode, decode,
visits, log_certainty, certainty_gain, objective, predicted_uncertainty,
violations, is_feasible, arc_pairs`` (moves for an arc-flow formulation, which
relaxes much tighter than the "predecessor" rows), ``size``.

Size for the default problem (2 robots, 40 x 25, ~10 % obstacles, H = 6, radii 6 and
4, robots a few cells apart): about 800-850 x-variables, 300 visit indicators,
450-470 sensed cells, 1050-1080 rows (6.5k nonzeros) and 24k sensing entries; at
H = 8: 1.7-1.8k x, 490-520 visits, 540-570 cells, 2.1-2.2k rows (see ``size()``;
benchmarks/bench_milp.py prints it).  With the default cut-off no entry of radii
<= 6 is dropped (the smallest ``|log sigma|``, at the rim of radius 6, is 1.1e-3)
and ``truncation_error`` is 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from saropt.formulations.evaluator import grade_scale
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.victim_spread import NEIGHBOURS, position_distributions

from saropt.world.sensor import stencil

__all__ = ["CHANCE_MARGIN", "TimeExpandedModel", "reachable_distance"]

CHANCE_MARGIN = 1e-6


def reachable_distance(obstacles: np.ndarray, start: tuple[int, int], max_moves: int) -> np.ndarray:
    """Moves needed to reach every cell from ``start`` (8-neighbourhood, around obstacles).

    ``-1`` for cells not reachable within ``max_moves``; the start has 0.
    """
    lx, ly = obstacles.shape
    dist = np.full((lx, ly), -1, dtype=int)
    dist[start] = 0
    frontier = np.zeros((lx, ly), dtype=bool)
    frontier[start] = True
    free = ~obstacles
    for d in range(1, max_moves + 1):
        grown = np.zeros_like(frontier)
        for dx, dy in NEIGHBOURS:
            xs = slice(max(dx, 0), lx + min(dx, 0))
            xd = slice(max(-dx, 0), lx + min(-dx, 0))
            ys = slice(max(dy, 0), ly + min(dy, 0))
            yd = slice(max(-dy, 0), ly + min(-dy, 0))
            grown[xs, ys] |= frontier[xd, yd]
        frontier = grown & free & (dist < 0)
        if not frontier.any():
            break
        dist[frontier] = d
    return dist


@dataclass(frozen=True)
class _Rows:
    rows: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


class TimeExpandedModel:
    """Binary position variables, linear constraints and the objective's structure of a problem.

    See the module docstring for the variables, the rows, the objective and the
    cut-offs.  All arrays are read-only numpy arrays or scipy CSR matrices.
    """

    def __init__(self, problem: SupervisorProblem, sensing_cutoff: float = 1e-9,
                 pi_cutoff: float = 1e-12) -> None:
        self.problem = problem
        self.sensing_cutoff = float(sensing_cutoff)
        self.pi_cutoff = float(pi_cutoff)
        self.n_robots = problem.n_robots
        self.horizon = int(problem.horizon)
        self.shape = problem.shape
        self._build_x()
        self._build_visits()
        self._build_sensing()
        self._build_grade()
        self._build_rows()

    # ------------------------------------------------------------------ variables
    def _build_x(self) -> None:
        p = self.problem
        lx, ly = self.shape
        h = self.horizon
        self.distance = np.stack([
            reachable_distance(p.obstacles, (int(s[0]), int(s[1])), h) for s in p.starts
        ]) if self.n_robots else np.zeros((0, lx, ly), dtype=int)
        robots, steps, cells = [], [], []
        for i in range(self.n_robots):
            flat = self.distance[i].ravel()
            for j in range(1, h + 1):
                layer = np.flatnonzero((flat >= 1) & (flat <= j))
                robots.append(np.full(layer.size, i))
                steps.append(np.full(layer.size, j))
                cells.append(layer)
        cat = (lambda a: np.concatenate(a).astype(int) if a else np.zeros(0, dtype=int))
        self.x_robot, self.x_step, self.x_cell = cat(robots), cat(steps), cat(cells)
        self.n_x = int(self.x_cell.size)
        # dense lookup (i, j, cell) -> column, -1 when absent
        self._x_lookup = np.full((self.n_robots, h + 1, lx * ly), -1, dtype=np.int64)
        self._x_lookup[self.x_robot, self.x_step, self.x_cell] = np.arange(self.n_x)

    def x_col(self, robot: int, step: int, cell: tuple[int, int]) -> int:
        """Column of x[robot, step, cell], or -1 if that cell is not reachable at that step."""
        if not 1 <= step <= self.horizon:
            return -1
        lx, ly = self.shape
        if not (0 <= cell[0] < lx and 0 <= cell[1] < ly):
            return -1
        return int(self._x_lookup[robot, step, cell[0] * ly + cell[1]])

    def _build_visits(self) -> None:
        key = self.x_robot * (self.shape[0] * self.shape[1]) + self.x_cell
        uniq, inv = np.unique(key, return_inverse=True)
        ncell = self.shape[0] * self.shape[1]
        self.visit_robot = (uniq // ncell).astype(int)
        self.visit_cell = (uniq % ncell).astype(int)
        self.n_visit = int(uniq.size)
        self.x_visit = inv.astype(int)  # visit row of every x column
        self._x_layers = np.bincount(inv, minlength=self.n_visit)

    # ------------------------------------------------------------------ sensing
    def _build_sensing(self) -> None:
        p = self.problem
        lx, ly = self.shape
        rows, cols, vals = [], [], []
        drop_q, drop_i, drop_v = [], [], []
        for i in range(self.n_robots):
            st = stencil(float(p.radius[i]), float(p.eta[i]))
            vis = np.flatnonzero(self.visit_robot == i)
            if vis.size == 0:
                continue
            px, py = np.divmod(self.visit_cell[vis], ly)
            qx = px[:, None] + st.dx[None, :]
            qy = py[:, None] + st.dy[None, :]
            coef = np.broadcast_to(st.log_sigma[None, :], qx.shape)
            vcol = np.broadcast_to(vis[:, None], qx.shape)
            ok = (qx >= 0) & (qx < lx) & (qy >= 0) & (qy < ly)
            q = (qx * ly + qy)[ok]
            c = coef[ok]
            v = vcol[ok]
            zq = p.z.ravel()[q]
            keep = (np.abs(c) >= self.sensing_cutoff) & (zq > 0)
            rows.append(q[keep])
            cols.append(v[keep])
            vals.append(c[keep])
            dropped = ~keep & (zq > 0)
            drop_q.append(q[dropped])
            drop_i.append(np.full(int(dropped.sum()), i))
            drop_v.append(np.abs(c[dropped]))
        cat = (lambda a, dt: np.concatenate(a).astype(dt) if a else np.zeros(0, dtype=dt))
        q_all, v_all, c_all = cat(rows, int), cat(cols, int), cat(vals, float)
        # lower bound on L_q: per robot the H most negative coefficients
        l_lower = np.zeros(lx * ly)
        if q_all.size:
            robot = self.visit_robot[v_all]
            order = np.lexsort((c_all, robot, q_all))
            qs, rs, cs = q_all[order], robot[order], c_all[order]
            grp = qs * max(self.n_robots, 1) + rs
            start = np.r_[0, np.flatnonzero(np.diff(grp)) + 1]
            rank = np.arange(qs.size) - np.repeat(start, np.diff(np.r_[start, qs.size]))
            top = rank < self.horizon
            np.add.at(l_lower, qs[top], cs[top])
        z = p.z.ravel()
        gain_max = z * (1.0 - np.exp(l_lower))
        sensed = np.flatnonzero(gain_max >= self.sensing_cutoff)
        # truncation error: dropped sensing entries plus left-out cells
        dq = cat(drop_q, int)
        d_per = np.zeros((max(self.n_robots, 1), lx * ly))
        if dq.size:
            np.maximum.at(d_per, (cat(drop_i, int), dq), cat(drop_v, float))
        d_total = self.horizon * d_per.sum(axis=0)
        left_out = np.setdiff1d(np.flatnonzero(gain_max > 0), sensed)
        err_cells = z * np.minimum(1.0, d_total)
        err = float(err_cells.sum() + gain_max[left_out].sum())
        self.truncation_error = float(self.problem.w2 * err)

        row_of = np.full(lx * ly, -1, dtype=np.int64)
        row_of[sensed] = np.arange(sensed.size)
        keep = row_of[q_all] >= 0
        self.sensed_cells = sensed.astype(int)
        self.n_sensed = int(sensed.size)
        self.z_sensed = z[sensed].copy()
        self.L_lower = l_lower[sensed].copy()
        self.sensing_visit = sp.csr_matrix(
            (c_all[keep], (row_of[q_all[keep]], v_all[keep])), shape=(self.n_sensed, self.n_visit)
        )
        self.sensing_visit.sum_duplicates()

    # ------------------------------------------------------------------ grade
    def _build_grade(self) -> None:
        p = self.problem
        ly = self.shape[1]
        starts = p.starts
        rho0 = p.priority[np.arange(self.n_robots), starts[:, 0], starts[:, 1]]
        self.grade_const = float(np.sum(p.c2 * rho0 - p.c1))
        xx, yy = np.divmod(self.x_cell, ly)
        rho = p.priority[self.x_robot, xx, yy]
        coef_x = p.c2 * p.lam ** self.x_step * rho - p.c1
        self.grade_scale = grade_scale(p)
        self.certainty_weight = float(p.w2)
        # constant of J: grade constant and the unchanged certainty (unnormalised form)
        const = p.w1 * self.grade_const / self.grade_scale
        if not p.normalise:
            const += p.w2 * float(p.z.size - p.z.sum())
        self.objective_const = float(const)
        self._grade_coef_x = coef_x

    # ------------------------------------------------------------------ rows
    def _build_rows(self) -> None:
        p = self.problem
        lx, ly = self.shape
        groups: list[tuple[str, _Rows]] = []
        nrow = 0

        def add(name: str, r: np.ndarray, c: np.ndarray, v: np.ndarray, lo: np.ndarray,
                up: np.ndarray) -> None:
            nonlocal nrow
            groups.append((name, _Rows(r + nrow, c, v, lo, up)))
            nrow += lo.size

        # one cell per (i, j)
        ij = self.x_robot * (self.horizon + 1) + self.x_step
        uniq, inv = np.unique(ij, return_inverse=True)
        add("one_cell", inv, np.arange(self.n_x), np.ones(self.n_x),
            np.full(uniq.size, -np.inf), np.ones(uniq.size))

        # predecessor: x[i,j,p] - sum_{p' in N(p)} x[i,j-1,p'] <= 0 for j >= 2
        sel = np.flatnonzero(self.x_step >= 2)
        r_l, c_l, v_l = [np.arange(sel.size)], [sel], [np.ones(sel.size)]
        px, py = np.divmod(self.x_cell[sel], ly)
        for dx, dy in NEIGHBOURS:
            qx, qy = px + dx, py + dy
            ok = (qx >= 0) & (qx < lx) & (qy >= 0) & (qy < ly)
            col = np.full(sel.size, -1, dtype=np.int64)
            col[ok] = self._x_lookup[self.x_robot[sel[ok]], self.x_step[sel[ok]] - 1,
                                     (qx * ly + qy)[ok]]
            hit = col >= 0
            r_l.append(np.flatnonzero(hit))
            c_l.append(col[hit])
            v_l.append(-np.ones(int(hit.sum())))
        add("predecessor", np.concatenate(r_l), np.concatenate(c_l), np.concatenate(v_l),
            np.full(sel.size, -np.inf), np.zeros(sel.size))

        # simple paths: n[i, p] <= 1 where p appears in two or more steps
        multi = np.flatnonzero(self._x_layers >= 2)
        row_of = np.full(self.n_visit, -1, dtype=np.int64)
        row_of[multi] = np.arange(multi.size)
        xs = np.flatnonzero(row_of[self.x_visit] >= 0)
        add("simple", row_of[self.x_visit[xs]], xs, np.ones(xs.size),
            np.full(multi.size, -np.inf), np.ones(multi.size))

        self.chance_pairs: list[tuple[int, int]] = []
        self.chance_rhs = 0.0
        self.meeting = sp.csr_matrix((0, self.n_x))
        self.meeting_pairs: list[tuple[int, int]] = []
        if p.n_victims and p.chance_epsilon is None:
            self._build_victims(add)
        self.n_vars = self.n_x
        if p.n_victims and p.chance_epsilon is not None:
            self._build_chance(add)

        self.n_rows = nrow
        names = [g[0] for g in groups]
        self.row_groups: dict[str, slice] = {}
        offset = 0
        for name, g in groups:
            self.row_groups[name] = slice(offset, offset + g.lower.size)
            offset += g.lower.size
        r = np.concatenate([g.rows for _, g in groups]) if groups else np.zeros(0, int)
        c = np.concatenate([g.cols for _, g in groups]) if groups else np.zeros(0, int)
        v = np.concatenate([g.vals for _, g in groups]) if groups else np.zeros(0)
        self.A = sp.csr_matrix((v, (r, c)), shape=(nrow, self.n_vars))
        self.row_lower = np.concatenate([g.lower for _, g in groups]) if names else np.zeros(0)
        self.row_upper = np.concatenate([g.upper for _, g in groups]) if names else np.zeros(0)
        self.col_lower = np.zeros(self.n_vars)
        self.col_upper = np.ones(self.n_vars)
        self.integrality = np.ones(self.n_vars, dtype=bool)
        self.grade_coef = np.zeros(self.n_vars)
        self.grade_coef[: self.n_x] = self._grade_coef_x
        self.objective_linear = self.problem.w1 * self.grade_coef / self.grade_scale
        s_rows = self.x_visit
        self.visit_matrix = sp.csr_matrix(
            (np.ones(self.n_x), (s_rows, np.arange(self.n_x))), shape=(self.n_visit, self.n_vars)
        )
        self.sensing = (self.sensing_visit @ self.visit_matrix).tocsr()

    def _build_victims(self, add) -> None:
        """Hard victim exclusivity (12c): at most one x on a victim's cell that two or more
        robots can reach."""
        p = self.problem
        ly = self.shape[1]
        cells = np.unique(p.victim_pos[:, 0] * ly + p.victim_pos[:, 1])
        r_l, c_l = [], []
        k = 0
        for q in cells:
            cols = np.flatnonzero(self.x_cell == q)
            if np.unique(self.x_robot[cols]).size >= 2:
                r_l.append(np.full(cols.size, k))
                c_l.append(cols)
                k += 1
        if k:
            rr, cc = np.concatenate(r_l), np.concatenate(c_l)
            add("victim", rr, cc, np.ones(cc.size), np.full(k, -np.inf), np.ones(k))

    def _build_chance(self, add) -> None:
        p = self.problem
        eps = float(p.chance_epsilon)
        pi = position_distributions(p.victim_pos, p.victim_age, p.obstacles,
                                    p.stay_probability, self.horizon)
        pi_flat = pi.reshape(p.n_victims, self.horizon + 1, -1)
        rhs = max(eps - CHANCE_MARGIN, 0.0)
        self.chance_rhs = rhs
        m_rows, m_cols, m_vals, pairs = [], [], [], []
        for v in range(p.n_victims):
            for i in range(self.n_robots):
                cols = np.flatnonzero(self.x_robot == i)
                val = pi_flat[v, self.x_step[cols], self.x_cell[cols]]
                keep = val >= self.pi_cutoff
                m_rows.append(np.full(int(keep.sum()), len(pairs)))
                m_cols.append(cols[keep])
                m_vals.append(val[keep])
                pairs.append((i, v))
        self.meeting_pairs = pairs
        self.meeting = sp.csr_matrix(
            (np.concatenate(m_vals), (np.concatenate(m_rows), np.concatenate(m_cols))),
            shape=(len(pairs), self.n_x),
        )
        # the largest m_iv a path reaches: at most one cell per step
        mbig = np.zeros(len(pairs))
        for k, (i, v) in enumerate(pairs):
            row = self.meeting.getrow(k)
            if row.nnz:
                steps = self.x_step[row.indices]
                best = np.zeros(self.horizon + 1)
                np.maximum.at(best, steps, row.data)
                mbig[k] = best.sum()
        chance_pairs, big = [], []
        for v in range(p.n_victims):
            ks = [k for k, (_, vv) in enumerate(pairs) if vv == v and mbig[k] > rhs]
            if len(ks) >= 2:
                for k in ks:
                    chance_pairs.append(pairs[k])
                    big.append(mbig[k])
        self.chance_pairs = chance_pairs
        nb = len(chance_pairs)
        self.n_vars = self.n_x + nb
        if nb == 0:
            return
        r_l, c_l, v_l = [], [], []
        for k, (i, v) in enumerate(chance_pairs):
            row = self.meeting.getrow(pairs.index((i, v)))
            r_l += [np.full(row.nnz, k), [k]]
            c_l += [row.indices, [self.n_x + k]]
            v_l += [row.data, [-(big[k] - rhs)]]
        add("chance_link", np.concatenate(r_l), np.concatenate(c_l).astype(int),
            np.concatenate(v_l), np.full(nb, -np.inf), np.full(nb, rhs))
        victims = sorted({v for _, v in chance_pairs})
        rr = [victims.index(v) for _, v in chance_pairs]
        add("chance_one", np.array(rr), self.n_x + np.arange(nb), np.ones(nb),
            np.full(len(victims), -np.inf), np.ones(len(victims)))

    # ------------------------------------------------------------------ evaluation
    def visits(self, y: np.ndarray) -> np.ndarray:
        """n = S @ y, the visit indicators."""
        return self.visit_matrix @ np.asarray(y, dtype=float)

    def log_certainty(self, y: np.ndarray) -> np.ndarray:
        """L_q = (sensing @ y)_q for every sensed cell."""
        return self.sensing @ np.asarray(y, dtype=float)

    def certainty_gain(self, y: np.ndarray) -> float:
        """sum_q z_q (1 - exp(L_q)): the certainty the paths add (in cells)."""
        return float(np.sum(self.z_sensed * -np.expm1(self.log_certainty(y))))

    def objective(self, y: np.ndarray) -> float:
        """J(y) as the module docstring writes it (exact up to ``truncation_error``)."""
        y = np.asarray(y, dtype=float)
        return float(self.objective_const + self.objective_linear @ y
                     + self.certainty_weight * self.certainty_gain(y))

    def predicted_uncertainty(self, y: np.ndarray) -> np.ndarray:
        """z_pred over the whole grid for y."""
        z = np.array(self.problem.z, dtype=float).ravel()
        z[self.sensed_cells] = self.z_sensed * np.exp(self.log_certainty(y))
        return z.reshape(self.shape)

    def violations(self, y: np.ndarray, tol: float = 1e-6) -> np.ndarray:
        """Indices of rows of A that y breaks by more than ``tol``."""
        ay = self.A @ np.asarray(y, dtype=float)
        return np.flatnonzero((ay < self.row_lower - tol) | (ay > self.row_upper + tol))

    def is_feasible(self, y: np.ndarray, tol: float = 1e-6) -> bool:
        """y binary (within tol) and within every row's bounds."""
        y = np.asarray(y, dtype=float)
        binary = bool(np.all(np.minimum(np.abs(y), np.abs(y - 1.0)) <= tol))
        return binary and self.violations(y, tol).size == 0

    # ------------------------------------------------------------------ paths
    def encode(self, paths: Sequence[np.ndarray]) -> np.ndarray:
        """The 0/1 vector y of ``paths`` (one ``(l, 2)`` array per robot, ``p_0`` first).

        ValueError if a path does not start at its robot's cell or uses a cell the
        model does not have at that step (too long, unreachable, an obstacle).  The
        chance binaries are set where the meeting bound exceeds the model's rhs.
        """
        if len(paths) != self.n_robots:
            raise ValueError(f"expected {self.n_robots} paths, got {len(paths)}")
        y = np.zeros(self.n_vars)
        for i, path in enumerate(paths):
            path = np.asarray(path, dtype=int).reshape(-1, 2)
            if len(path) == 0 or tuple(path[0]) != tuple(self.problem.starts[i]):
                raise ValueError(f"robot {i}: the path must start at {tuple(self.problem.starts[i])}")
            for j, cell in enumerate(path[1:], start=1):
                col = self.x_col(i, j, (int(cell[0]), int(cell[1])))
                if col < 0:
                    raise ValueError(f"robot {i}: cell {tuple(cell)} is not in the model at step {j}")
                y[col] = 1.0
        if self.chance_pairs:
            m = self.meeting @ y[: self.n_x]
            for k, pair in enumerate(self.chance_pairs):
                if m[self.meeting_pairs.index(pair)] > self.chance_rhs:
                    y[self.n_x + k] = 1.0
        return y

    def decode(self, y: np.ndarray) -> list[np.ndarray]:
        """The paths of a 0/1 (or near-0/1) vector: per step the cell with the largest x.

        A path ends at the first step where no x exceeds 1/2.
        """
        y = np.asarray(y, dtype=float)
        ly = self.shape[1]
        out = []
        for i in range(self.n_robots):
            cells = [tuple(int(c) for c in self.problem.starts[i])]
            for j in range(1, self.horizon + 1):
                cols = np.flatnonzero((self.x_robot == i) & (self.x_step == j))
                if cols.size == 0:
                    break
                k = cols[np.argmax(y[cols])]
                if y[k] <= 0.5:
                    break
                cells.append(divmod(int(self.x_cell[k]), ly))
            out.append(np.array(cells, dtype=int).reshape(-1, 2))
        return out

    def arc_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """The moves of the time-expanded graph as x-column pairs ``(tail, head)``.

        One pair per robot i, step ``j >= 2`` and neighbouring cells ``p'`` (step
        j - 1) and ``p`` (step j) that are both in the model.  Arc-flow variables
        ``f >= 0`` on them with ``x[i, j, p] = sum_in f`` and ``sum_out f <= x[i, j-1, p']``
        describe the same integer paths as the "predecessor" rows, with a tighter
        relaxation (a fractional path cannot split one unit of flow in two).
        """
        lx, ly = self.shape
        sel = np.flatnonzero(self.x_step >= 2)
        px, py = np.divmod(self.x_cell[sel], ly)
        heads, tails = [], []
        for dx, dy in NEIGHBOURS:
            qx, qy = px + dx, py + dy
            ok = (qx >= 0) & (qx < lx) & (qy >= 0) & (qy < ly)
            col = np.full(sel.size, -1, dtype=np.int64)
            col[ok] = self._x_lookup[self.x_robot[sel[ok]], self.x_step[sel[ok]] - 1,
                                     (qx * ly + qy)[ok]]
            hit = col >= 0
            heads.append(sel[hit])
            tails.append(col[hit])
        head = np.concatenate(heads)
        tail = np.concatenate(tails)
        order = np.lexsort((tail, head))
        return tail[order].astype(int), head[order].astype(int)

    def size(self) -> dict[str, int]:
        """Counts of variables, rows and nonzeros (for reports)."""
        return {
            "x": self.n_x,
            "chance_binaries": self.n_vars - self.n_x,
            "visit": self.n_visit,
            "sensed_cells": self.n_sensed,
            "rows": self.n_rows,
            "nnz_A": int(self.A.nnz),
            "nnz_sensing_visit": int(self.sensing_visit.nnz),
        }
