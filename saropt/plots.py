"""The two PNG plots of a run: certainty over time (``certainty.png``) and the robots'
paths over the final certainty map (``paths.png``).

:func:`certainty_figure` and :func:`paths_figure` draw a run -- a
:class:`~saropt.api.RunResult`, the path of a run folder, a
:class:`~saropt.simulation.RunRecord` or a :class:`~saropt.stored.StoredRun`
(:func:`saropt.stored.as_run`) -- and return a matplotlib
:class:`~matplotlib.figure.Figure` on its own Agg canvas; :func:`plot_certainty` and
:func:`plot_paths` return the PNG bytes that ``saropt solve`` writes.  Nothing here
uses pyplot or changes matplotlib's backend, so a notebook keeps its own, and threads
and worker processes can draw at once.

Colours and markers come from :mod:`saropt.colours`: the map runs from white
(certainty 0) to a medium blue (1) with black obstacles; robot i has its own colour
(20 of them) and marker; a victim is a star filled by its health on the viridis
scale (grey once deceased), ringed in black once found.
"""

from __future__ import annotations

import io
from typing import Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import BoundaryNorm, ListedColormap, Normalize, to_rgb, to_rgba
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch
from matplotlib.ticker import MaxNLocator

from saropt.colours import (
    CERTAINTY_CMAP_NAME,
    CERTAINTY_CMAP_TOP,
    CURVE_COLOUR,
    DEAD_COLOUR,
    HEALTH_CMAP,
    OBSTACLE_COLOUR,
    ROBOT_COLOURS,
    SUPERVISOR_COLOUR,
    VICTIM_MARKER,
    robot_colour,
    robot_marker,
)
from saropt.metrics import RISE_LEVELS
from saropt.stored import StoredRun, as_run

__all__ = [
    "CERTAINTY_CMAP",
    "HEALTH_BANDS",
    "HEALTH_COLOURS",
    "OBSTACLE_COLOUR",
    "ROBOT_COLOURS",
    "SUPERVISOR_COLOUR",
    "TAIL_STEPS",
    "certainty_figure",
    "draw_world",
    "fade_colours",
    "figure_png",
    "health_colour",
    "new_figure",
    "paths_figure",
    "plot_certainty",
    "plot_paths",
    "robot_colour",
    "robot_marker",
    "run_title",
    "visit_counts",
]

CERTAINTY_CMAP = ListedColormap(
    matplotlib.colormaps[CERTAINTY_CMAP_NAME](np.linspace(0.0, CERTAINTY_CMAP_TOP, 256)),
    name="saropt_certainty")
"""Scan certainty 0 -> white, 1 -> medium blue: black obstacles stay visible on either end."""

HEALTH_BANDS = 10
HEALTH_COLOURS = ListedColormap(matplotlib.colormaps[HEALTH_CMAP](np.linspace(0, 1, HEALTH_BANDS)),
                                name="saropt_health")
"""Victim health in 10 bands of 10 (viridis: 0 dark purple, 100 yellow)."""

TAIL_STEPS = 60
"""A run longer than this has its paths drawn for the last TAIL_STEPS steps only, beside a
map of how often robots stood on each cell (:func:`paths_figure`)."""

VISITS_CMAP = "Purples"

_FADE_FROM = 0.3
"""A path's first drawn step has this share of its colour (the rest white); the last, all."""


def new_figure(figsize: tuple[float, float], **kwargs: Any) -> Figure:
    """A figure on its own Agg canvas, outside pyplot (the backend is never touched)."""
    fig = Figure(figsize=figsize, **kwargs)
    FigureCanvasAgg(fig)
    return fig


def figure_png(fig: Figure, dpi: int = 110) -> bytes:
    """``fig`` as PNG bytes (tight bounding box)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


def health_colour(health) -> np.ndarray:
    """RGBA colours of victims with ``health`` (0..100): the health band's colour, grey at 0."""
    h = np.atleast_1d(np.asarray(health, dtype=float))
    bands = np.clip((h / 100.0 * HEALTH_BANDS).astype(int), 0, HEALTH_BANDS - 1)
    out = HEALTH_COLOURS(bands)
    out[h <= 0] = to_rgba(DEAD_COLOUR)
    return out


