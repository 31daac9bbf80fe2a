"""The report's figures, one scenario at a time, from grouped stored runs.

Each label keeps one colour and line style in every figure.  Curves over time: the
line is the mean over the group's runs; the darker band is mean +/- one standard
deviation (clipped to the runs' range), the lighter band the runs' min..max; a
group of one run has no band.  Every such figure says so in its caption
(:data:`BAND_CAPTION`).  Per-run values (detection step, health at detection,
conflict steps, decision time) are shown as points, one per run or victim, with a
box (quartiles, whiskers to 1.5 IQR) only where a label has at least
:data:`MIN_BOX` of them from more than one run (no box plot for a single run).
"""

from __future__ import annotations

import matplotlib
import numpy as np

from saropt.plots import figure_png, new_figure
from saropt.studies.aggregate import Group, decision_column, first_detections

__all__ = ["BAND_CAPTION", "MIN_BOX", "certainty_plot", "conflicts_plot", "decision_plot",
           "label_colours", "scenario_figures", "victims_plot"]


def label_colours(groups: list[Group]) -> dict[str, str]:
    """One colour per label, in order of first appearance."""
    cycle = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    out: dict[str, str] = {}
    for g in groups:
        if g.label not in out:
            out[g.label] = cycle[len(out) % len(cycle)]
    return out


_LINES = ("-", "--", "-.", ":")

MIN_BOX = 3
"""Fewest values for which a box is drawn (below that, only the points)."""

BAND_CAPTION = ("line: mean over the runs (n in the legend); dark band: mean ± 1 standard deviation, "
                "clipped to the runs' range; light band: min..max over the runs; n = 1: no band")
"""What the bands of the curves over time mean (printed under those figures)."""


def _band(ax, data: np.ndarray, colour: str, label: str, style: str = "-") -> None:
    x = np.arange(data.shape[1])
    mean = data.mean(axis=0)
    ax.plot(x, mean, color=colour, lw=1.8, ls=style, label=f"{label} (n={data.shape[0]})")
    if data.shape[0] > 1:
        std = data.std(axis=0, ddof=1)
        lo, hi = data.min(axis=0), data.max(axis=0)
        ax.fill_between(x, np.maximum(mean - std, lo), np.minimum(mean + std, hi), color=colour,
                        alpha=0.25, lw=0)
        ax.fill_between(x, lo, hi, color=colour, alpha=0.08, lw=0)


def _style(label: str, colours: dict[str, str]) -> str:
    """A line style per label, so that coinciding curves stay visible."""
    return _LINES[list(colours).index(label) % len(_LINES)]


def certainty_plot(groups: list[Group], colours: dict[str, str], title: str):
    """Total scan certainty S(k) [% of its maximum] over time, per label."""
    fig = new_figure((7, 4))
    ax = fig.subplots()
    for g in groups:
        _band(ax, g.curve("certainty_percent"), colours[g.label], g.label, _style(g.label, colours))
    ax.set_xlabel("time step k")
    ax.set_ylabel("total scan certainty [%]")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title)
    fig.text(0.01, 0.005, BAND_CAPTION, fontsize=6.5, ha="left", va="bottom", wrap=True)
    fig.subplots_adjust(bottom=0.17)
    return fig


def _boxes(ax, data: list[np.ndarray], labels: list[str], colours: list[str], ylabel: str,
           runs: list[int] | None = None) -> None:
    """Points per label, and a box where a label has >= MIN_BOX points from more than one run."""
    pos = np.arange(1, len(data) + 1)
    runs = runs if runs is not None else [len(d) for d in data]
    boxed = [k for k, d in enumerate(data) if len(d) >= MIN_BOX and runs[k] > 1]
    if boxed:
        bp = ax.boxplot([data[k] for k in boxed], positions=pos[boxed], widths=0.6,
                        patch_artist=True, showfliers=False)
        for patch, k in zip(bp["boxes"], boxed):
            patch.set_facecolor(colours[k])
            patch.set_alpha(0.45)
    for k, (p, d, c) in enumerate(zip(pos, data, colours)):
        if len(d):
            big = k not in boxed
            jitter = np.linspace(-0.15, 0.15, len(d)) if len(d) > 1 else np.zeros(1)
            ax.plot(np.full(len(d), p) + jitter, d, "o" if big else ".", color=c if big else "k",
                    mec="k", ms=7 if big else 3, alpha=0.8 if big else 0.6)
    ax.set_xlim(0.4, len(data) + 0.6)
    ax.set_xticks(pos)
    ax.set_xticklabels(labels, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, axis="y")


