"""The two PNG plots of a run: certainty over time (``certainty.png``) and the robots'
paths over the final certainty map (``paths.png``).

:func:`certainty_figure` and :func:`paths_figure` draw a :class:`~saropt.stored.StoredRun`
(a run read from its files, or built from an in-memory record) and return the
matplotlib :class:`~matplotlib.figure.Figure`; :func:`plot_certainty` and
:func:`plot_paths` return the PNG bytes that ``saropt solve`` writes.  Figures are
made without pyplot's global state, so threads and worker processes can draw at once.

Colours: the certainty map runs from white (0) to a medium blue (1) and obstacle
cells are filled black, which stands out on both ends; the robots' palette
(:data:`ROBOT_COLOURS`) holds no green, red, grey or blue, the colours of the
victims' markers and of the map.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch
from matplotlib.ticker import MaxNLocator

from saropt.metrics import RISE_LEVELS
from saropt.simulation import RunRecord
from saropt.stored import StoredRun

__all__ = [
    "CERTAINTY_CMAP",
    "OBSTACLE_COLOUR",
    "ROBOT_COLOURS",
    "SUPERVISOR_COLOUR",
    "VICTIM_COLOURS",
    "certainty_figure",
    "draw_world",
    "figure_png",
    "new_figure",
    "paths_figure",
    "plot_certainty",
    "plot_paths",
    "robot_colour",
    "run_title",
]

ROBOT_COLOURS = ("darkorange", "darkviolet", "saddlebrown", "deeppink", "olive", "teal")
"""Robot i is drawn in ``ROBOT_COLOURS[i % 6]`` (as in the case-study figures)."""

VICTIM_COLOURS = {"found": "limegreen", "found deceased": "dimgrey", "not found": "red"}
"""Victim markers of ``paths.png``: found alive, found with health 0, never found."""

OBSTACLE_COLOUR = "black"
SUPERVISOR_COLOUR = "crimson"

CERTAINTY_CMAP = ListedColormap(plt.get_cmap("Blues")(np.linspace(0.0, 0.72, 256)),
                                name="saropt_certainty")
"""Scan certainty 0 -> white, 1 -> medium blue: black obstacles stay visible on either end."""


def robot_colour(i: int) -> str:
    """The colour of robot ``i`` (0-based) in every saropt figure."""
    return ROBOT_COLOURS[i % len(ROBOT_COLOURS)]


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A figure with an Agg canvas, outside pyplot's registry of open figures."""
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def figure_png(fig, dpi: int = 110) -> bytes:
    """``fig`` as PNG bytes (tight bounding box); the figure is closed."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _as_run(run: StoredRun | RunRecord) -> StoredRun:
    return run if isinstance(run, StoredRun) else StoredRun.from_record(run)


def _uses_solver(controller: str) -> bool:
    from saropt.checks import uses_solver
    from saropt.registry import RegistryError

    try:
        return uses_solver(controller)
    except RegistryError:
        return False


def run_title(run: StoredRun) -> str:
    """``scenario: controller (solver), seed s, T steps``; the solver only for a controller
    that uses one."""
    solver = f" ({run.solver})" if run.solver and _uses_solver(run.controller) else ""
    return f"{run.name}: {run.controller}{solver}, seed {run.seed}, {run.steps} steps"


# ---------------------------------------------------------------- certainty.png


def certainty_figure(run: StoredRun | RunRecord) -> Figure:
    """Total scan certainty S(k) [% of its maximum] per step, with the rise times to
    50/70/80/85/90 %, each victim's first detection and every supervisor call.

    Detections are points on the curve (green: the victim was alive, grey: found
    with health 0); supervisor calls are ticks along the top edge (crossed: the call
    failed).  Artists carry labels (``gid``) ``certainty``, ``rise:<level>``,
    ``detections``, ``supervisor_calls``.
    """
    run = _as_run(run)
    pct = run.certainty_percent
    k = np.arange(len(pct))
    fig = new_figure((7.2, 4.2))
    ax = fig.add_subplot()
    ax.plot(k, pct, lw=1.8, color="tab:blue", label="total scan certainty S(k)", gid="certainty",
            zorder=3)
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
    first = run.first_detections()
    if first:
        steps = np.array([d.step for d in first.values()])
        alive = np.array([d.health > 0 for d in first.values()])
        for mask, colour, what in ((alive, VICTIM_COLOURS["found"], "alive"),
                                   (~alive, VICTIM_COLOURS["found deceased"], "deceased")):
            if mask.any():
                ax.plot(steps[mask], pct[steps[mask]], "v", ms=6, color=colour, mec="k", mew=0.5,
                        zorder=5, ls="none", gid="detections",
                        label=f"victim found, {what} ({int(mask.sum())})")
    calls = run.supervisor_calls
    if calls:
        cs = np.array([c.step for c in calls])
        failed = np.array([c.failed for c in calls])
        ax.plot(cs[~failed], np.full((~failed).sum(), 98.5), "|", ms=9, mew=1.2,
                color=SUPERVISOR_COLOUR, ls="none", gid="supervisor_calls",
                label=f"supervisor call ({len(calls)})")
        if failed.any():
            ax.plot(cs[failed], np.full(failed.sum(), 98.5), "x", ms=6, mew=1.2,
                    color=SUPERVISOR_COLOUR, ls="none", gid="supervisor_calls",
                    label=f"failed supervisor call ({int(failed.sum())})")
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


def plot_certainty(run: StoredRun | RunRecord) -> bytes:
    """``certainty.png``: :func:`certainty_figure` as PNG bytes."""
    return figure_png(certainty_figure(run))


# ---------------------------------------------------------------- paths.png


def draw_world(ax, certainty: np.ndarray, obstacles: np.ndarray, cell_grid: bool = True):
    """The certainty map and the filled obstacle cells on ``ax``, cell-aligned integer ticks."""
    lx, ly = certainty.shape
    ext = (-0.5, lx - 0.5, -0.5, ly - 0.5)
    im = ax.imshow(np.asarray(certainty).T, origin="lower", cmap=CERTAINTY_CMAP, vmin=0, vmax=1,
                   extent=ext, interpolation="nearest", gid="certainty_map")
    rgba = np.zeros((ly, lx, 4))
    rgba[np.asarray(obstacles, dtype=bool).T] = matplotlib.colors.to_rgba(OBSTACLE_COLOUR)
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


def _fading_path(p: np.ndarray, colour: str, gid: str) -> LineCollection:
    """A path as segments whose colour goes from a pale tint (first step) to ``colour`` (last)."""
    seg = np.stack([p[:-1], p[1:]], axis=1)
    base = np.array(matplotlib.colors.to_rgb(colour))
    t = np.linspace(0.0, 1.0, max(1, len(seg)))[:, None]
    rgb = (0.25 + 0.75 * t) * base + (0.75 - 0.75 * t) * 1.0
    return LineCollection(seg, colors=np.clip(rgb, 0, 1), linewidths=1.3, zorder=6, gid=gid,
                          capstyle="round", joinstyle="round")


def paths_figure(run: StoredRun | RunRecord) -> Figure:
    """The robots' paths over the final certainty map.

    Obstacles are filled black; each robot's path starts at a circle (with its
    perception field dotted around it) and ends at a square; each victim is a star
    at the cell where it was first detected, annotated with that step ``k``
    (green: alive then, grey: health 0 then), or a red star at its final cell if no
    robot found it.  Artists carry ``gid`` labels: ``path:<i>``, ``start:<i>``,
    ``end:<i>``, ``victims:<kind>``.
    """
    run = _as_run(run)
    lx, ly = run.shape
    long_run = run.steps > 60
    w = 8.0 if lx >= ly else max(4.5, 8.0 * lx / ly)
    h = w * ly / lx + 1.9
    fig = new_figure((w + 1.2, h))
    ax = fig.add_subplot()
    im = draw_world(ax, run.final_certainty, run.obstacles)
    n = run.n_robots
    handles = []
    box = {"boxstyle": "round,pad=0.15", "fc": "white", "alpha": 0.85, "lw": 0}
    for i in range(n):
        colour = robot_colour(i)
        off = 0.12 * (i - (n - 1) / 2)
        p = run.positions[:, i].astype(float) + off
        if long_run:
            ax.add_collection(_fading_path(p, colour, gid=f"path:{i}"))
        else:
            ax.plot(p[:, 0], p[:, 1], "-", color=colour, lw=2.0, alpha=0.9, zorder=6,
                    gid=f"path:{i}", solid_joinstyle="round")
            ax.plot(p[1:, 0], p[1:, 1], ".", color=colour, ms=4, zorder=6)
        ax.plot(p[0, 0], p[0, 1], "o", color=colour, mec="k", mew=1.0, ms=10, zorder=8,
                gid=f"start:{i}", clip_on=False)
        ax.plot(p[-1, 0], p[-1, 1], "s", color=colour, mec="k", mew=1.0, ms=8.5, zorder=8,
                gid=f"end:{i}", clip_on=False)
        ax.annotate(f"a{i + 1}", (p[0, 0], p[0, 1]), textcoords="offset points", xytext=(7, -13),
                    fontsize=8, color=colour, weight="bold", zorder=10, bbox=box)
        s = run.sensors[i]
        ax.add_patch(Circle(tuple(run.positions[0, i]), s.radius, fill=False, ls=":",
                            color=colour, lw=1.1, zorder=4))
        handles.append(Line2D([], [], color=colour, lw=2,
                              label=f"a{i + 1} (r_p {s.radius:g}, eta {s.eta:g})"))
    first = run.first_detections()
    kinds = {"found": [], "found deceased": [], "not found": []}
    for v in range(run.n_victims):
        d = first.get(v)
        if d is None:
            kinds["not found"].append((v, run.victim_track[-1, v], None))
        else:
            kind = "found" if d.health > 0 else "found deceased"
            kinds[kind].append((v, run.victim_track[d.step, v], d.step))
    fs = 7 if run.n_victims <= 12 else 6
    for kind, items in kinds.items():
        if not items:
            continue
        cells = np.array([c for _, c, _ in items], dtype=float)
        ax.plot(cells[:, 0], cells[:, 1], "*", ls="none", color=VICTIM_COLOURS[kind], mec="k",
                mew=0.6, ms=13 if run.n_victims <= 12 else 11, zorder=9, gid=f"victims:{kind}")
        for _v, c, step in items:
            if step is None:
                continue
            left = c[0] > lx - 4
            ax.annotate(f"{step}", c, textcoords="offset points", xytext=(-6 if left else 6, 3),
                        ha="right" if left else "left", fontsize=fs, zorder=10, bbox=box)
        handles.append(Line2D([], [], marker="*", ls="none", color=VICTIM_COLOURS[kind], mec="k",
                              mew=0.6, ms=11, label=f"victim {kind} ({len(items)})"))
    handles += [
        Line2D([], [], marker="o", ls="none", mfc="white", mec="k", ms=8, label="start"),
        Line2D([], [], marker="s", ls="none", mfc="white", mec="k", ms=7, label="end"),
        Patch(fc=OBSTACLE_COLOUR, label="obstacle"),
    ]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.11), ncol=4,
              fontsize=7.5, frameon=False)
    fig.colorbar(im, ax=ax, fraction=0.03, pad=0.02, label="final scan certainty")
    found = int(run.found[-1]) if len(run.found) else 0
    fade = "; paths darken with time" if long_run else ""
    ax.set_title(f"{run_title(run)}\nfinal certainty {run.certainty_percent[-1]:.1f} %, victims "
                 f"found {found}/{run.n_victims}; star: where first found, number: step k{fade}",
                 fontsize=9)
    return fig


def plot_paths(run: StoredRun | RunRecord) -> bytes:
    """``paths.png``: :func:`paths_figure` as PNG bytes."""
    return figure_png(paths_figure(run))
