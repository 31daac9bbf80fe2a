"""Path columns: one robot's paths with their exact stand-alone values, claims and footprints.

A path of robot i is simple, starts at p_0, has at most H 8-neighbour moves and
stays off known obstacles (constraints (12a), (12b), (12d)).  Its *stand-alone
value*

    a_i(P) = w1 * g(P) / G  +  w2 * sum_q z_q (1 - F_i(P)(q)),
    F_i(P)(q) = prod_{c in P after p_0} sigma_i(c, q)          (eq. 1-3)

is what J (objective (11), normalised as in
:mod:`~saropt.formulations.evaluator`) would be if robot i moved alone: its grade
(10) plus the certainty it adds.  ``1 - F_i(P)(q)`` is P's *detection probability*
at cell q, its sensing footprint.  The certainty part depends on P's cell set
alone and the claims on victims (constraint (12c)) on the cell set (hard) or on
which meeting bounds exceed epsilon (chance), so of all orders of one cell set
with the same claims only the best-graded one can be in an optimum.

Everything is computed in a robot-local window (:class:`RobotWindow`): the cells
within H moves of p_0 plus the sensor's reach, with z = 0 outside the grid.  The
``paths`` backend (``saropt.solvers.paths``) enumerates the columns; this module
only defines them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from saropt.errors import InternalError
from saropt.formulations.evaluator import grade_scale
from saropt.formulations.path_claims import CHANCE_TOL, ClaimRule, claim_rule, pack_bits
from saropt.formulations.problem import SupervisorProblem
from saropt.world.sensor import stencil

__all__ = ["RobotPaths", "RobotWindow", "columns_of", "concat_columns", "robot_window"]


@dataclass(frozen=True, eq=False)
class RobotWindow:
    """Robot ``robot``'s local window and the maps on it (flat window ids ``w``).

    Window cell ``w = (x - origin[0]) * width + (y - origin[1])``; ``start`` is
    p_0's id; ``free`` marks cells inside the grid and off known obstacles;
    ``z``, ``rho`` the scan uncertainty and the robot's priority (0 outside the
    grid); ``cell_of`` the global flat id ``x * Ly + y`` (-1 outside the grid);
    ``box_bit`` a cell's index in the box of cells within H moves of p_0 (-1
    outside it); ``offsets``, ``sigma``, ``log_sigma``, ``weight = 1 - sigma`` the
    sensor stencil (eq. 3); ``victim_bits`` ``(W, words)`` the relevant victims whose
    cell each window cell is (hard version); ``pi`` ``(R, H + 1, W)`` their
    distributions on the window (chance).  ``scan_log`` ``(W, W)`` sparse: row c is
    ``log sigma_i`` of a scan from c on every cell (box cells only), so that
    ``log F_i(P)`` is a sum of rows.  ``grade_weight`` is ``w1 / G``; ``w2``, ``c1``,
    ``c2``, ``lam`` the objective's and the grade's (10) constants.
    """

    robot: int
    horizon: int
    origin: tuple[int, int]
    width: int
    start: int
    free: np.ndarray
    z: np.ndarray
    rho: np.ndarray
    cell_of: np.ndarray
    box_bit: np.ndarray
    offsets: np.ndarray
    sigma: np.ndarray
    log_sigma: np.ndarray
    weight: np.ndarray
    rule: ClaimRule
    victim_bits: np.ndarray
    pi: np.ndarray | None
    scan_log: sp.csr_matrix
    grade_weight: float
    w2: float
    c1: float
    c2: float
    lam: float

    @property
    def size(self) -> int:
        return self.width * self.width

    @property
    def margin(self) -> int:
        """Cells of the window beyond the box of cells within H moves, on each side."""
        return (self.width - 1) // 2 - self.horizon

    def xy(self, w: np.ndarray) -> np.ndarray:
        """Global ``(x, y)`` cells of window ids ``w`` (any shape, trailing axis 2)."""
        w = np.asarray(w)
        return np.stack([w // self.width + self.origin[0], w % self.width + self.origin[1]],
                        axis=-1)

    def window_ids(self, cells: np.ndarray) -> np.ndarray:
        """Window ids of global ``(x, y)`` cells (which must lie in the window)."""
        cells = np.asarray(cells, dtype=int).reshape(-1, 2)
        return (cells[:, 0] - self.origin[0]) * self.width + cells[:, 1] - self.origin[1]


def _victim_maps(problem: SupervisorProblem, rule: ClaimRule, origin: tuple[int, int],
                 width: int, inside: np.ndarray, cell_of: np.ndarray):
    """``(victim_bits, pi)`` of a window (see :class:`RobotWindow`)."""
    size = width * width
    h = int(problem.horizon)
    victim_bits = np.zeros((size, rule.words), dtype=np.uint64)
    pi = None
    if rule.n:
        if rule.chance:
            pi = np.zeros((rule.n, h + 1, size))
            flat_in = np.flatnonzero(inside.ravel())
            pi[:, :, flat_in] = rule.pi.reshape(rule.n, h + 1, -1)[:, :, cell_of[flat_in]]
        else:
            wx, wy = rule.cells[:, 0] - origin[0], rule.cells[:, 1] - origin[1]
            ok = (wx >= 0) & (wx < width) & (wy >= 0) & (wy < width)
            bits = np.zeros((size, rule.n), dtype=bool)
            bits[(wx * width + wy)[ok], np.flatnonzero(ok)] = True
            victim_bits = pack_bits(bits, rule.words)
    return victim_bits, pi


def robot_window(problem: SupervisorProblem, robot: int,
                 rule: ClaimRule | None = None) -> RobotWindow:
    """Robot ``robot``'s :class:`RobotWindow` (``rule`` defaults to :func:`claim_rule`)."""
    rule = claim_rule(problem) if rule is None else rule
    h = int(problem.horizon)
    st = stencil(float(problem.radius[robot]), float(problem.eta[robot]))
    margin = max(st.half, 1)
    width = 2 * (h + margin) + 1
    sx, sy = (int(v) for v in problem.starts[robot])
    ox, oy = sx - h - margin, sy - h - margin
    lx, ly = problem.shape
    gx = np.arange(width)[:, None] + ox
    gy = np.arange(width)[None, :] + oy
    inside = (gx >= 0) & (gx < lx) & (gy >= 0) & (gy < ly)
    cx, cy = np.clip(gx, 0, lx - 1), np.clip(gy, 0, ly - 1)
    cx, cy = np.broadcast_to(cx, inside.shape), np.broadcast_to(cy, inside.shape)
    free = (inside & ~problem.obstacles[cx, cy]).ravel()
    z = np.where(inside, problem.z[cx, cy], 0.0).ravel()
    rho = np.where(inside, problem.priority[robot][cx, cy], 0.0).ravel()
    cell_of = np.where(inside, cx * ly + cy, -1).ravel()
    bx, by = gx - sx + h, gy - sy + h
    in_box = (bx >= 0) & (bx <= 2 * h) & (by >= 0) & (by <= 2 * h)
    box_bit = np.where(in_box, bx * (2 * h + 1) + by, -1).ravel()
    offsets = (st.dx * width + st.dy).astype(np.int64)
    sigma = np.array(st.sigma, dtype=float)
    log_sigma, weight = np.log(sigma), 1.0 - sigma
    victim_bits, pi = _victim_maps(problem, rule, (ox, oy), width, inside, cell_of)
    size = width * width
    box = np.flatnonzero(box_bit >= 0)
    keep = log_sigma != 0.0
    scan_log = sp.csr_matrix(
        (np.tile(log_sigma[keep], len(box)),
         (np.repeat(box, int(keep.sum())), (box[:, None] + offsets[keep][None, :]).ravel())),
        shape=(size, size))
    for a in (free, z, rho, cell_of, box_bit, offsets, sigma, log_sigma, weight, victim_bits):
        a.setflags(write=False)
    return RobotWindow(
        robot=robot, horizon=h, origin=(ox, oy), width=width,
        start=int((sx - ox) * width + sy - oy), free=free, z=z, rho=rho, cell_of=cell_of,
        box_bit=box_bit, offsets=offsets, sigma=sigma, log_sigma=log_sigma, weight=weight,
        rule=rule, victim_bits=victim_bits, pi=pi, scan_log=scan_log,
        grade_weight=problem.w1 / grade_scale(problem), w2=float(problem.w2),
        c1=float(problem.c1), c2=float(problem.c2), lam=float(problem.lam))


