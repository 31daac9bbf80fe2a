"""The report's figures (PNG bytes), one scenario at a time, from grouped stored runs.

Each label keeps one colour and line style in every figure.  Bands: mean +/- one standard
deviation, clipped to the range (darker), and min..max (lighter) across the group's runs.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from saropt.plots import figure_png
from saropt.studies.aggregate import Group, first_detections

__all__ = [
    "certainty_figure",
    "conflicts_figure",
    "decision_figure",
    "label_colours",
    "victims_figure",
]


def label_colours(groups: list[Group]) -> dict[str, str]:
    """One colour per label, in order of first appearance."""
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    out: dict[str, str] = {}
    for g in groups:
        if g.label not in out:
            out[g.label] = cycle[len(out) % len(cycle)]
    return out


_LINES = ("-", "--", "-.", ":")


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


def certainty_figure(groups: list[Group], colours: dict[str, str], title: str) -> bytes:
    """Total scan certainty S(k) [% of its maximum] over time, per label."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for g in groups:
        _band(ax, g.curve("certainty_percent"), colours[g.label], g.label, _style(g.label, colours))
    ax.set_xlabel("time step k")
    ax.set_ylabel("total scan certainty [%]")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title)
    return figure_png(fig)


def _boxes(ax, data: list[np.ndarray], labels: list[str], colours: list[str], ylabel: str) -> None:
    pos = np.arange(1, len(data) + 1)
    shown = [d if len(d) else np.array([np.nan]) for d in data]
    bp = ax.boxplot(shown, positions=pos, widths=0.6, patch_artist=True, showfliers=True)
    for patch, c in zip(bp["boxes"], colours):
        patch.set_facecolor(c)
        patch.set_alpha(0.45)
    for p, d in zip(pos, data):
        if len(d):
            ax.plot(np.full(len(d), p) + np.linspace(-0.15, 0.15, len(d)), d, ".", color="k",
                    ms=3, alpha=0.6)
    ax.set_xticks(pos)
    ax.set_xticklabels(labels, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, axis="y")


def victims_figure(groups: list[Group], colours: dict[str, str], title: str) -> bytes:
    """(a) victims found and (b) deceased over time; (c) detection step, (d) health at detection."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    for g in groups:
        style = _style(g.label, colours)
        _band(axes[0, 0], g.curve("victims_found"), colours[g.label], g.label, style)
        _band(axes[0, 1], g.curve("victims_deceased"), colours[g.label], g.label, style)
    for ax, what in ((axes[0, 0], "victims found"), (axes[0, 1], "victims deceased")):
        ax.set_xlabel("time step k")
        ax.set_ylabel(what)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="upper left")
    firsts = [first_detections(g) for g in groups]
    labels = [g.label for g in groups]
    cols = [colours[g.label] for g in groups]
    _boxes(axes[1, 0], [f[0] for f in firsts], labels, cols, "detection time step")
    _boxes(axes[1, 1], [f[1] for f in firsts], labels, cols, "health at detection")
    for ax, tag in zip(axes.ravel(), "abcd"):
        ax.set_title(f"({tag})", loc="left", fontsize=9)
    fig.suptitle(title)
    fig.tight_layout()
    return figure_png(fig)


def _bars(groups: list[Group], colours: dict[str, str], column: str, ylabel: str, title: str,
          log: bool = False) -> bytes:
    fig, ax = plt.subplots(figsize=(7, 3.8))
    vals = [g.values(column) for g in groups]
    means = [float(np.nanmean(v)) for v in vals]
    errs = [float(np.nanstd(v, ddof=1)) if len(v) > 1 else 0.0 for v in vals]
    x = np.arange(len(groups))
    ax.bar(x, means, yerr=errs, color=[colours[g.label] for g in groups], alpha=0.8, capsize=4)
    for xi, m in zip(x, means):
        ax.annotate(f"{m:.3g}", (xi, m), textcoords="offset points", xytext=(0, 3), ha="center",
                    fontsize=8)
    ax.set_xticks(x)
    ax.set_xticklabels([g.label for g in groups], rotation=20, ha="right", fontsize=8)
    ax.set_ylabel(ylabel)
    if log and all(m > 0 for m in means):
        ax.set_yscale("log")
    ax.grid(alpha=0.3, axis="y")
    ax.set_title(title)
    return figure_png(fig)


def decision_figure(groups: list[Group], colours: dict[str, str], title: str) -> bytes:
    """Mean decision time per step, per label (error bar: std across runs)."""
    return _bars(groups, colours, "mean_decision_time_s", "mean decision time per step [s]", title,
                 log=True)


def conflicts_figure(groups: list[Group], colours: dict[str, str], title: str) -> bytes:
    """Steps with a search conflict, per label (error bar: std across runs)."""
    return _bars(groups, colours, "conflict_steps", "steps with a search conflict", title)