def fade_colours(colour: str, n: int) -> np.ndarray:
    """``n`` RGB colours from a pale tint of ``colour`` (oldest) to ``colour`` itself (newest)."""
    t = np.linspace(0.0, 1.0, max(1, n))[:, None]
    share = _FADE_FROM + (1.0 - _FADE_FROM) * t
    return np.clip(share * np.array(to_rgb(colour)) + (1.0 - share), 0, 1)


def run_title(run: StoredRun) -> str:
    """``scenario: controller (solver), seed s, T steps``; the solver only when the run's
    controller uses one (or it is not known whether it does)."""
    solver = f" ({run.solver})" if run.solver and run.solver_used is not False else ""
    return f"{run.name}: {run.controller}{solver}, seed {run.seed}, {run.steps} steps"


# ---------------------------------------------------------------- certainty.png


def _rise_marks(ax, run: StoredRun) -> None:
    rise = run.rise_times()
    for lvl in RISE_LEVELS:
        t = rise[str(lvl)]
        ax.axhline(lvl, color="0.55", lw=0.7, ls=":", zorder=1, gid=f"rise:{lvl}")
        text = f"{lvl} %: k = {t}" if t is not None else f"{lvl} %: not reached"
        ax.annotate(text, (1.0, lvl), xycoords=("axes fraction", "data"), xytext=(4, 0),
                    textcoords="offset points", va="center", fontsize=7.5, color="0.3")
        if t is not None:
            ax.plot([t, t], [0, lvl], color="0.55", lw=0.7, ls=":", zorder=1)
            ax.plot([t], [lvl], "o", ms=4.5, mfc="white", mec="0.25", mew=1.0, zorder=4)


def _detection_marks(ax, run: StoredRun, pct: np.ndarray) -> None:
    """Each victim's first detection as a star on the curve, filled by its health then."""
    first = run.first_detections()
    if not first:
        return
    steps = np.array([d.step for d in first.values()])
    health = np.array([d.health for d in first.values()])
    ax.scatter(steps, pct[steps], marker=VICTIM_MARKER, s=90, c=health_colour(health),
               edgecolors="k", linewidths=0.6, zorder=5, gid="detections")
    alive = int((health > 0).sum())
    ax.plot([], [], VICTIM_MARKER, ls="none", ms=10, mfc=HEALTH_COLOURS(0.75), mec="k", mew=0.6,
            label=f"victim found ({alive} alive, {len(steps) - alive} deceased)")


def _call_marks(ax, run: StoredRun) -> None:
    """Supervisor calls as ticks along the top (crossed: failed), or a note that there were none."""
    calls = run.supervisor_calls
    if not calls:
        n_conf = int(np.asarray(run.conflict).sum())
        why = (f"{n_conf} steps with a search conflict" if n_conf else "no search conflict")
        if run.solver_used is False:
            why = f"{run.controller} calls no supervisor"
        ax.text(0.01, 0.985, f"no supervisor call in this run ({why})", transform=ax.transAxes,
                ha="left", va="top", fontsize=8, color=SUPERVISOR_COLOUR, gid="no_supervisor_calls",
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": SUPERVISOR_COLOUR, "lw": 0.6})
        return
    cs = np.array([c.step for c in calls])
    failed = np.array([c.failed for c in calls])
    proven = int(sum(c.status == "optimal" for c in calls))
    ax.plot(cs[~failed], np.full((~failed).sum(), 98.5), "|", ms=9, mew=1.2,
            color=SUPERVISOR_COLOUR, ls="none", gid="supervisor_calls",
            label=f"supervisor call ({len(calls)}; {proven} proven optimal)")
    if failed.any():
        ax.plot(cs[failed], np.full(failed.sum(), 98.5), "x", ms=6, mew=1.2,
                color=SUPERVISOR_COLOUR, ls="none", gid="supervisor_calls",
                label=f"failed supervisor call ({int(failed.sum())})")


def certainty_figure(run: Any) -> Figure:
    """Total scan certainty S(k) [% of its maximum] per step, with the rise times to
    50/70/80/85/90 %, each victim's first detection and every supervisor call.

    ``run``: see :func:`saropt.stored.as_run`.  Detections are victim stars on the curve
    (filled by the health at detection, grey if 0); supervisor calls are ticks along the
    top edge (crossed: the call failed); a run without a call says so.  Artists carry
    ``gid`` labels ``certainty``, ``rise:<level>``, ``detections``, ``supervisor_calls``
    (or ``no_supervisor_calls``).
    """
    run = as_run(run)
    pct = run.certainty_percent
    fig = new_figure((7.2, 4.2))
    ax = fig.add_subplot()
    ax.plot(np.arange(len(pct)), pct, lw=1.8, color=CURVE_COLOUR, zorder=3,
            label="total scan certainty S(k)", gid="certainty")
    _rise_marks(ax, run)
    _detection_marks(ax, run, pct)
    _call_marks(ax, run)
    ax.set_xlim(0, max(1, run.steps))
    ax.set_ylim(0, 100)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
    ax.set_xlabel("time step k")
    ax.set_ylabel("total scan certainty [% of cells]")
    ax.grid(alpha=0.25)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, fontsize=7.5,
              frameon=False)
    found = int(run.found[-1]) if len(run.found) else 0
    ax.set_title(f"{run_title(run)}\nfinal certainty {pct[-1]:.1f} %, victims found "
                 f"{found}/{run.n_victims}", fontsize=9.5)
    fig.tight_layout()
    return fig


