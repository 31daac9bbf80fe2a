"""Animations of a stored run (``saropt render``, ``saropt solve --animate``): GIF or MP4.

One frame per step, ``steps + 1`` in all (frame k shows the world after step k).
A frame shows the certainty map (20 bands of 5 %), the obstacles, each robot in its
colour and marker (:mod:`saropt.colours`) with its perception field (dashed circle of
radius r_p) and its path over the last :data:`~saropt.plots.TAIL_STEPS` steps (the last
:data:`RECENT` moves drawn bold), the
victims as stars filled by health (10 bands of the viridis scale; grey once
deceased) with a black ring once found, a status line (step counter, certainty,
victims found and deceased), a red flag on the steps at which the supervisor was
called, and a strip below the map with S(k) so far, the supervisor calls (red
ticks) and the detections (victim stars).

Frames are drawn by blitting: the figure's static parts are drawn once and copied,
then every frame restores that background and redraws only the artists that move
(:class:`Animator`).  The figure is a :class:`matplotlib.figure.Figure` on its own Agg
canvas; matplotlib's backend is never changed.  GIF frames are quantised to one
palette for the whole film (no dithering), so that unchanged pixels stay identical
from frame to frame and the GIF writer stores them as transparent; MP4 goes through
imageio-ffmpeg (libx264).  Everything is computed from the files of the run directory
(:func:`saropt.stored.load_run`) or from a run in memory (:func:`saropt.stored.as_run`).

Bad arguments raise :class:`~saropt.errors.ParameterError` naming the parameter
(``fps``, ``fmt``, ``out``); the command line renames them to its flags.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import BoundaryNorm, ListedColormap, to_rgb
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch
from matplotlib.ticker import MaxNLocator
from PIL import Image

from saropt.colours import (
    CURVE_COLOUR,
    DEAD_COLOUR,
    OBSTACLE_COLOUR,
    SUPERVISOR_COLOUR,
    VICTIM_MARKER,
    robot_colour,
    robot_marker,
)
from saropt.errors import InputError, InternalError, ParameterError
from saropt.metrics import RISE_LEVELS
from saropt.plots import (
    CERTAINTY_CMAP,
    HEALTH_BANDS,
    HEALTH_COLOURS,
    TAIL_STEPS,
    new_figure,
    run_title,
)
from saropt.stored import StoredRun, as_run, load_run

__all__ = [
    "FORMATS",
    "MAX_FPS",
    "RECENT",
    "Animator",
    "FrameLayout",
    "Palette",
    "check_fps",
    "default_output",
    "ffmpeg_available",
    "frames",
    "gif_palette",
    "render_run",
    "resolve_output",
    "write_animation",
]

FORMATS = ("gif", "mp4")
RECENT = 12
"""Moves of each robot's path drawn bold (the older part is thin and pale)."""
MAX_FPS = 50
CERTAINTY_BANDS = 20
DPI = 100

_CERT_CMAP = ListedColormap(CERTAINTY_CMAP(np.linspace(0.0, 1.0, CERTAINTY_BANDS)),
                            name="saropt_certainty_bands")


def ffmpeg_available() -> bool:
    """Whether imageio-ffmpeg (the ``video`` extra) is installed, for MP4."""
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return False
    return True


def _u8(colours) -> np.ndarray:
    return np.round(np.asarray([to_rgb(c) for c in colours]) * 255).astype(np.uint8)


def _lighten(colour: str, amount: float) -> tuple[float, float, float]:
    rgb = np.array(to_rgb(colour))
    return tuple(rgb + (1.0 - rgb) * amount)


