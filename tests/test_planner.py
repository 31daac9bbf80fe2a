"""Tests of the local path planner (section 3.1.2, eq. 8-10): Yen reference and exact B&B."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from saropt.errors import InputError
from saropt.planner.bnb import bnb_best_path
from saropt.planner.grade import path_grade
from saropt.planner.local import best_path
from saropt.planner.params import PathResult, PlannerParams
from saropt.planner.yen import yen_best_path
from saropt.world.sensor import perception_mask

TOL = 1e-9


# --------------------------------------------------------------------------- helpers


def random_instance(rng: np.random.Generator, shape=(16, 16), radius=4.0, p_obst=None):
    """Random obstacles, rho in [0, 100] (0 on obstacles), a free start, its perception field."""
    p = rng.uniform(0.0, 0.4) if p_obst is None else p_obst
    free = rng.random(shape) >= p
    start = (int(rng.integers(shape[0])), int(rng.integers(shape[1])))
    free[start] = True
    rho = np.where(free, rng.uniform(0.0, 100.0, shape), 0.0)
    region = perception_mask(shape, start, radius)
    return rho, free, region, start


def assert_valid(path: np.ndarray, free: np.ndarray, region: np.ndarray, start) -> None:
    """p_0 = start, 8-neighbour moves (no stays), simple, free and inside the region."""
    path = np.asarray(path)
    assert path.ndim == 2 and path.shape[1] == 2 and len(path) >= 1
    assert np.issubdtype(path.dtype, np.integer)
    assert tuple(path[0]) == tuple(start)
    if len(path) > 1:
        steps = np.abs(np.diff(path, axis=0)).max(axis=1)
        assert np.all(steps == 1), "a move is not to one of the 8 neighbours"
    cells = [tuple(c) for c in path.tolist()]
    assert len(set(cells)) == len(cells), "path is not simple"
    for c in cells[1:]:
        assert free[c], f"path enters obstacle {c}"
        assert region[c], f"path leaves the region at {c}"


def brute_force_best(rho, free, region, start, params: PlannerParams) -> float:
    """Best grade over ALL simple paths in the region, by plain enumeration."""
    allowed = free & region
    allowed[start] = True
    lam, c1, c2 = params.lam, params.c1, params.c2
    cap = params.max_length or allowed.sum()
    lx, ly = rho.shape
    best = c2 * rho[start] - c1
    seen = {start}

    def rec(cell, depth, g):
        nonlocal best
        if depth >= cap:
            return
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                nxt = (cell[0] + dx, cell[1] + dy)
                inside = 0 <= nxt[0] < lx and 0 <= nxt[1] < ly
                if (dx or dy) and inside and allowed[nxt] and nxt not in seen:
                    g2 = g + c2 * lam**depth * rho[nxt] - c1
                    best = max(best, g2)
                    seen.add(nxt)
                    rec(nxt, depth + 1, g2)
                    seen.discard(nxt)

    rec(start, 1, best)
    return best


# --------------------------------------------------------------------------- grade & params


def test_hand_computed_grade():
    rho = np.zeros((5, 5))
    rho[2, 2], rho[2, 3], rho[3, 4] = 10.0, 20.0, 30.0
    path = np.array([(2, 2), (2, 3), (3, 4)])
    # -c1*l + c2*(10 + 0.6*20 + 0.36*30) = -6 + 5*32.8 = 158
    assert path_grade(path, rho, 0.6, 2.0, 5.0) == pytest.approx(158.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"lam": 1.5},
        {"lam": -0.1},
        {"lam": float("nan")},
        {"c1": 0.0},
        {"c2": -1.0},
        {"c1": "2"},
        {"k_paths": 0},
        {"k_paths": 2.0},
        {"k_paths": True},
        {"method": "astar"},
        {"max_length": 0},
        {"max_length": 3.5},
        {"node_budget": 0},
    ],
)
def test_params_validation(kwargs):
    with pytest.raises(InputError, match="PlannerParams"):
        PlannerParams(**kwargs)


def test_params_defaults_and_frozen():
    p = PlannerParams()
    assert (p.lam, p.c1, p.c2, p.k_paths, p.method, p.max_length) == (0.6, 2.0, 5.0, 3, "bnb", None)
    with pytest.raises(AttributeError):
        p.lam = 0.5  # type: ignore[misc]


def test_bad_inputs():
    rho = np.zeros((5, 5))
    free = np.ones((5, 5), bool)
    with pytest.raises(InputError, match="outside"):
        bnb_best_path(rho, free, free, (5, 0), PlannerParams())
    with pytest.raises(InputError, match="shape"):
        yen_best_path(rho, free[:4], free, (0, 0), PlannerParams())


def test_result_unpacks_and_pickles():
    rng = np.random.default_rng(0)
    rho, free, region, start = random_instance(rng)
    res = best_path(rho, free, region, start)
    assert isinstance(res, PathResult)
    path, g = res
    assert path is res.path and g == res.grade
    back = pickle.loads(pickle.dumps(res))
    assert np.array_equal(back.path, res.path) and back.grade == res.grade
    assert back.proven_optimal is True


# --------------------------------------------------------------------------- exactness


@pytest.mark.parametrize("seed", range(5))
def test_bnb_at_least_yen_random(seed):
    """B&B's optimum >= the Yen reference (>= 200 instances over the 5 seeds)."""
    rng = np.random.default_rng(1000 + seed)
    for i in range(42):
        radius = float(rng.integers(2, 7))
        k = (1, 3)[i % 2]
        params = PlannerParams(k_paths=k)
        rho, free, region, start = random_instance(rng, radius=radius)
        ya = yen_best_path(rho, free, region, start, params)
        bb = bnb_best_path(rho, free, region, start, params)
        assert_valid(ya.path, free, region, start)
        assert_valid(bb.path, free, region, start)
        assert bb.proven_optimal
        assert bb.grade >= ya.grade - TOL
        # the reported grades are the grades of the reported paths
        assert ya.grade == pytest.approx(path_grade(ya.path, rho, 0.6, 2.0, 5.0), abs=TOL)
        assert bb.grade == pytest.approx(path_grade(bb.path, rho, 0.6, 2.0, 5.0), abs=TOL)


