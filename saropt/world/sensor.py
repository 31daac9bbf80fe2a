"""The sensor model of the paper, eq. 1-4: how one scan shrinks the scan uncertainty.

`z = 1 - c` is the scan uncertainty of a cell.  A robot i at distance ``r`` from a
cell multiplies that cell's uncertainty by ``sigma_i`` (eq. 3); the robots' factors
multiply (eq. 2); the map update is ``z <- sigma * z`` (eq. 1) and ``c = 1 - z``
(eq. 4).  The formula is taken literally, including ``sign(0) = 0``: a cell at
exactly the perception radius gets half the contribution, and cells beyond it none.

Note on ``eta``: eq. 3 gives ``sigma_i = eta_i`` at the robot's own cell, so an
``eta`` close to 0 is the *accurate* sensor and ``eta = 1`` learns nothing.  The
paper's prose says the opposite; saropt follows the equation (as does its case
study, where robot 1 with ``eta = 0.1`` is "the more accurate one").
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = [
    "ScanPlans",
    "Sensor",
    "Stencil",
    "Window",
    "apply_scan",
    "perception_mask",
    "scan_window",
    "sigma_field",
    "sigma_of_distance",
    "stencil",
]


@dataclass(frozen=True)
class Sensor:
    """A robot's sensor: perception radius ``r_p`` (cells) and reduction rate ``eta`` in (0, 1]."""

    radius: float
    eta: float


def sigma_of_distance(r: np.ndarray | float, radius: float, eta: float) -> np.ndarray:
    """sigma_i as a function of the distance ``r`` to the robot (eq. 3, literal sign)."""
    r = np.asarray(r, dtype=float)
    return 1.0 - (1.0 - eta) * np.exp(-r) * (1.0 - np.sign(r - radius)) / 2.0  # eq. 3


@dataclass(frozen=True)
class Stencil:
    """The non-trivial part of one sensor's sigma_i around the robot.

    ``dx, dy`` are the offsets of every cell with ``r <= radius`` (the perception
    field), ``sigma`` their eq. 3 factor, ``log_sigma`` its logarithm.
    """

    dx: np.ndarray
    dy: np.ndarray
    r: np.ndarray
    sigma: np.ndarray
    log_sigma: np.ndarray
    half: int


@lru_cache(maxsize=64)
def stencil(radius: float, eta: float) -> Stencil:
    """The offsets within the perception radius and their sigma_i (cached per sensor)."""
    half = int(np.floor(radius))
    ax = np.arange(-half, half + 1)
    gx, gy = np.meshgrid(ax, ax, indexing="ij")
    r = np.hypot(gx, gy)
    inside = r <= radius
    dx, dy, rr = gx[inside], gy[inside], r[inside]
    sig = sigma_of_distance(rr, radius, eta)
    for a in (dx, dy, rr, sig):
        a.setflags(write=False)
    log_sig = np.log(sig)
    log_sig.setflags(write=False)
    return Stencil(dx=dx, dy=dy, r=rr, sigma=sig, log_sigma=log_sig, half=half)


@dataclass(frozen=True)
class Window:
    """The stencil as a dense ``(2 half + 1)^2`` square: sigma_i inside the field, exactly 1 outside.

    Multiplying a map's square around the robot by ``sigma`` is eq. 1 for one robot:
    the cells outside the field are multiplied by 1.0, which leaves them bit for bit
    unchanged.  ``field`` marks the perception field E_i in the square.
    """

    half: int
    sigma: np.ndarray
    field: np.ndarray


@lru_cache(maxsize=64)
def _window(radius: float, eta: float) -> Window:
    st = stencil(radius, eta)
    n = 2 * st.half + 1
    sigma = np.ones((n, n))
    sigma[st.dx + st.half, st.dy + st.half] = st.sigma
    field = np.zeros((n, n), dtype=bool)
    field[st.dx + st.half, st.dy + st.half] = True
    sigma.setflags(write=False)
    field.setflags(write=False)
    return Window(half=st.half, sigma=sigma, field=field)