@dataclass(frozen=True, eq=False)
class RobotPaths:
    """Robot ``frame.robot``'s paths (columns), in an order their maker chose: the
    enumeration of the ``paths`` backend sorts them by stand-alone value, best first;
    :func:`columns_of` and :func:`concat_columns` keep the order given.

    ``cells`` ``(n, H + 1)`` window ids, padded with -1 after ``length`` cells;
    ``grade`` (10), ``gain`` the certainty the path adds alone, ``value`` a_i(P);
    ``claims`` ``(n, words)`` the relevant victims claimed (:mod:`path_claims`).

    Completeness: every path of the robot whose stand-alone value is at least
    ``threshold`` is here, up to de-duplication by cell set (its best-graded order
    is), unless ``complete`` is False (the enumeration stopped early); then no path
    outside the list has a value above ``unexplored_bound``.  ``nodes`` counts the
    prefixes the enumeration generated.
    """

    frame: RobotWindow
    cells: np.ndarray
    length: np.ndarray
    grade: np.ndarray
    gain: np.ndarray
    value: np.ndarray
    claims: np.ndarray
    threshold: float
    complete: bool
    unexplored_bound: float
    nodes: int

    def __len__(self) -> int:
        return len(self.value)

    @property
    def best_value(self) -> float:
        """The largest stand-alone value present (-inf if none)."""
        return float(self.value[0]) if len(self.value) else -np.inf

    @property
    def value_bound(self) -> float:
        """An upper bound on the stand-alone value of any path of the robot (paths not
        listed are below the threshold or, when incomplete, the unexplored bound)."""
        below = self.threshold if not len(self.value) else -np.inf
        return max(self.best_value, self.unexplored_bound, below)

    def path(self, k: int) -> np.ndarray:
        """Path ``k`` as global ``(l, 2)`` cells."""
        return self.frame.xy(self.cells[k, : self.length[k]])

    def scans(self, idx: np.ndarray) -> sp.csr_matrix:
        """``(len(idx), W)`` 0/1: the cells paths ``idx`` scan from (after p_0)."""
        cells = self.cells[np.asarray(idx, dtype=int), 1:]
        on = cells >= 0
        rows = np.nonzero(on)[0]
        return sp.csr_matrix((np.ones(len(rows)), (rows, cells[on])),
                             shape=(len(cells), self.frame.size))

    def log_factors(self, idx: np.ndarray, on: np.ndarray | None = None) -> np.ndarray:
        """``log F_i(P)`` for paths ``idx`` over the window (or its cells ``on``)."""
        table = self.frame.scan_log if on is None else self.frame.scan_log[:, on]
        return np.asarray((self.scans(idx) @ table).todense())

    def factors(self, idx: np.ndarray, on: np.ndarray | None = None) -> np.ndarray:
        """``F_i(P)`` (eq. 2 for this robot alone) for paths ``idx`` over the window (or ``on``)."""
        return np.exp(self.log_factors(idx, on))

    def footprints(self, idx: np.ndarray, on: np.ndarray | None = None) -> np.ndarray:
        """Detection probabilities ``1 - F_i(P)`` for paths ``idx`` over the window (or ``on``)."""
        return -np.expm1(self.log_factors(idx, on))

    def subset(self, keep: np.ndarray) -> RobotPaths:
        """The paths ``keep`` (indices, in the order given)."""
        keep = np.asarray(keep, dtype=int)
        return RobotPaths(self.frame, self.cells[keep], self.length[keep], self.grade[keep],
                          self.gain[keep], self.value[keep], self.claims[keep], self.threshold,
                          self.complete, self.unexplored_bound, self.nodes)