def plot_certainty(run: Any) -> bytes:
    """``certainty.png``: :func:`certainty_figure` as PNG bytes."""
    return figure_png(certainty_figure(run))


# ---------------------------------------------------------------- paths.png


def draw_world(ax, certainty: np.ndarray, obstacles: np.ndarray, cell_grid: bool = True,
               cmap=CERTAINTY_CMAP, vmax: float = 1.0):
    """A map (the certainty by default) and the filled obstacle cells on ``ax``, with
    cell-aligned integer ticks; returns the map's image."""
    lx, ly = certainty.shape
    ext = (-0.5, lx - 0.5, -0.5, ly - 0.5)
    im = ax.imshow(np.asarray(certainty).T, origin="lower", cmap=cmap, vmin=0, vmax=vmax,
                   extent=ext, interpolation="nearest", gid="certainty_map")
    rgba = np.zeros((ly, lx, 4))
    rgba[np.asarray(obstacles, dtype=bool).T] = to_rgba(OBSTACLE_COLOUR)
    ax.imshow(rgba, origin="lower", extent=ext, interpolation="nearest", gid="obstacles")
    if cell_grid and max(lx, ly) <= 60:
        ax.set_xticks(np.arange(-0.5, lx, 1), minor=True)
        ax.set_yticks(np.arange(-0.5, ly, 1), minor=True)
        ax.grid(which="minor", color="white", lw=0.3, alpha=0.5)
        ax.tick_params(which="minor", length=0)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
    ax.yaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
    ax.set_xlim(-0.5, lx - 0.5)
    ax.set_ylim(-0.5, ly - 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [cell]")
    ax.set_ylabel("y [cell]")
    return im


def visit_counts(run: StoredRun) -> np.ndarray:
    """``(Lx, Ly)`` int: at how many steps (0..T, summed over the robots) a robot stood on each
    cell."""
    lx, ly = run.shape
    flat = (run.positions[..., 0] * ly + run.positions[..., 1]).ravel()
    return np.bincount(flat, minlength=lx * ly).reshape(lx, ly)


def _draw_visits(fig: Figure, ax, run: StoredRun) -> None:
    """The map of :func:`visit_counts` (bands 0, 1, 2, 3-4, 5-8, ...), with its colour bar."""
    counts = visit_counts(run)
    top = max(1, int(counts.max()))
    edges = [0, 1, 2, 3]  # lower ends of the bands: 0, 1, 2, 3-4, 5-8, 9-16, ...
    while edges[-1] <= top:
        edges.append(2 * edges[-1] - 1)
    bounds = np.array(edges, dtype=float) - 0.5
    cmap = ListedColormap(matplotlib.colormaps[VISITS_CMAP](np.linspace(0.0, 0.9,
                                                                        len(bounds) - 1)))
    lx, ly = run.shape
    im = ax.imshow(counts.T, origin="lower", cmap=cmap, norm=BoundaryNorm(bounds, cmap.N),
                   extent=(-0.5, lx - 0.5, -0.5, ly - 0.5), interpolation="nearest", gid="visits")
    draw_world(ax, np.zeros(run.shape), run.obstacles, cmap=ListedColormap([(0, 0, 0, 0)]))
    ticks = [0.5 * (lo + hi) for lo, hi in zip(bounds[:-1], bounds[1:])]
    labels = [f"{int(lo + 0.5)}" if hi - lo <= 1 else f"{int(lo + 0.5)}-{int(hi - 0.5)}"
              for lo, hi in zip(bounds[:-1], bounds[1:])]
    cb = fig.colorbar(im, ax=ax, fraction=0.03, pad=0.01, ticks=ticks,
                      label="robot-steps on the cell")
    cb.ax.set_yticklabels(labels, fontsize=7.5)
    ax.set_title(f"coverage: robot-steps on each cell over all {run.steps + 1} steps "
                 "(white: never visited)", fontsize=8.5)


def _path_segments(p: np.ndarray, first: int) -> np.ndarray:
    return np.stack([p[first:-1], p[first + 1:]], axis=1).astype(float)


def _draw_robots(ax, run: StoredRun, first: int, fields: bool) -> list:
    """Paths from step ``first`` (fading), start and end markers, labels; the legend handles."""
    handles = []
    box = {"boxstyle": "round,pad=0.12", "fc": "white", "alpha": 0.85, "lw": 0}
    lx = run.shape[0]
    for i in range(run.n_robots):
        colour, marker, s = robot_colour(i), robot_marker(i), run.sensors[i]
        p = run.positions[:, i]
        seg = _path_segments(p, first)
        if len(seg):
            widths = np.linspace(1.0, 2.4, len(seg))
            ax.add_collection(LineCollection(seg, colors=fade_colours(colour, len(seg)),
                                             linewidths=widths, zorder=6, gid=f"path:{i}",
                                             capstyle="round", joinstyle="round"))
        ax.plot(p[0, 0], p[0, 1], marker, ms=9, mfc="white", mec=colour, mew=2.0, zorder=8,
                gid=f"start:{i}", clip_on=False, ls="none")
        ax.plot(p[-1, 0], p[-1, 1], marker, ms=9, mfc=colour, mec="k", mew=1.0, zorder=8.5,
                gid=f"end:{i}", clip_on=False, ls="none")
        right = p[-1, 0] > lx - 4
        ax.annotate(f"a{i + 1}", (p[-1, 0], p[-1, 1]), textcoords="offset points",
                    xytext=(-7 if right else 7, -11), ha="right" if right else "left",
                    fontsize=7.5, color=colour, weight="bold", zorder=10, bbox=box)
        if fields:
            ax.add_patch(Circle(tuple(p[0]), s.radius, fill=False, ls=":", color=colour,
                                lw=1.1, zorder=4))
        handles.append(Line2D([], [], color=colour, lw=2, marker=marker, mfc=colour, mec="k",
                              ms=7, label=f"a{i + 1} (r_p {s.radius:g}, eta {s.eta:g})"))
    return handles


def _victim_items(run: StoredRun):
    """Per victim: (cell, health shown, detection step or None)."""
    first = run.first_detections()
    for v in range(run.n_victims):
        d = first.get(v)
        if d is None:
            yield run.victim_track[-1, v], float(run.health_track[-1, v]), None
        else:
            yield run.victim_track[d.step, v], float(d.health), d.step


def _draw_victims(ax, run: StoredRun) -> list:
    """Victim stars (filled by health; ring and step number once found); the legend handles."""
    items = list(_victim_items(run))
    if not items:
        return []
    lx = run.shape[0]
    big = run.n_victims <= 12
    cells = np.array([c for c, _, _ in items], dtype=float)
    health = np.array([h for _, h, _ in items])
    found = np.array([k is not None for _, _, k in items])
    ms = 13 if big else 11
    ax.scatter(cells[:, 0], cells[:, 1], marker=VICTIM_MARKER, s=ms ** 2,
               c=health_colour(health), edgecolors="k", linewidths=0.6, zorder=9, gid="victims")
    if found.any():
        ax.scatter(cells[found, 0], cells[found, 1], marker="o", s=(1.45 * ms) ** 2,
                   facecolors="none", edgecolors="k", linewidths=1.3, zorder=9, gid="victims:found")
    box = {"boxstyle": "round,pad=0.12", "fc": "white", "alpha": 0.85, "lw": 0}
    for c, _h, step in items:
        if step is not None:
            left = c[0] > lx - 4
            ax.annotate(f"{step}", c, textcoords="offset points", xytext=(-8 if left else 8, 3),
                        ha="right" if left else "left", fontsize=7 if big else 6, zorder=10,
                        bbox=box)
    n_found = int(found.sum())
    return [
        Line2D([], [], marker=VICTIM_MARKER, ls="none", ms=11, mfc=HEALTH_COLOURS(0.75), mec="k",
               mew=0.6, label="victim (fill: health; grey: deceased)"),
        Line2D([], [], marker="o", ls="none", ms=12, mfc="none", mec="k", mew=1.3,
               label=f"ring: found ({n_found}), number: step k"),
        Line2D([], [], marker=VICTIM_MARKER, ls="none", ms=11, mfc=HEALTH_COLOURS(0.35),
               mec="k", mew=0.6, label=f"no ring: never found ({len(items) - n_found})"),
    ]


def _keys(fig: Figure, ax, run: StoredRun, im, first: int) -> None:
    """Colour bars: certainty, victim health, and the time key of the paths' fade."""
    health = ScalarMappable(norm=BoundaryNorm(np.linspace(0, 100, HEALTH_BANDS + 1),
                                              HEALTH_BANDS), cmap=HEALTH_COLOURS)
    fig.colorbar(health, ax=ax, fraction=0.03, pad=0.01, label="victim health",
                 ticks=np.linspace(0, 100, 6))
    fig.colorbar(im, ax=ax, fraction=0.03, pad=0.01, label="final scan certainty")
    grey = ListedColormap(fade_colours("black", 64), name="saropt_fade")
    steps = ScalarMappable(norm=Normalize(first, max(run.steps, first + 1)), cmap=grey)
    cb = fig.colorbar(steps, ax=ax, orientation="horizontal", fraction=0.04, pad=0.02,
                      aspect=45)
    cb.set_label("time key of the paths: pale at the first step drawn, full colour at the "
                 "last (step k)", fontsize=8)
    cb.ax.set_gid("time_key")
    cb.ax.tick_params(labelsize=7.5)
    cb.ax.xaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))


