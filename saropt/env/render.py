"""``render_mode="rgb_array"``: the world as an RGB image, with numpy only (no matplotlib).

The image is ``(Ly * px, Lx * px, 3)`` uint8, ``px`` pixels per cell, x to the
right and y upwards (cell ``(x, y)`` covers rows ``(Ly - 1 - y) * px ...`` and
columns ``x * px ...``):

- each cell's grey-blue level is the global scan certainty C (dark navy = 0,
  near white = 1), tinted with a robot's colour inside its perception field;
- obstacles: orange once seen by a robot (in W), dark brown before;
- victims as a centred square: red while not found, green once found, grey when
  deceased (health 0);
- robots as a disc in their colour (blue, magenta, cyan, gold, violet, ... --
  never red, green or grey).
"""

from __future__ import annotations

import numpy as np

from saropt.world.sensor import scan_window

__all__ = ["ROBOT_COLOURS", "render_rgb"]

ROBOT_COLOURS = np.array([(40, 110, 255), (210, 40, 210), (0, 200, 220), (245, 190, 0),
                          (130, 70, 255), (255, 120, 180), (90, 160, 255), (180, 120, 60)],
                         dtype=np.float64)
_LOW = np.array([18, 24, 52], dtype=np.float64)
_HIGH = np.array([236, 240, 246], dtype=np.float64)
_SEEN_OBSTACLE = np.array([235, 120, 20], dtype=np.uint8)
_UNSEEN_OBSTACLE = np.array([95, 55, 25], dtype=np.uint8)
_VICTIM = {"missing": (225, 30, 30), "found": (20, 185, 60), "deceased": (120, 120, 120)}


def _tiles(px: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel masks of one cell: a centred square (victims) and a disc (robots)."""
    c = (np.arange(px) + 0.5) / px - 0.5
    gx, gy = np.meshgrid(c, c, indexing="ij")
    square = (np.abs(gx) <= 0.3) & (np.abs(gy) <= 0.3) if px >= 3 else np.ones((px, px), bool)
    disc = np.hypot(gx, gy) <= 0.45 if px >= 3 else np.ones((px, px), bool)
    return square, disc


def render_rgb(sim, px: int = 8) -> np.ndarray:
    """The image of :class:`saropt.simulation.Simulation` ``sim`` at its current step."""
    know = sim.knowledge
    lx, ly = sim.shape
    c = 1.0 - know.global_z
    cells = _LOW + c[..., None] * (_HIGH - _LOW)                       # (Lx, Ly, 3)
    for i, sensor in enumerate(sim.sensors):
        sx, sy, _, field = scan_window(sim.positions[i], sensor, (lx, ly))
        tint = ROBOT_COLOURS[i % len(ROBOT_COLOURS)]
        sub = cells[sx, sy]
        sub[field] = 0.75 * sub[field] + 0.25 * tint
        cells[sx, sy] = sub
    cells = cells.astype(np.uint8)
    cells[sim.obstacles] = _UNSEEN_OBSTACLE
    cells[sim.obstacles & know.occupancy] = _SEEN_OBSTACLE

    marker = np.zeros((lx, ly, 3), dtype=np.uint8)
    has_victim = np.zeros((lx, ly), dtype=bool)
    if sim.n_victims:
        vp = sim.victim_positions
        state = np.full(sim.n_victims, "missing", dtype=object)
        state[np.fromiter(sim.found, dtype=int, count=len(sim.found))] = "found"
        state[sim.victim_health <= 0] = "deceased"
        marker[vp[:, 0], vp[:, 1]] = np.array([_VICTIM[s] for s in state], dtype=np.uint8)
        has_victim[vp[:, 0], vp[:, 1]] = True
    robot = np.zeros((lx, ly, 3), dtype=np.uint8)
    has_robot = np.zeros((lx, ly), dtype=bool)
    pos = sim.positions
    robot[pos[:, 0], pos[:, 1]] = ROBOT_COLOURS[np.arange(sim.n_robots) % len(ROBOT_COLOURS)]
    has_robot[pos[:, 0], pos[:, 1]] = True

    def up(a: np.ndarray) -> np.ndarray:
        return np.repeat(np.repeat(a, px, axis=0), px, axis=1)

    square, disc = _tiles(px)
    img = up(cells)
    sq = up(has_victim) & np.tile(square, (lx, ly))
    img[sq] = up(marker)[sq]
    dk = up(has_robot) & np.tile(disc, (lx, ly))
    img[dk] = up(robot)[dk]
    return np.ascontiguousarray(img.transpose(1, 0, 2)[::-1])