def victims_plot(groups: list[Group], colours: dict[str, str], title: str):
    """(a) victims found and (b) deceased over time; (c) detection step, (d) health at detection."""
    fig = new_figure((11, 7.5))
    axes = fig.subplots(2, 2)
    for g in groups:
        style = _style(g.label, colours)
        _band(axes[0, 0], g.curve("victims_found"), colours[g.label], g.label, style)
        _band(axes[0, 1], g.curve("victims_deceased"), colours[g.label], g.label, style)
    for ax, what in ((axes[0, 0], "victims found"), (axes[0, 1], "victims deceased")):
        ax.set_xlabel("time step k")
        ax.set_ylabel(what)
        ax.grid(alpha=0.3)
        ax.set_ylim(0, max(ax.get_ylim()[1], 1.0))
    axes[0, 0].legend(fontsize=7, loc="upper left")
    firsts = [first_detections(g) for g in groups]
    labels = [g.label for g in groups]
    cols = [colours[g.label] for g in groups]
    runs = [len(g.runs) for g in groups]
    _boxes(axes[1, 0], [f[0] for f in firsts], labels, cols, "detection time step", runs)
    _boxes(axes[1, 1], [f[1] for f in firsts], labels, cols, "health at detection", runs)
    for ax, tag, what in zip(axes.ravel(), "abcd", ("victims found", "victims deceased (health 0)",
                                                     "first detection of each victim",
                                                     "health at the first detection")):
        ax.set_title(f"({tag}) {what}", loc="left", fontsize=9)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    fig.text(0.01, 0.005, "(a), (b): " + BAND_CAPTION + ". (c), (d): one point per detected victim "
             f"over all runs; box where a label has at least {MIN_BOX} from more than one run.",
             fontsize=6.5, ha="left", va="bottom", wrap=True)
    return fig


def decision_plot(groups: list[Group], colours: dict[str, str], title: str):
    """Mean decision time per step, one row per label: bar = mean over runs, points = the runs;
    CPU seconds where every run recorded them (:func:`decision_column`).

    Horizontal bars on a log axis, the mean written at the end of its own bar, so
    that labels of nearby values never collide.  Returns the matplotlib figure.
    """
    column = decision_column(groups)
    vals = [g.values(column) for g in groups]
    fig = new_figure((7, 0.55 * len(groups) + 1.6))
    ax = fig.subplots()
    y = np.arange(len(groups))[::-1]
    means = np.array([float(np.nanmean(v)) for v in vals])
    every = np.concatenate(vals)
    positive = every[np.isfinite(every) & (every > 0)]
    floor = float(positive.min()) / 3 if len(positive) else 1e-6  # log axis: 0 drawn at the floor
    ax.barh(y, np.maximum(means, floor), color=[colours[g.label] for g in groups], alpha=0.55,
            height=0.6)
    for yi, v in zip(y, vals):
        if len(v) > 1:
            ax.plot(np.maximum(v, floor), yi + np.linspace(-0.18, 0.18, len(v)), ".", color="k",
                    ms=3, alpha=0.6)
    ax.set_xscale("log")
    lo, hi = floor / 2, max(float(np.nanmax(every)), floor) * 30
    ax.set_xlim(lo, hi)
    for yi, m, v in zip(y, means, vals):
        ax.annotate(f"{m:.3g} s (n={len(v)})", (max(m, floor, float(np.nanmax(v))), yi),
                    textcoords="offset points", xytext=(6, 0), va="center", fontsize=8)
    ax.set_yticks(y)
    ax.set_yticklabels([g.label for g in groups], fontsize=8)
    ax.set_xlabel("mean decision time per step ["
                  + ("CPU s" if column == "mean_decision_cpu_s" else "s") + "] (log scale)")
    ax.grid(alpha=0.3, axis="x")
    ax.set_title(title)
    fig.text(0.01, 0.005, "bar: mean over the runs; points: one per run", fontsize=6.5)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    return fig


def conflicts_plot(groups: list[Group], colours: dict[str, str], title: str):
    """Steps with a search conflict per run, per label: the runs as points, a box from 3 runs.

    No error bars (a count cannot go below 0): the distribution itself.  Returns the figure.
    """
    vals = [g.values("conflict_steps") for g in groups]
    fig = new_figure((7, 3.8))
    ax = fig.subplots()
    _boxes(ax, vals, [g.label for g in groups], [colours[g.label] for g in groups],
           "steps with a search conflict (per run)")
    for k, v in enumerate(vals, start=1):
        if len(v):
            ax.plot([k - 0.3, k + 0.3], [np.mean(v)] * 2, "-", color="firebrick", lw=1.5)
    ax.set_ylim(bottom=0)
    ax.set_title(title)
    fig.text(0.01, 0.005, f"points: one per run; box (quartiles, whiskers 1.5 IQR) from {MIN_BOX} "
             "runs; red line: mean", fontsize=6.5)
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return fig


FIGURES = {"certainty": (certainty_plot, "total scan certainty"),
           "victims": (victims_plot, "victim detection"),
           "decision_time": (decision_plot, "decision time per step"),
           "conflicts": (conflicts_plot, "search conflicts")}
"""The figures of a scenario: name -> (plot, title after the scenario's name)."""


def scenario_figures(groups: list[Group], colours: dict[str, str], scenario: str) -> dict[str, bytes]:
    """name -> PNG bytes of every figure of :data:`FIGURES` for one scenario's groups."""
    return {name: figure_png(plot(groups, colours, f"{scenario}: {what}"))
            for name, (plot, what) in FIGURES.items()}