@pytest.mark.parametrize("seed", range(4))
def test_bnb_equals_brute_force_tiny(seed):
    rng = np.random.default_rng(2000 + seed)
    for i in range(20):
        radius = (1.0, 1.5, 2.0)[i % 3]
        lam = float(rng.choice([0.3, 0.6, 0.9, 1.0]))
        max_length = [None, None, 2, 4][i % 4]
        params = PlannerParams(lam=lam, max_length=max_length)
        rho, free, region, start = random_instance(rng, shape=(7, 7), radius=radius)
        if i % 5 == 0:
            rho = rng.uniform(0.0, 1.0) * rho  # smaller priorities: short paths win
        bb = bnb_best_path(rho, free, region, start, params)
        assert_valid(bb.path, free, region, start)
        assert bb.proven_optimal
        if max_length is not None:
            assert len(bb.path) <= max_length
        assert bb.grade == pytest.approx(
            brute_force_best(rho, free, region, start, params), abs=TOL
        )


def test_yen_with_all_paths_equals_brute_force():
    """With k large enough to list every simple path, Yen's best is the true optimum."""
    rng = np.random.default_rng(7)
    for radius in (1.0, 1.0, 1.5, 1.5):
        params = PlannerParams(k_paths=100_000, method="yen")
        rho, free, region, start = random_instance(rng, shape=(6, 6), radius=radius)
        ya = best_path(rho, free, region, start, params)
        assert ya.grade == pytest.approx(
            brute_force_best(rho, free, region, start, params), abs=TOL
        )


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    radius=st.sampled_from([1.0, 1.5, 2.0]),
    lam=st.floats(0.0, 1.0),
    c1=st.floats(0.1, 50.0),
    c2=st.floats(0.1, 10.0),
)
def test_bnb_equals_brute_force_property(seed, radius, lam, c1, c2):
    rng = np.random.default_rng(seed)
    params = PlannerParams(lam=lam, c1=c1, c2=c2)
    rho, free, region, start = random_instance(rng, shape=(6, 6), radius=radius)
    bb = bnb_best_path(rho, free, region, start, params)
    assert_valid(bb.path, free, region, start)
    assert bb.proven_optimal
    assert bb.grade == pytest.approx(brute_force_best(rho, free, region, start, params), abs=1e-7)


# --------------------------------------------------------------------------- behaviour


def realistic_map(rng: np.random.Generator, shape=(30, 30)) -> np.ndarray:
    """Explored half (x < 15) and scattered explored cells: rho 0-5; unexplored: rho 20-60."""
    rho = rng.uniform(20.0, 60.0, shape)
    explored = (np.arange(shape[0])[:, None] < 15) | (rng.random(shape) < 0.2)
    rho[explored] = rng.uniform(0.0, 5.0, int(explored.sum()))
    return rho


