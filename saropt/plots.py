"""The two PNG plots of a run: certainty over time, and the robots' paths over the final map."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from saropt.metrics import certainty_percent
from saropt.simulation import RunRecord

__all__ = ["figure_png", "plot_certainty", "plot_paths"]


def figure_png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def plot_certainty(rec: RunRecord) -> bytes:
    """Total scan certainty S(k) in percent of its maximum, per step."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(np.arange(len(rec.certainty)), certainty_percent(rec), lw=1.8)
    ax.set_xlabel("time step k")
    ax.set_ylabel("total scan certainty [%]")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.set_title(f"{rec.scenario.name}: {rec.scenario.controller}")
    return figure_png(fig)


def plot_paths(rec: RunRecord) -> bytes:
    """The robots' paths over the final certainty map, with obstacles and victims."""
    lx, ly = rec.final_z.shape
    fig, ax = plt.subplots(figsize=(7, 7 * ly / lx + 0.8))
    im = ax.imshow((1.0 - rec.final_z).T, origin="lower", cmap="Greys_r", vmin=0, vmax=1,
                   extent=(-0.5, lx - 0.5, -0.5, ly - 0.5), alpha=0.85)
    ox, oy = np.nonzero(rec.layout.obstacles)
    ax.scatter(ox, oy, marker="s", s=30, c="black", label="obstacle")
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i in range(rec.positions.shape[1]):
        p = rec.positions[:, i]
        c = colors[i % len(colors)]
        ax.plot(p[:, 0], p[:, 1], "-", color=c, lw=1.5, label=f"robot {i}")
        ax.plot(p[0, 0], p[0, 1], "o", color=c, ms=7)
    vp = rec.victim_positions
    if len(vp):
        found = {d.victim for d in rec.detections}
        f = np.array([v in found for v in range(len(vp))])
        ax.scatter(vp[f, 0], vp[f, 1], marker="*", s=90, c="tab:green", label="victim (found)")
        ax.scatter(vp[~f, 0], vp[~f, 1], marker="*", s=90, c="tab:red", label="victim (not found)")
    ax.set_xlim(-0.5, lx - 0.5)
    ax.set_ylim(-0.5, ly - 0.5)
    ax.set_aspect("equal")
    fig.colorbar(im, ax=ax, fraction=0.03, label="final scan certainty")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=5, fontsize=8, frameon=False)
    ax.set_title(f"{rec.scenario.name}: {rec.scenario.controller} paths")
    return figure_png(fig)