def scan_window(pos: tuple[int, int], sensor: Sensor, shape: tuple[int, int]):
    """Where one scan from ``pos`` acts on a map of ``shape``, clipped to the grid.

    Returns ``(sx, sy, sigma, field)``: the slices of the map, and the same-shaped
    parts of the sensor's :class:`Window` (sigma_i of eq. 3, and the field E_i).
    """
    w = _window(float(sensor.radius), float(sensor.eta))
    h = w.half
    x, y = int(pos[0]), int(pos[1])
    x0, x1 = max(x - h, 0), min(x + h + 1, shape[0])
    y0, y1 = max(y - h, 0), min(y + h + 1, shape[1])
    a, b = x0 - x + h, y0 - y + h
    inner = (slice(a, a + x1 - x0), slice(b, b + y1 - y0))
    return slice(x0, x1), slice(y0, y1), w.sigma[inner], w.field[inner]


def _clip(st: Stencil, pos: tuple[int, int], shape: tuple[int, int]):
    x = pos[0] + st.dx
    y = pos[1] + st.dy
    ok = (x >= 0) & (x < shape[0]) & (y >= 0) & (y < shape[1])
    return x[ok], y[ok], ok


def sigma_field(shape: tuple[int, int], pos: tuple[int, int], sensor: Sensor) -> np.ndarray:
    """sigma_i over the whole grid for a robot at ``pos`` (eq. 3); 1 outside the field."""
    out = np.ones(shape)
    st = stencil(float(sensor.radius), float(sensor.eta))
    x, y, ok = _clip(st, pos, shape)
    out[x, y] = st.sigma[ok]
    return out


def apply_scan(z: np.ndarray, pos: tuple[int, int], sensor: Sensor) -> None:
    """In place: one robot scans from ``pos``; ``z <- sigma_i * z`` (eq. 1, one factor of eq. 2)."""
    sx, sy, sigma, _ = scan_window(pos, sensor, z.shape)
    z[sx, sy] *= sigma


def perception_mask(shape: tuple[int, int], pos: tuple[int, int], radius: float) -> np.ndarray:
    """Boolean map of the perception field E_i: cells with ``r <= r_p``."""
    mask = np.zeros(shape, dtype=bool)
    st = stencil(float(radius), 0.5)
    x, y, _ = _clip(st, pos, shape)
    mask[x, y] = True
    return mask


class ScanPlans:
    """Where each robot's scan acts from each cell, for the stepper's fast path.

    :meth:`plan` ``(i, cell)`` (``cell`` flat, ``x * Ly + y``): the flat cells of robot
    i's perception field E_i from ``cell``, clipped to the grid, the same cells in the
    robot-major stack of the robots' own maps (``i * Lx * Ly + cell``), and their
    sigma_i (eq. 3), as the rows of one array (so that a step joins the robots' plans by
    one ``concatenate``).  The cells of the window outside the field have sigma_i
    exactly 1, so leaving them out changes no bit; the field is the stencil's
    ``np.hypot(dx, dy) <= r_p``, the test of :meth:`saropt.world.maps.Knowledge.perceive`.
    Depends on the sensors and the grid's shape only; cached (:attr:`max_cached` indices
    at most, the cache is emptied when full).
    """

    max_cached = 1 << 22

    def __init__(self, sensors: tuple[Sensor, ...], shape: tuple[int, int]) -> None:
        self.sensors = tuple(sensors)
        lx, ly = self.shape = (int(shape[0]), int(shape[1]))
        self.size = lx * ly
        self._plans: dict[tuple[int, int], np.ndarray] = {}
        self._cached = 0

    def plan(self, robot: int, cell: int) -> np.ndarray:
        """``(3, k)`` int64 (read-only): row 0 the field's flat cells, row 1 the same cells in
        the robot-major stack of own maps, row 2 their sigma_i as the bits of float64
        (``plan[2].view(np.float64)``)."""
        key = (robot, cell)
        p = self._plans.get(key)
        if p is None:
            sensor = self.sensors[robot]
            st = stencil(float(sensor.radius), float(sensor.eta))
            lx, ly = self.shape
            x, y = divmod(cell, ly)
            fx, fy, ok = _clip(st, (x, y), self.shape)
            p = np.empty((3, len(fx)), dtype=np.int64)
            p[0] = fx * ly + fy
            p[1] = p[0] + robot * self.size
            p[2] = (st.sigma if ok.all() else st.sigma[ok]).view(np.int64)
            p.setflags(write=False)
            if self._cached > self.max_cached:
                self._plans.clear()
                self._cached = 0
            self._cached += 3 * len(fx)
            self._plans[key] = p
        return p
