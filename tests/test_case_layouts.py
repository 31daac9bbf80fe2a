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


def grid_moves(data, start) -> np.ndarray:
    """Moves from ``start`` to every cell round the layout's obstacles (8 neighbours,
    corner cutting allowed as in the model), -1 where unreachable."""
    from collections import deque

    w, h = data["grid"]["width"], data["grid"]["height"]
    blocked = np.zeros((w, h), dtype=bool)
    for x, y in data.get("obstacles", {}).get("cells", []):
        blocked[x, y] = True
    for x0, y0, x1, y1 in data.get("obstacles", {}).get("rectangles", []):
        blocked[x0:x1 + 1, y0:y1 + 1] = True
    out = np.full((w, h), -1)
    out[tuple(start)] = 0
    todo = deque([tuple(start)])
    while todo:
        x, y = todo.popleft()
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                u, v = x + dx, y + dy
                if 0 <= u < w and 0 <= v < h and not blocked[u, v] and out[u, v] < 0:
                    out[u, v] = out[x, y] + 1
                    todo.append((u, v))
    assert (out[~blocked] >= 0).all()  # every free cell reachable
    return out


def test_grid_moves_round_a_wall():
    data = {"grid": {"width": 5, "height": 3}, "obstacles": {"rectangles": [[2, 0, 2, 1]]}}
    d = grid_moves(data, [0, 0])
    assert d[4, 0] == 4 and d[2, 2] == 2 and d[1, 1] == 1


@pytest.mark.parametrize("name, data", scenarios("case1_layouts.yaml"))
def test_case1_layouts_fit_the_text(name, data):
    assert LAYOUT.match(name)
    (a1, r1), (a2, r2) = ((np.array(r["start"]), r["perception_radius"]) for r in data["robots"])
    assert list(a1) == [9, 7] and list(a2) == [9, 5] and (r1, r2) == (6, 4)  # Table 3, 0-based
    assert data["initial_certainty"] == {"default": 0.2} and not data.get("obstacles")
    (v1, h1), (v2, h2) = ((np.array(v["position"]), v["health"]) for v in data["victims"]["placed"])
    assert (h1, h2) == (10, 50)
    # v1: both robots detect it at step 3, inside both fields, half a cell off the rims
    assert moves(a1, v1) == 3 and moves(a2, v1) == 3
    assert dist(a1, v1) <= r1 - 0.5 and dist(a2, v1) <= r2 - 0.5
    # v2: seen by a1 only, 5 moves from a1 (detected at step 5), out of sight from v1
    assert moves(a1, v2) == 5 and dist(a1, v2) <= r1 - 0.5 and dist(a2, v2) > r2
    assert dist(v1, v2) > r1
    assert moves(a1, v1) < moves(a1, v2) and moves(a2, v1) < moves(a2, v2)


@pytest.mark.parametrize("name, data", scenarios("case3_layouts.yaml"))
def test_case3_layouts_fit_the_text(name, data):
    assert LAYOUT.match(name)
    (a1, r1), (a2, r2) = ((np.array(r["start"]), r["perception_radius"]) for r in data["robots"])
    assert list(a1) == [8, 9] and list(a2) == [4, 7] and (r1, r2) == (7, 3)  # Table 3, 0-based
    assert data["initial_certainty"] == {"default": 0.5}
    (v1, h1), (v2, h2) = ((np.array(v["position"]), v["health"]) for v in data["victims"]["placed"])
    assert (h1, h2) == (20, 15)
    # a1's field holds both victims, a2's only v1 (half a cell off the rims)
    assert dist(a1, v1) <= r1 - 0.5 and dist(a1, v2) <= r1 - 0.5
    assert dist(a2, v1) <= r2 - 0.5 and dist(a2, v2) > r2
    # the detection steps: a1 at v1 in 2, a2 at v1 in 5 (round obstacles), a1 at v2 in 10
    d1, d2 = grid_moves(data, a1), grid_moves(data, a2)
    assert d1[tuple(v1)] == 2 and d2[tuple(v1)] == 5 and d1[tuple(v2)] == 10
    assert dist(v1, v2) > r1  # lost from sight once a1 is at v1


@pytest.mark.parametrize("name, data", scenarios("case5_layouts.yaml"))
def test_case5_layouts_fit_the_text(name, data):
    assert LAYOUT.match(name)
    (a1, r1), (a2, r2) = ((np.array(r["start"]), r["perception_radius"]) for r in data["robots"])
    assert list(a1) == [8, 16] and list(a2) == [4, 14] and (r1, r2) == (7, 3)  # Table 3, 0-based
    assert (data["grid"]["width"], data["grid"]["height"]) == (15, 30)
    ic = data["initial_certainty"]
    assert ic["default"] == 0.5 and [r["value"] for r in ic["regions"]] == [0.7, 0.4, 0.2, 0.2, 0.2, 0.2, 0.1]
    areas = [{tuple(c) for c in cells(r["rectangle"])} for r in ic["regions"]]
    assert sum(len(a) for a in areas) == len(set().union(*areas))  # disjoint sub-areas
    placed = data["victims"]["placed"]
    assert [v["health"] for v in placed] == [30, 30, 20, 15, 30, 30]  # Table 6, reconstructed
    v1, v2, v3, v4, v5, v6 = (np.array(v["position"]) for v in placed)
    d1 = grid_moves(data, a1)
    assert all(d1[tuple(v)] >= 0 for v in (v1, v2, v3, v4, v5, v6))  # on free, reachable cells
    assert len({tuple(v["position"]) for v in placed}) == 6
    # v3 in both initial fields, off the rims; v4 in a1's only, behind a wall, <= 11 moves
    assert dist(a1, v3) <= r1 - 0.5 and dist(a2, v3) <= r2 - 0.5
    assert dist(a1, v4) <= r1 - 0.5 and dist(a2, v4) > r2
    assert moves(a1, v4) < d1[tuple(v4)] <= 11
    # v2 in the south-west quadrant; v1 and v6 outside both initial fields
    assert v2[0] < 15 / 2 and v2[1] < 30 / 2
    for v in (v1, v6):
        assert dist(a1, v) > r1 and dist(a2, v) > r2