@pytest.mark.parametrize("method", ["bnb", "yen"])
def test_paper_constants_choose_multi_step_paths(method):
    """On the [0, 100] scale the coverage/time trade-off is alive: paths of >= 3 cells win."""
    rng = np.random.default_rng(11)
    params = PlannerParams(method=method)
    lengths = []
    for _ in range(5):
        rho = realistic_map(rng)
        free = rng.random(rho.shape) >= 0.15
        start = (15, 15)
        free[start] = True
        rho[~free] = 0.0
        region = perception_mask(rho.shape, start, 5)
        path, _ = best_path(rho, free, region, start, params)
        assert_valid(path, free, region, start)
        lengths.append(len(path))
        # it heads for the unexplored side
        assert path[-1][0] > start[0] - 1
    assert min(lengths) >= 3, lengths


def test_unit_scale_kills_trade_off():
    """Sanity of the scale argument: with rho in [0, 1] no path longer than 2 cells pays."""
    rng = np.random.default_rng(12)
    for _ in range(20):
        rho, free, region, start = random_instance(rng, radius=5)
        path, _ = bnb_best_path(rho / 100.0, free, region, start, PlannerParams())
        assert len(path) <= 2


@pytest.mark.parametrize("method", ["bnb", "yen"])
def test_obstacles_never_entered_even_if_attractive(method):
    rng = np.random.default_rng(13)
    for _ in range(10):
        rho, free, region, start = random_instance(rng, radius=4, p_obst=0.35)
        rho = np.where(free, rng.uniform(0.0, 10.0, rho.shape), 100.0)  # obstacles look best
        path, _ = best_path(rho, free, region, start, PlannerParams(method=method))
        assert_valid(path, free, region, start)


@pytest.mark.parametrize("method", ["bnb", "yen"])
def test_surrounded_start_stays(method):
    rho = np.full((7, 7), 80.0)
    free = np.zeros((7, 7), bool)
    free[3, 3] = True
    free[0, :] = True  # free cells exist, but not reachable
    region = perception_mask(rho.shape, (3, 3), 4)
    res = best_path(rho, free, region, (3, 3), PlannerParams(method=method))
    assert res.path.tolist() == [[3, 3]]
    assert res.grade == pytest.approx(5.0 * 80.0 - 2.0)


def test_corner_start_and_max_length():
    rng = np.random.default_rng(14)
    rho = rng.uniform(0, 100, (10, 10))
    free = np.ones((10, 10), bool)
    region = perception_mask(rho.shape, (0, 0), 6)
    for cap in (1, 2, 3, 5):
        for method in ("bnb", "yen"):
            path, _ = best_path(
                rho, free, region, (0, 0), PlannerParams(max_length=cap, method=method)
            )
            assert_valid(path, free, region, (0, 0))
            assert len(path) <= cap
    bb1 = bnb_best_path(rho, free, region, (0, 0), PlannerParams(max_length=1))
    assert bb1.path.tolist() == [[0, 0]]


def test_deterministic():
    rng = np.random.default_rng(15)
    rho, free, region, start = random_instance(rng, radius=6)
    flat = np.full_like(rho, 50.0)  # many ties
    for r in (rho, flat):
        for method in ("bnb", "yen"):
            a = best_path(r, free, region, start, PlannerParams(method=method))
            b = best_path(r.copy(), free.copy(), region.copy(), start, PlannerParams(method=method))
            assert np.array_equal(a.path, b.path) and a.grade == b.grade


def test_node_budget_safeguard():
    """lam = 1 asks for a best long simple path (bound loose): the budget stops the search."""
    rho = np.random.default_rng(17).uniform(0.0, 100.0, (15, 15))
    free = np.ones((15, 15), bool)
    start = (7, 7)
    region = perception_mask(rho.shape, start, 5)
    res = bnb_best_path(rho, free, region, start, PlannerParams(lam=1.0, node_budget=2000))
    assert res.proven_optimal is False
    assert res.nodes == 2000
    assert_valid(res.path, free, region, start)
    assert res.grade >= 5.0 * 50.0 - 2.0
    # the Yen reference is a set of candidates, not a proof
    assert yen_best_path(rho, free, region, start, PlannerParams(k_paths=1)).proven_optimal is None


def test_dispatch():
    rng = np.random.default_rng(16)
    rho, free, region, start = random_instance(rng, radius=3)
    y = best_path(rho, free, region, start, PlannerParams(method="yen"))
    y2 = yen_best_path(rho, free, region, start, PlannerParams(method="yen"))
    assert np.array_equal(y.path, y2.path) and y.grade == y2.grade
    b = best_path(rho, free, region, start)
    b2 = bnb_best_path(rho, free, region, start, PlannerParams())
    assert np.array_equal(b.path, b2.path) and b.grade == b2.grade
