"""The colours and markers of every saropt figure (``paths.png``, ``certainty.png``, GIF/MP4).

Robots: robot ``i`` (0-based) is drawn in :func:`robot_colour` ``(i)`` with the marker
:func:`robot_marker` ``(i)``.  :data:`ROBOT_COLOURS` holds 20 colours, every pair at
least 25 apart in CIELAB (Delta E 1976; 2.3 is a just-noticeable difference) and at
least 20 from the certainty map's white-to-blue scale; the first eight are
matplotlib's ``tab10`` without its blue and grey, the other twelve were added one at a
time as the colour farthest from all chosen ones.  Robots 21-40 reuse the colours
with the second marker of :data:`ROBOT_MARKERS`, and so on, so that up to
``20 * len(ROBOT_MARKERS)`` robots have a distinct (colour, marker) pair.

Victims are the same marker everywhere (:data:`VICTIM_MARKER`, a star), filled by
their health on :data:`HEALTH_CMAP` (viridis: perceptually uniform and readable with
red-green colour blindness), grey once deceased, with a black ring once found.

This module holds names and numbers only; it does not import matplotlib.
"""

from __future__ import annotations

__all__ = [
    "CERTAINTY_CMAP_NAME",
    "CERTAINTY_CMAP_TOP",
    "CURVE_COLOUR",
    "DEAD_COLOUR",
    "HEALTH_CMAP",
    "OBSTACLE_COLOUR",
    "ROBOT_COLOURS",
    "ROBOT_MARKERS",
    "SUPERVISOR_COLOUR",
    "VICTIM_MARKER",
    "robot_colour",
    "robot_marker",
]

ROBOT_COLOURS = (
    "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#bcbd22", "#17becf",
    "#6900b4", "#005a3c", "#f0b478", "#a5d296", "#ff0078", "#69690f", "#f03ce1", "#0069ff",
    "#87e10f", "#960f4b", "#ff8787", "#964b00",
)
"""The 20 robot colours, in the order robots get them."""

ROBOT_MARKERS = ("o", "D", "^", "v", "p", "h")
"""Robot ``i`` has marker ``ROBOT_MARKERS[(i // 20) % 6]``: a circle for the first 20."""

VICTIM_MARKER = "*"
HEALTH_CMAP = "viridis"
"""Victim health 0 -> dark purple, 100 -> yellow (matplotlib colormap name)."""
DEAD_COLOUR = "0.55"
OBSTACLE_COLOUR = "black"
SUPERVISOR_COLOUR = "crimson"
CURVE_COLOUR = "tab:blue"
CERTAINTY_CMAP_NAME = "Blues"
CERTAINTY_CMAP_TOP = 0.72
"""Scan certainty 0 -> white, 1 -> ``Blues`` at 0.72 (a medium blue): black obstacles
stand out on either end."""


def robot_colour(i: int) -> str:
    """The colour of robot ``i`` (0-based) in every saropt figure."""
    return ROBOT_COLOURS[i % len(ROBOT_COLOURS)]


def robot_marker(i: int) -> str:
    """The marker of robot ``i`` (0-based): a circle for the first 20, then other shapes."""
    return ROBOT_MARKERS[(i // len(ROBOT_COLOURS)) % len(ROBOT_MARKERS)]
