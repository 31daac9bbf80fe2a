"""The case layouts keep every sentence of the paper's description (the geometry their files state)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from saropt.studies.outcomes import LAYOUT
from saropt.studies.spec import load_study

REPO = Path(__file__).resolve().parent.parent
LAYOUTS = REPO / "studies" / "cases" / "layouts"


def cells(rect) -> np.ndarray:
    x0, y0, x1, y1 = rect
    return np.array([(x, y) for x in range(x0, x1 + 1) for y in range(y0, y1 + 1)])


def scenarios(name: str) -> list[tuple[str, dict]]:
    study = load_study(LAYOUTS / name)
    return [(n, data) for n, _, data in study.scenarios]


def moves(a, b) -> np.ndarray:
    """Moves between cells on the 8-neighbour grid without obstacles (Chebyshev distance)."""
    return np.abs(np.asarray(b) - np.asarray(a)).max(axis=-1)


def dist(a, b) -> np.ndarray:
    return np.sqrt(((np.asarray(b) - np.asarray(a)) ** 2).sum(axis=-1))


@pytest.mark.parametrize("name, data", scenarios("case4_layouts.yaml"))
def test_case4_layouts_fit_the_text(name, data):
    assert LAYOUT.match(name)
    a1, a2 = (np.array(r["start"]) for r in data["robots"])
    assert list(a1) == [7, 6] and list(a2) == [7, 8]  # Table 3, 0-based
    (e1, v1), (e2, v2) = ((cells(r["rectangle"]), r["value"]) for r in data["initial_certainty"]["regions"])
    assert (v1, v2, data["initial_certainty"]["default"]) == (0.0, 0.3, 0.9)
    assert not data.get("victims", {}).get("placed")
    # E'1 on a1's side, inside both fields and off their rims; E'2 outside both fields
    assert dist(a1, e1).min() < dist(a2, e1).min()
    assert dist(a1, e1).min() == 1 and dist(a2, e1).min() == 3 < 4
    assert dist(a2, e2).min() >= 5 and dist(a1, e2).min() >= 5
    assert not {tuple(c) for c in e1} & {tuple(c) for c in e2}


@pytest.mark.parametrize("name, data", scenarios("case2_layouts.yaml"))
def test_case2_layouts_fit_the_text(name, data):
    assert LAYOUT.match(name)
    a1, a2 = (np.array(r["start"]) for r in data["robots"])
    assert list(a1) == [5, 9] and list(a2) == [5, 7]  # Table 3, 0-based
    (v,) = data["victims"]["placed"]
    v1 = np.array(v["position"])
    (region,) = data["initial_certainty"]["regions"]
    e = cells(region["rectangle"])
    assert region["value"] == 0.0 and data["initial_certainty"]["default"] == 1.0
    # both robots reach v1 in 4 moves, a1 is the farther, v1 closer than every cell of E'
    assert moves(a1, v1) == 4 and moves(a2, v1) == 4 and dist(a1, v1) > dist(a2, v1)
    assert moves(a1, e).min() > 4 and moves(a2, e).min() > 4
    assert dist(a2, v1) == 4.0  # the text leaves v1 on a2's rim
    # at least the 81 cells within 4 moves of a2 are certain: the totals differ < 2.8-fold
    assert 225 - len(e) >= 81
