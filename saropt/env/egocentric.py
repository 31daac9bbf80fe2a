"""The egocentric observation: a ``(2r + 1) x (2r + 1)`` window of the channels around each robot.

Robot i's window is centred on its cell: entry ``[c, r + dx, r + dy]`` is channel c at
cell ``(x_i + dx, y_i + dy)``, for ``-r <= dx, dy <= r``.  The channels are those of the
full-map observation (:class:`saropt.env.config.EnvConfig`), cut to the window; a cell
of the window outside the grid reads as an obstacle (``obstacles`` 1) and as nothing
else (``uncertainty`` 0: nothing to learn there; ``victims``, ``health``, ``robots`` 0).
The robot's own mark (``robots`` 1) is always the centre ``[r, r]``.

:class:`EgoWindow` builds the windows of ``B`` worlds at once from arrays of their
state (numpy only, no loop over cells or robots); :class:`saropt.env.core.EnvCore` calls
it with ``B = 1``, :class:`saropt.env.batch.BatchWorld` with every world of a vector env.
"""

from __future__ import annotations

import numpy as np

__all__ = ["EgoWindow"]


class EgoWindow:
    """Index tables of the windows of radius ``radius`` on an ``Lx x Ly`` grid, and the
    observation they give.

    ``index[cell]`` ``(W * W,)`` (``W = 2 radius + 1``): the flat cells ``x * Ly + y`` of the
    window around flat ``cell``, in window order (row-major ``[dx, dy]``), and ``Lx * Ly``
    (the sentinel) where the window leaves the grid; ``outside[cell]`` marks those entries.
    """

    def __init__(self, shape: tuple[int, int], radius: int, channels: tuple[str, ...]) -> None:
        lx, ly = self.shape = (int(shape[0]), int(shape[1]))
        self.radius = r = int(radius)
        self.width = w = 2 * r + 1
        self.size = size = lx * ly
        self.channels = tuple(channels)
        self.chan = {c: k for k, c in enumerate(self.channels)}
        d = np.arange(-r, r + 1)
        cells = np.arange(size)
        x = (cells // ly)[:, None, None] + d[None, :, None]
        y = (cells % ly)[:, None, None] + d[None, None, :]
        out = (x < 0) | (x >= lx) | (y < 0) | (y >= ly)
        index = np.where(out, size, x * ly + y).reshape(size, w * w).astype(np.int32)
        self.index = index
        self.outside = out.reshape(size, w * w)
        self.index.setflags(write=False)
        self.outside.setflags(write=False)
        self.obs_shape = (len(self.channels), w, w)
        # cells in a grid with a border of r: (x + r) * (Ly + 2r) + y + r; the difference of
        # two such cells decides (dx, dy) whenever |dy| <= r (the border keeps |dy| of two
        # grid cells below Ly + 2r - r), and _entry maps it to the window entry, -1 outside
        wide = ly + 2 * r
        self._bordered = (cells // ly + r) * wide + cells % ly + r
        span = (lx + 2 * r) * wide
        # (a negative difference indexes from the end: |difference| < span, no overlap)
        self._entry = np.full(2 * span + 1, -1, dtype=np.intp)
        self._entry[(d[:, None] * wide + d[None, :]).reshape(-1)] = np.arange(w * w)
        self._row_starts: dict[tuple[int, int, int], np.ndarray] = {}

    def observe(self, robot_cells: np.ndarray, own_z: np.ndarray, occupancy: np.ndarray,
                known: np.ndarray, seen_cell: np.ndarray, seen_health: np.ndarray,
                padded: bool) -> np.ndarray:
        """``(B, N, C, W, W)`` float32: the windows of ``B`` worlds' ``N`` robots.

        ``robot_cells`` ``(B, N)`` flat cells; ``own_z`` ``(B, N, S')`` the robots' own
        uncertainty maps and ``occupancy`` ``(B, S')`` W, flat (``S' = Lx * Ly + 1`` with
        the sentinel entry last if ``padded``: 0 in ``own_z``, True in ``occupancy``;
        ``S' = Lx * Ly`` otherwise); ``known``, ``seen_cell``, ``seen_health`` ``(B, N, V)``:
        V_i and the robots' last records of the victims (see
        :class:`saropt.world.maps.Knowledge`).
        """
        b, n = robot_cells.shape
        ch, w, size = self.chan, self.width, self.size
        ww = w * w
        out = np.zeros((b, n, len(self.channels), ww), dtype=np.float32)
        idx = self.index.take(robot_cells, axis=0)                      # (B, N, WW)
        if "uncertainty" in ch:
            out[:, :, ch["uncertainty"]] = self._gather(own_z, idx, robot_cells, padded, 0.0)
        if "obstacles" in ch:
            out[:, :, ch["obstacles"]] = self._gather(occupancy[:, None, :], idx, robot_cells,
                                                      padded, True)
        flat = out.reshape(-1)
        base = self._rows(b, n, len(self.channels) * ww)[..., 0]               # (B, N)
        here = self._bordered[robot_cells]                              # (B, N)
        if ("victims" in ch or "health" in ch) and known.size:
            # the window entry of each record's cell: by the difference of bordered cells
            entry = self._entry[self._bordered[seen_cell] - here[:, :, None]]   # (B, N, V)
            show = known & (entry >= 0)
            at = (base[:, :, None] + entry)[show]                        # (b, i, v) order
            if "victims" in ch:
                flat[at + ch["victims"] * ww] = 1.0
            if "health" in ch:
                flat[at + ch["health"] * ww] = (seen_health[show] / 100.0).astype(np.float32)
        if "robots" in ch:
            c = ch["robots"] * ww
            entry = self._entry[here[:, None, :] - here[:, :, None]]    # (B, N, N): j seen by i
            show = entry >= 0
            flat[(base[:, :, None] + c + entry)[show]] = 0.5
            flat[base.reshape(-1) + c + self.radius * w + self.radius] = 1.0   # the robot itself
        return out.reshape(b, n, len(self.channels), w, w)

    def _rows(self, b: int, m: int, length: int) -> np.ndarray:
        """``(B, M, 1)``: where row ``(b, m)`` of a ``(B, M, length)`` array starts, flat (kept)."""
        key = (b, m, length)
        rows = self._row_starts.get(key)
        if rows is None:
            rows = self._row_starts[key] = (np.arange(b * m) * length).reshape(b, m, 1)
            rows.setflags(write=False)
        return rows

    def _gather(self, maps: np.ndarray, idx: np.ndarray, robot_cells: np.ndarray, padded: bool,
                pad) -> np.ndarray:
        """``maps`` ``(B, M, S')`` (M = N, or 1 shared by the robots) at the windows ``idx``
        ``(B, N, WW)``, ``pad`` outside the grid."""
        b, m, length = maps.shape
        rows = self._rows(b, m, length)
        flat = maps.reshape(-1)
        if padded:
            return flat.take(idx + rows)
        vals = flat.take(np.minimum(idx, self.size - 1) + rows)
        vals[self.outside[robot_cells]] = pad
        return vals