@dataclass(frozen=True)
class FrameLayout:
    """The pixel geometry of a frame: ``cell`` pixels per grid cell, the map's size, the
    margins, and the frame's ``width`` x ``height`` (multiples of 16, as video encoders want)."""

    cell: int
    map_w: int
    map_h: int
    width: int
    height: int
    legend_cols: int
    left: int = 58
    top: int = 74
    below_map: int = 42
    strip: int = 78

    @classmethod
    def of(cls, run: StoredRun) -> FrameLayout:
        lx, ly = run.shape
        c = max(1, min(48, 640 // max(lx, ly)))
        map_w, map_h = lx * c, ly * c
        width = max(58 + map_w + 150, 600)  # room for the status line beside a narrow map
        n_legend = run.n_robots + 4
        ncol = max(1, min(n_legend, width // 175))
        legend_h = 20 * -(-n_legend // ncol) + 8
        height = 74 + map_h + 42 + 78 + 34 + legend_h
        return cls(cell=c, map_w=map_w, map_h=map_h, width=-(-width // 16) * 16,
                   height=-(-height // 16) * 16, legend_cols=ncol)

    def box(self, x0: float, y0: float, w: float, h: float) -> list[float]:
        """A box given in pixels from the top-left corner, as figure fractions."""
        return [x0 / self.width, 1 - (y0 + h) / self.height, w / self.width, h / self.height]

    @property
    def strip_top(self) -> int:
        return self.top + self.map_h + self.below_map


class Animator:
    """Draws the frames of one run into a fixed figure (blitting; see the module docstring).

    ``run``: anything :func:`saropt.stored.as_run` takes.  ``frame(k, certainty)`` returns
    frame k as an ``(H, W, 3)`` uint8 array (``draw``: the canvas' RGBA pixels without a
    copy); ``certainty`` is the ``(Lx, Ly)`` map after step k.  ``size`` is ``(H, W)``,
    both multiples of 16.  The map is pasted into the canvas as blocks of ``cell`` x
    ``cell`` pixels, one per grid cell.
    """

    def __init__(self, run: Any) -> None:
        self.run = run = as_run(run)
        self.layout = lay = FrameLayout.of(run)
        self.cell = lay.cell
        self.size = (lay.height, lay.width)
        self.fig = fig = new_figure((lay.width / DPI, lay.height / DPI))
        fig.set_dpi(DPI)
        fig.patch.set_facecolor("white")
        self.ax = self._map_axes()
        self._scales()
        self.tl = self._strip_axes()
        self._legend()
        self.moving: list = []
        self._robot_artists()
        self._victim_artists()
        self._status_artists()
        self._events()
        self._snapshot()

    # ------------------------------------------------------------ the static parts

    def _map_axes(self):
        lay, (lx, ly) = self.layout, self.run.shape
        ax = self.fig.add_axes(lay.box(lay.left, lay.top, lay.map_w, lay.map_h))
        ax.set_xlim(-0.5, lx - 0.5)
        ax.set_ylim(-0.5, ly - 0.5)
        for a in (ax.xaxis, ax.yaxis):
            a.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
        ax.tick_params(labelsize=8)
        ax.set_xlabel("x [cell]", fontsize=8.5, labelpad=1)
        ax.set_ylabel("y [cell]", fontsize=8.5, labelpad=1)
        self.fig.text(lay.left / lay.width, 1 - 8 / lay.height, run_title(self.run), fontsize=10,
                      weight="bold", va="top")
        return ax

    def _scales(self) -> None:
        """The colour scales of the map and of the victims' health, right of the map."""
        lay = self.layout
        for x, top_value, bands, cmap, label in (
                (16, 1, CERTAINTY_BANDS, _CERT_CMAP, "scan certainty"),
                (86, 100, HEALTH_BANDS, HEALTH_COLOURS, "victim health")):
            cax = self.fig.add_axes(lay.box(lay.left + lay.map_w + x, lay.top, 12, lay.map_h))
            sm = ScalarMappable(norm=BoundaryNorm(np.linspace(0, top_value, bands + 1), bands),
                                cmap=cmap)
            cb = self.fig.colorbar(sm, cax=cax, ticks=np.linspace(0, top_value, 6))
            cb.set_label(label, fontsize=8, labelpad=2)
            cax.tick_params(labelsize=7)

    def _strip_axes(self):
        """The strip below the map: S(k) over the whole run's time axis."""
        lay = self.layout
        tl = self.fig.add_axes(lay.box(lay.left, lay.strip_top, lay.map_w, lay.strip))
        tl.set_xlim(0, max(1, self.run.steps))
        tl.set_ylim(0, 100)
        tl.set_yticks([0, 50, 100])
        for lvl in RISE_LEVELS:
            tl.axhline(lvl, color="0.8", lw=0.5, ls=":")
        tl.xaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
        tl.tick_params(labelsize=7)
        tl.set_xlabel("time step k", fontsize=8, labelpad=1)
        tl.set_ylabel("S(k) [%]", fontsize=8, labelpad=1)
        return tl

    def _legend(self) -> None:
        lay = self.layout
        handles = [Line2D([], [], color=robot_colour(i), lw=2, marker=robot_marker(i), mec="k",
                          label=f"a{i + 1} (r_p {s.radius:g}, eta {s.eta:g})")
                   for i, s in enumerate(self.run.sensors)]
        handles += [
            Line2D([], [], marker=VICTIM_MARKER, ls="none", mfc=HEALTH_COLOURS(0.75), mec="k",
                   ms=10, label="victim (fill: health)"),
            Line2D([], [], marker="o", ls="none", mfc="none", mec="k", mew=1.5, ms=10,
                   label="ring: found"),
            Line2D([], [], marker=VICTIM_MARKER, ls="none", mfc=DEAD_COLOUR, mec="k", ms=10,
                   label="deceased"),
            Patch(fc=OBSTACLE_COLOUR, label="obstacle"),
        ]
        self.fig.legend(handles=handles, loc="lower left", ncol=lay.legend_cols, fontsize=7.5,
                        frameon=False, columnspacing=1.2,
                        bbox_to_anchor=(lay.left / lay.width * 0.5, 2 / lay.height))

    # ------------------------------------------------------------ the moving parts

    def _robot_artists(self) -> None:
        ax = self.ax
        self.trails, self.recent, self.fields, self.robots, self.labels = [], [], [], [], []
        for i, sensor in enumerate(self.run.sensors):
            colour = robot_colour(i)
            self.trails.append(ax.plot([], [], "-", color=_lighten(colour, 0.45), lw=1.0,
                                       animated=True)[0])
            self.recent.append(ax.plot([], [], "-", color=colour, lw=2.2, animated=True,
                                       solid_capstyle="round")[0])
            self.fields.append(ax.add_patch(Circle((0, 0), sensor.radius, fill=False, ls="--",
                                                   lw=1.2, color=colour, animated=True)))
            self.robots.append(ax.plot([], [], robot_marker(i), color=colour, mec="k", mew=1.5,
                                       ms=11, animated=True, clip_on=False, gid=f"robot:{i}")[0])
            self.labels.append(ax.text(0, 0, f"a{i + 1}", fontsize=7.5, weight="bold",
                                       color=colour, animated=True, va="top",
                                       bbox={"boxstyle": "round,pad=0.1", "fc": "white",
                                             "lw": 0}))
        self.moving += self.trails + self.fields + self.recent

    def _victim_artists(self) -> None:
        ms = max(6.0, min(14.0, 0.9 * self.cell))
        self.alive = self.ax.scatter([], [], marker=VICTIM_MARKER, s=ms ** 2, edgecolors="k",
                                     linewidths=0.5, animated=True, zorder=5)
        self.dead = self.ax.scatter([], [], marker=VICTIM_MARKER, s=ms ** 2, c=DEAD_COLOUR,
                                    edgecolors="k", linewidths=0.5, animated=True, zorder=5)
        self.rings = self.ax.scatter([], [], marker="o", s=(1.35 * ms) ** 2, facecolors="none",
                                     edgecolors="k", linewidths=1.4, animated=True, zorder=5)
        self.moving += [self.alive, self.dead, self.rings] + self.robots + self.labels

    def _status_artists(self) -> None:
        lay, fig, tl = self.layout, self.fig, self.tl
        self.status = fig.text(lay.left / lay.width, 1 - 30 / lay.height, "", fontsize=9,
                               va="top", family="monospace", animated=True)
        self.flag = fig.text(lay.left / lay.width, 1 - 50 / lay.height, "", fontsize=8.5,
                             va="top", ha="left", color="white", weight="bold", animated=True,
                             bbox={"boxstyle": "round,pad=0.25", "fc": SUPERVISOR_COLOUR,
                                   "lw": 0})
        self.curve = tl.plot([], [], color=CURVE_COLOUR, lw=1.4, animated=True)[0]
        self.cursor = tl.axvline(0, color="0.3", lw=0.8, animated=True)
        self.call_ticks = tl.plot([], [], "|", color=SUPERVISOR_COLOUR, ms=7, mew=1.1,
                                  animated=True)[0]
        self.det_ticks = tl.plot([], [], VICTIM_MARKER, color=HEALTH_COLOURS(0.75), mec="k",
                                 mew=0.4, ms=7, animated=True)[0]
        self.moving += [self.status, self.flag, self.curve, self.cursor, self.call_ticks,
                        self.det_ticks]
        self.moving += list(self.ax.spines.values())

    def _events(self) -> None:
        """What each step shows: the supervisor calls and the victims' first detections."""
        run = self.run
        calls: dict[int, list] = {}
        for call in run.supervisor_calls:
            calls.setdefault(int(call.step), []).append(call)
        self.calls = calls
        self.call_steps = np.array(sorted(calls), dtype=int)
        first = run.first_detections()
        self.first_found = np.full(run.n_victims, np.iinfo(np.int64).max, dtype=np.int64)
        for v, d in first.items():
            if 0 <= v < run.n_victims:
                self.first_found[v] = d.step
        self.det_steps = np.array(sorted(d.step for d in first.values()), dtype=int)
        self.steps = np.arange(run.steps + 1)

    def _snapshot(self) -> None:
        """Draw the static parts once, keep them, and find the map's pixels in the canvas."""
        lay = self.layout
        self._map_lut = _u8(_CERT_CMAP.colors)
        self._obstacle_rgb = _u8([OBSTACLE_COLOUR])[0]
        self.fig.canvas.draw()
        self.background = self.fig.canvas.copy_from_bbox(self.fig.bbox)
        bb = self.ax.get_window_extent()
        self._map_x0 = int(round(bb.x0))
        self._map_y0 = lay.height - int(round(bb.y1))
        if (int(round(bb.width)), int(round(bb.height))) != (lay.map_w, lay.map_h):
            raise InternalError(f"map axes of {bb.width} x {bb.height} pixels, expected "
                               f"{lay.map_w} x {lay.map_h}")

    # ------------------------------------------------------------ one frame

    def map_rgb(self, certainty: np.ndarray) -> np.ndarray:
        """The map of one step as ``(Ly, Lx, 3)`` uint8 cell colours, row 0 the top row."""
        bands = np.minimum((np.asarray(certainty) * CERTAINTY_BANDS).astype(np.intp),
                           CERTAINTY_BANDS - 1)
        np.clip(bands, 0, CERTAINTY_BANDS - 1, out=bands)
        rgb = self._map_lut[bands.T[::-1]]
        rgb[self.run.obstacles.T[::-1]] = self._obstacle_rgb
        return rgb

    def _paste_map(self, certainty: np.ndarray) -> None:
        c = self.cell
        rgb = self.map_rgb(certainty)
        block = np.repeat(np.repeat(rgb, c, axis=0), c, axis=1)
        buf = np.asarray(self.fig.canvas.buffer_rgba())
        h, w = block.shape[:2]
        buf[self._map_y0:self._map_y0 + h, self._map_x0:self._map_x0 + w, :3] = block

    def _update_robots(self, k: int) -> None:
        for i in range(self.run.n_robots):
            p = self.run.positions[: k + 1, i]
            lo, old = max(0, k - RECENT), max(0, k - TAIL_STEPS)
            self.trails[i].set_data(p[old: lo + 1, 0], p[old: lo + 1, 1])
            self.recent[i].set_data(p[lo:, 0], p[lo:, 1])
            self.fields[i].center = (float(p[-1, 0]), float(p[-1, 1]))
            self.robots[i].set_data([p[-1, 0]], [p[-1, 1]])
            self.labels[i].set_position((p[-1, 0] + 0.45, p[-1, 1] - 0.45))

    def _update_victims(self, k: int) -> None:
        run = self.run
        if not run.n_victims:
            return
        cells = run.victim_track[k].astype(float)
        health = run.health_track[k]
        living = health > 0
        self.alive.set_offsets(cells[living])
        bands = np.minimum((health[living] / 100.0 * HEALTH_BANDS).astype(int), HEALTH_BANDS - 1)
        self.alive.set_facecolors(HEALTH_COLOURS(bands))
        self.dead.set_offsets(cells[~living])
        self.rings.set_offsets(cells[self.first_found <= k])

    def _update_status(self, k: int) -> None:
        run = self.run
        pct = run.certainty_percent
        self.status.set_text(f"step {k:>{len(str(run.steps))}d}/{run.steps}   certainty "
                             f"{pct[k]:5.1f} %   found {run.found[k]}/{run.n_victims}   "
                             f"deceased {run.deceased[k]}")
        calls = self.calls.get(k)
        if calls:
            c = calls[-1]
            state = "FAILED" if c.failed else c.status
            self.flag.set_text(f"supervisor call at this step: {c.solver}, {state}, "
                               f"{c.time_s:.2f} s")
        self.flag.set_visible(bool(calls))
        self.curve.set_data(self.steps[: k + 1], pct[: k + 1])
        self.cursor.set_xdata([k, k])
        cs = self.call_steps[self.call_steps <= k]
        self.call_ticks.set_data(cs, np.full(len(cs), 93.0))
        ds = self.det_steps[self.det_steps <= k]
        self.det_ticks.set_data(ds, pct[ds])

    def update(self, k: int, certainty: np.ndarray) -> None:
        """Set every moving artist to step ``k``."""
        self._update_robots(k)
        self._update_victims(k)
        self._update_status(k)

    def draw(self, k: int, certainty: np.ndarray) -> np.ndarray:
        """Draw frame ``k``; returns the canvas' ``(H, W, 4)`` RGBA pixels (a view, valid until
        the next draw)."""
        self.update(k, certainty)
        canvas = self.fig.canvas
        canvas.restore_region(self.background)
        self._paste_map(certainty)
        for artist in self.moving:
            (artist.axes or self.fig).draw_artist(artist)
        return np.asarray(canvas.buffer_rgba())

    def frame(self, k: int, certainty: np.ndarray) -> np.ndarray:
        """Frame ``k`` as an ``(H, W, 3)`` uint8 array (a copy)."""
        return self.draw(k, certainty)[..., :3].copy()

    def close(self) -> None:
        """Let go of the figure (it belongs to no pyplot registry; this frees its artists)."""
        self.fig.clear()


def frames(run: StoredRun, animator: Animator | None = None) -> Iterator[np.ndarray]:
    """Every frame of ``run`` in order (``steps + 1`` arrays of shape ``(H, W, 3)``)."""
    anim = animator or Animator(run)
    try:
        for k, certainty in enumerate(run.certainty_maps()):
            yield anim.frame(k, certainty)
    finally:
        if animator is None:
            anim.close()


# ---------------------------------------------------------------- writing


class Palette:
    """One palette of at most 255 colours for every frame of a GIF, and the map to it.

    The colours of the scales and markers are kept exactly; the rest are chosen by
    median cut from sample frames.  :meth:`index` maps an RGB frame to palette indices
    through a table over 6 bits per channel (the nearest palette colour), with the
    exact colours mapped to themselves; no dithering, so a pixel that does not
    change keeps its index and the GIF writer can store it as transparent.
    """

    def __init__(self, exact: list[tuple[int, int, int]], samples: list[np.ndarray]) -> None:
        from scipy.spatial import cKDTree

        exact = list(dict.fromkeys(tuple(int(v) for v in c) for c in exact))[:255]
        colours = list(exact)
        if len(colours) < 255 and samples:
            stack = Image.fromarray(np.concatenate(samples, axis=0))
            rest = stack.quantize(colors=255 - len(colours), method=Image.Quantize.MEDIANCUT,
                                  dither=Image.Dither.NONE)
            used = len(rest.getcolors(256) or [])
            extra = np.array(rest.getpalette()[: 3 * used], dtype=np.uint8).reshape(-1, 3)
            seen = set(colours)
            for c in map(tuple, extra.tolist()):
                if c not in seen and len(colours) < 255:
                    seen.add(c)
                    colours.append(c)
        self.colours = np.array(colours, dtype=np.uint8)
        centres = (np.indices((64, 64, 64)).reshape(3, -1).T * 4 + 1.5).astype(float)
        lut = cKDTree(self.colours.astype(float)).query(centres)[1].astype(np.uint8)
        ex = np.array(exact, dtype=np.int64)
        lut[(ex[:, 0] >> 2) << 12 | (ex[:, 1] >> 2) << 6 | (ex[:, 2] >> 2)] = np.arange(len(ex))
        self.lut = lut

    @property
    def bytes(self) -> bytes:
        """The palette as ``RGBRGB...`` bytes (for the GIF writer)."""
        return self.colours.tobytes()

    def index(self, rgb: np.ndarray) -> np.ndarray:
        """``(H, W, 3)`` (or RGBA ``(H, W, 4)``) uint8 -> ``(H, W)`` palette indices."""
        if rgb.shape[-1] == 4 and rgb.flags.c_contiguous:
            # the four bytes of a pixel as one little-endian word: r | g << 8 | b << 16
            v = rgb.view("<u4")[..., 0]
            key = ((v & 0xFC) << 10) | ((v >> 4) & 0xFC0) | ((v >> 18) & 0x3F)
        else:
            q = rgb[..., :3] >> 2
            key = (q[..., 0].astype(np.intp) << 12) | (q[..., 1].astype(np.intp) << 6) | q[..., 2]
        return self.lut[key]


def gif_palette(run: StoredRun, anim: Animator) -> Palette:
    """The palette of ``run``'s GIF: the scales' and markers' colours exactly, the rest by
    median cut of the first, middle and last frames."""
    exact = np.vstack([
        anim._map_lut, _u8(HEALTH_COLOURS.colors),
        _u8([robot_colour(i) for i in range(min(run.n_robots, 20))]),
        _u8([_lighten(robot_colour(i), 0.45) for i in range(min(run.n_robots, 20))]),
        _u8(["white", "black", OBSTACLE_COLOUR, SUPERVISOR_COLOUR, DEAD_COLOUR, "0.8", "0.3",
             CURVE_COLOUR]),
    ])
    picks = sorted({0, run.steps // 2, run.steps})
    samples = []
    for k, certainty in enumerate(run.certainty_maps()):
        if k in picks:
            samples.append(anim.frame(k, certainty))
            if len(samples) == len(picks):
                break
    return Palette([tuple(c) for c in exact.tolist()], samples)


def check_fps(fps) -> int:
    """``fps`` as an int if it is a whole number in 1..MAX_FPS, else ParameterError ``fps``."""
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or not 1 <= fps <= MAX_FPS:
        raise ParameterError("fps", f"{fps!r} is not a whole number of frames per second in "
                             f"1..{MAX_FPS}")
    return int(fps)


def write_animation(run: Any, path: str | Path, fmt: str = "gif", fps: int = 10,
                    progress: Callable[[int], None] | None = None, force: bool = False) -> Path:
    """Write the animation of ``run`` (anything :func:`saropt.stored.as_run` takes) to ``path``
    (atomically: a temporary file, then rename).

    ``fmt`` is ``gif`` or ``mp4`` (MP4 needs imageio-ffmpeg); ``progress`` is called
    with each written frame's step.  An existing file is replaced only with ``force``
    (else :class:`~saropt.output.TargetAppeared`, the file kept); a device node or other
    non-regular file never.  The file follows the umask; a temporary file a kill
    leaves behind is removed by the next render to the same path.
    """
    from saropt.output import check_file_target, commit_file, new_temp_file

    import imageio.v3 as iio

    run = as_run(run)
    fps = check_fps(fps)
    _check_format(fmt)
    path = Path(path)
    check_file_target(path)
    fd, tmp = new_temp_file(path, f".{fmt}")
    os.close(fd)
    anim = Animator(run)
    try:
        if fmt == "gif":
            palette = gif_palette(run, anim)
            with iio.imopen(tmp, "w", plugin="pillow", extension=".gif") as out:
                for k, certainty in enumerate(run.certainty_maps()):
                    out.write(palette.index(anim.draw(k, certainty)), mode="L", is_batch=False,
                              palette=palette.bytes, duration=1000 // fps, loop=0, optimize=True,
                              disposal=1)
                    if progress is not None:
                        progress(k)
        else:
            import imageio.v2 as iio2

            writer = iio2.get_writer(tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                     pixelformat="yuv420p", quality=8, macro_block_size=16,
                                     ffmpeg_log_level="error",
                                     output_params=["-preset", "veryfast", "-threads", "1",
                                                    "-movflags", "+faststart"])
            try:
                for k, rgb in enumerate(frames(run, anim)):
                    writer.append_data(rgb)
                    if progress is not None:
                        progress(k)
            finally:
                writer.close()
        commit_file(tmp, path, replace=force)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        anim.close()
    return path


def _check_format(fmt: str) -> None:
    if fmt not in FORMATS:
        raise ParameterError("fmt", f"{fmt!r} is not one of {', '.join(FORMATS)}")
    if fmt == "mp4" and not ffmpeg_available():
        raise ParameterError("fmt", "needs imageio-ffmpeg (pip install 'saropt[video]')", "mp4")


def default_output(run_dir: str | Path, fmt: str) -> Path:
    """``RUN_DIR/animation.<fmt>``."""
    return Path(run_dir) / f"animation.{fmt}"


def resolve_output(run_dir: str | Path, out: str | Path | None = None,
                   fmt: str | None = None, force: bool = False) -> tuple[Path, str]:
    """The file and format to write: ``fmt`` defaults to the suffix of ``out`` (``.gif`` /
    ``.mp4``), else ``gif``; ``out`` defaults to ``RUN_DIR/animation.<fmt>``.

    Raises ParameterError (naming ``fmt`` or ``out``) for an unknown format, a suffix that does not
    match it, a folder that does not exist or cannot be written, or MP4 without
    imageio-ffmpeg.
    """
    if fmt is not None and fmt not in FORMATS:
        raise ParameterError("fmt", f"{fmt!r} is not one of {', '.join(FORMATS)}")
    if out is not None:
        out = Path(out)
        suffix = out.suffix.lower().lstrip(".")
        if fmt is None:
            if suffix not in FORMATS:
                raise ParameterError("out", "name a .gif or .mp4 file (or give the format)", out)
            fmt = suffix
        elif suffix != fmt:
            raise ParameterError("out", f"the suffix does not match the format {fmt}", out)
        if out.is_dir():
            raise ParameterError("out", "is a directory", out)
        parent = out.parent
        if not parent.is_dir():
            raise ParameterError("out", f"the folder {parent} does not exist", out)
        if not os.access(parent, os.W_OK):
            raise ParameterError("out", f"{parent} is not writable", out)
    fmt = fmt or "gif"
    _check_format(fmt)
    if out is None:
        out = default_output(run_dir, fmt)
        if Path(run_dir).is_dir() and not os.access(run_dir, os.W_OK):
            raise ParameterError("out", "the run folder is not writable; write the animation "
                                 "to another file", run_dir)
    from saropt.output import check_file_target

    check_file_target(out)
    if os.path.lexists(out) and not force:
        raise ParameterError("out", "already exists; pass force to replace it, or write "
                             "another file", out)
    _check_not_an_input(run_dir, out)
    return out, fmt


def _check_not_an_input(run_dir: str | Path, out: Path) -> None:
    """InputError if ``out`` is one of the files of the run folder that render reads."""
    inputs = ("metrics.json", "timeseries.csv", "trajectories.csv", "victims.csv",
              "final_state.npz", "scenario.json", "run.json", "manifest.json")
    try:
        target = out.resolve()
        if any(target == (Path(run_dir) / n).resolve() for n in inputs):
            raise ParameterError("out", "is a file of the run it animates; write another file", out)
    except OSError:
        pass


def render_run(run_dir: str | Path, out: str | Path | None = None, fmt: str | None = None,
               fps: int = 10, progress: Callable[[int], None] | None = None,
               force: bool = False) -> Path:
    """Animate the run stored in ``run_dir`` (see :func:`resolve_output` for ``out`` and
    ``fmt``); returns the written file.  Bad input raises InputError naming the path or the
    parameter; an existing file is replaced only with ``force``.
    """
    fps = check_fps(fps)
    out, fmt = resolve_output(run_dir, out, fmt, force)
    return write_animation(load_run(run_dir), out, fmt=fmt, fps=fps, progress=progress,
                           force=force)