def paths_figure(run: Any) -> Figure:
    """The robots' paths over the final certainty map.

    ``run``: see :func:`saropt.stored.as_run`.  Every marker sits on its cell.  Each
    robot's path fades from pale (old) to its full colour (new), with a time key; it
    starts at the robot's marker drawn hollow (with its perception field dotted around
    it, up to 6 robots) and ends at the marker filled.  Victims are stars filled by their
    health, at the cell of their first detection with a ring and that step ``k``, or
    unringed at their final cell if never found.  A run of more than :data:`TAIL_STEPS`
    steps shows its last TAIL_STEPS steps of path, and beside it which robot stood on
    each cell (:func:`visit_counts`).  Artists carry ``gid`` labels ``path:<i>``,
    ``start:<i>``, ``end:<i>``, ``victims``, ``victims:found``, ``visits``.
    """
    run = as_run(run)
    lx, ly = run.shape
    long_run = run.steps > TAIL_STEPS
    first = run.steps - TAIL_STEPS if long_run else 0
    w = 7.5 if lx >= ly else max(4.5, 7.5 * lx / ly)
    panels = 2 if long_run else 1
    fig = new_figure((w * panels + 1.8, w * ly / lx + 2.6), layout="constrained")
    axes = fig.subplots(1, panels, squeeze=False)[0]
    ax = axes[0]
    im = draw_world(ax, run.final_certainty, run.obstacles)
    handles = _draw_robots(ax, run, first, fields=run.n_robots <= 6)
    handles += _draw_victims(ax, run)
    grey = "0.35"
    handles += [
        Line2D([], [], marker="o", ls="none", ms=9, mfc="white", mec=grey, mew=2.0,
               label="hollow: start (step 0)"),
        Line2D([], [], marker="o", ls="none", ms=9, mfc=grey, mec="k", mew=1.0,
               label=f"filled: end (step {run.steps})"),
        Patch(fc=OBSTACLE_COLOUR, label="obstacle"),
    ]
    _keys(fig, axes[0], run, im, first)
    if long_run:
        _draw_visits(fig, axes[1], run)
    ncol = 4 if run.n_robots <= 12 else 5
    fig.legend(handles=handles, loc="outside lower center", ncol=ncol, fontsize=7.5,
               frameon=False)
    found = int(run.found[-1]) if len(run.found) else 0
    drawn = f"paths of the last {TAIL_STEPS} steps" if long_run else "paths"
    fig.suptitle(f"{run_title(run)}\nfinal certainty {run.certainty_percent[-1]:.1f} %, victims "
                 f"found {found}/{run.n_victims}; {drawn} on the final certainty map", fontsize=9)
    return fig


def plot_paths(run: Any) -> bytes:
    """``paths.png``: :func:`paths_figure` as PNG bytes."""
    return figure_png(paths_figure(run))