def _products(fr: RobotWindow, cells: np.ndarray) -> np.ndarray:
    """``F_i(P)`` over the window for paths given as window-id rows (-1 padded)."""
    n = len(cells)
    out = np.ones((n, fr.size))
    flat = out.ravel()
    rows = np.arange(n)[:, None] * fr.size
    for j in range(1, cells.shape[1]):
        on = np.flatnonzero(cells[:, j] >= 0)
        if not on.size:
            break
        pos = rows[on] + cells[on, j][:, None] + fr.offsets[None, :]
        flat[pos] *= fr.sigma
    return out



def columns_of(frame: RobotWindow, paths: list[np.ndarray]) -> RobotPaths:
    """Given paths of robot ``frame.robot`` (global ``(l, 2)`` cells, legal, at most H moves)
    as a :class:`RobotPaths` in the given order, with their grades, gains, values and claims."""
    fr = frame
    h = fr.horizon
    n = len(paths)
    cells = np.full((n, h + 1), -1, dtype=np.int32)
    length = np.zeros(n, dtype=np.int32)
    for k, p in enumerate(paths):
        w = fr.window_ids(p)
        if len(w) > h + 1 or (fr.box_bit[w] < 0).any():
            raise InternalError(f"path {k} of robot {fr.robot} is not within {h} moves of its start")
        cells[k, : len(w)] = w
        length[k] = len(w)
    on = cells >= 0
    safe = np.where(on, cells, 0)
    disc = fr.lam ** np.arange(h + 1)
    grade = -fr.c1 * length + fr.c2 * ((fr.rho[safe] * on) @ disc)
    gain = (1.0 - _products(fr, cells)) @ fr.z
    claims = np.zeros((n, fr.rule.words), dtype=np.uint64)
    if fr.rule.n:
        if fr.rule.chance:
            meet = np.zeros((n, fr.rule.n))
            for j in range(1, h + 1):
                sel = np.flatnonzero(on[:, j])
                meet[sel] += fr.pi[:, j, cells[sel, j]].T
            claims = pack_bits(meet > fr.rule.epsilon + CHANCE_TOL, fr.rule.words)
        else:
            for j in range(1, h + 1):
                sel = np.flatnonzero(on[:, j])
                claims[sel] |= fr.victim_bits[cells[sel, j]]
    return RobotPaths(frame=fr, cells=cells, length=length, grade=grade, gain=gain,
                      value=fr.grade_weight * grade + fr.w2 * gain, claims=claims,
                      threshold=-np.inf, complete=False, unexplored_bound=np.inf, nodes=0)


def concat_columns(parts: list[RobotPaths]) -> RobotPaths:
    """The columns of ``parts`` (of one robot) one after the other, in that order.

    The result is complete only as far as its first part is (its threshold and
    unexplored bound are the first part's).
    """
    head = parts[0]
    return RobotPaths(frame=head.frame,
                      cells=np.concatenate([p.cells for p in parts]),
                      length=np.concatenate([p.length for p in parts]),
                      grade=np.concatenate([p.grade for p in parts]),
                      gain=np.concatenate([p.gain for p in parts]),
                      value=np.concatenate([p.value for p in parts]),
                      claims=np.concatenate([p.claims for p in parts]),
                      threshold=head.threshold, complete=head.complete,
                      unexplored_bound=head.unexplored_bound, nodes=sum(p.nodes for p in parts))
