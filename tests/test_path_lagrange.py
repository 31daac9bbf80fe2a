"""Lagrangian bounds of the master program, reduced-cost fixing and column generation,
against brute force (the optima of :mod:`test_paths`) and dense searches."""

from __future__ import annotations

import numpy as np
import pytest

from saropt.errors import InternalError
from saropt.formulations.path_lagrange import (
    cell_terms,
    lagrangian_bound,
    reduced_cost_keep,
    reduced_values,
)
from path_reference import build_path_set
from saropt.formulations.path_master import build_master
from saropt.solvers.paths.colgen import column_generation
from test_paths import INSTANCES, brute, proved, solve, tiny

pytestmark = pytest.mark.solver


def _model(seed: int):
    problem = tiny(seed)
    ps = build_path_set(problem)
    return problem, ps, build_master(range(problem.n_robots), ps.robots, problem.w2)


def _multipliers(model, rng, scale: float):
    m, nv = model.n_cells, model.claim_rows.shape[0]
    return (rng.normal(0.0, scale, m), rng.exponential(scale, m) * (rng.random(m) < 0.5),
            rng.exponential(scale, nv))


def _stay(ps, model) -> np.ndarray:
    return model.flat_choice([int(np.flatnonzero(r.length == 1)[0]) for r in ps.robots])


@pytest.mark.parametrize("seed", INSTANCES[::4])
def test_cell_terms_equal_a_dense_search(seed: int) -> None:
    _, _, model = _model(seed)
    rng = np.random.default_rng(seed)
    lo = model.l_lower
    grid = lo[:, None] * np.linspace(0.0, 1.0, 4001)[None, :]       # L from 0 to l_lower
    for scale in (0.01, 0.1, 1.0):
        lam, sig, _ = _multipliers(model, rng, scale)
        c = model.w2 * model.z - sig
        # u is linear: at 0 or at 1 - e^L
        dense = (np.maximum(c, 0.0)[:, None] * -np.expm1(grid) - lam[:, None] * grid).max(axis=1)
        exact = cell_terms(model, lam, sig)
        assert np.all(exact >= dense - 1e-12)
        assert np.all(exact <= dense + 1e-6 * (1.0 + np.abs(dense)))


@pytest.mark.parametrize("seed", INSTANCES[::2])
def test_lagrangian_bound_is_above_the_optimum_for_any_multipliers(seed: int) -> None:
    _, ps, model = _model(seed)
    best, _ = brute(seed)
    rng = np.random.default_rng(seed)
    zero = lagrangian_bound(model, np.zeros(model.n_cells), np.zeros(model.n_cells),
                            np.zeros(model.claim_rows.shape[0]))
    assert ps.constant + zero.bound >= best - 1e-9
    for scale in (0.001, 0.01, 0.1, 1.0):
        lb = lagrangian_bound(model, *_multipliers(model, rng, scale))
        assert ps.constant + lb.bound >= best - 1e-9


@pytest.mark.parametrize("seed", INSTANCES[::3])
def test_reduced_values_are_the_lagrangian_of_each_choice(seed: int) -> None:
    """For a choice x, sum_c r_c x_c + sum_v pi_v + sum_q h_q is at least its exact value
    (the Lagrangian term of every relaxed row is non-negative at x)."""
    _, ps, model = _model(seed)
    rng = np.random.default_rng(seed)
    lam, sig, pi = _multipliers(model, rng, 0.05)
    r = reduced_values(model, lam, sig, pi)
    h = cell_terms(model, lam, sig).sum()
    for _ in range(30):
        choice = [int(rng.integers(len(c))) for c in ps.robots]
        if not ps.feasible(choice):
            continue
        flat = model.flat_choice(choice)
        assert r[flat].sum() + pi.sum() + h >= model.exact_value(flat) - 1e-9


@pytest.mark.parametrize("seed", INSTANCES[::3])
def test_reduced_cost_fixing_keeps_every_choice_worth_the_target(seed: int) -> None:
    _, ps, model = _model(seed)
    rng = np.random.default_rng(seed)
    lb = lagrangian_bound(model, *_multipliers(model, rng, 0.02))
    values, flats = [], []
    for _ in range(200):
        choice = [int(rng.integers(len(c))) for c in ps.robots]
        if ps.feasible(choice):
            flats.append(model.flat_choice(choice))
            values.append(model.exact_value(flats[-1]))
    target = float(np.quantile(values, 0.8))
    keep = reduced_cost_keep(lb, model.col_robot, target)
    assert not keep.all() or lb.bound - target > 0
    for v, flat in zip(values, flats):
        if v >= target:
            assert keep[flat].all()


def test_negative_multipliers_are_refused() -> None:
    _, _, model = _model(3)
    m, nv = model.n_cells, model.claim_rows.shape[0]
    with pytest.raises(InternalError, match="non-negative"):
        lagrangian_bound(model, np.zeros(m), -np.ones(m), np.zeros(nv))


@pytest.mark.parametrize("seed", INSTANCES[::4])
def test_column_generation_converges_to_a_valid_bound(seed: int) -> None:
    """Converged, the bound is above the optimum, below the bound at zero multipliers,
    and the same from a small and from a full start."""
    _, ps, model = _model(seed)
    best, _ = brute(seed)
    stay = _stay(ps, model)
    small = column_generation(model, stay, -np.inf, max_rounds=200, per_round=5, initial=2)
    full = column_generation(model, stay, -np.inf, max_rounds=200, initial=model.n_columns)
    assert small.converged and full.converged
    zero = lagrangian_bound(model, np.zeros(model.n_cells), np.zeros(model.n_cells),
                            np.zeros(model.claim_rows.shape[0])).bound
    for out in (small, full):
        assert ps.constant + out.best.bound >= best - 1e-9
        assert out.best.bound <= zero + 1e-9
        assert out.trace and min(out.trace) == out.best.bound
    assert small.best.bound == pytest.approx(full.best.bound, abs=1e-5)


@pytest.mark.parametrize("seed", [s for s in INSTANCES if tiny(s).n_robots == 3])
def test_backend_with_the_dual_stage_forced_equals_brute_force(seed: int) -> None:
    """With ``dual_above=0`` every three-robot group goes through column generation,
    the restricted master and reduced-cost fixing before the master: the optimum and
    the proof stay."""
    problem = tiny(seed)
    best, _ = brute(seed)
    out = solve(problem, {"advanced": {"dual_above": 0}})
    groups = [g for g in out.info["groups"] if len(g["robots"]) == 3]
    assert groups and all("dual_rounds" in g for g in groups)
    assert out.info["work"]["dual_rounds"] >= 1
    assert proved(out)
    assert out.objective == pytest.approx(best, abs=1e-7)
    assert out.bound >= best - 1e-9
    for g in groups:
        assert sum(g["columns_after_dual"]) <= sum(g["enumerated"])


@pytest.mark.parametrize("seed", [s for s in INSTANCES if tiny(s).n_robots == 3][:4])
def test_dual_stage_trace_is_anytime_and_can_be_switched_off(seed: int) -> None:
    problem = tiny(seed)
    best, _ = brute(seed)
    out = solve(problem, {"advanced": {"dual_above": 0}})
    bounds = [t["bound"] for t in out.info["trace"]]
    values = [t["value"] for t in out.info["trace"]]
    assert all(b2 <= b1 + 1e-12 for b1, b2 in zip(bounds, bounds[1:]))
    assert all(v2 >= v1 - 1e-12 for v1, v2 in zip(values, values[1:]))
    assert all(b >= best - 1e-9 for b in bounds)
    assert any(t["stage"] == "dual" for t in out.info["trace"])
    off = solve(problem, {"advanced": {"dual_above": 0, "max_dual_rounds": 0}})
    assert off.info["work"]["dual_rounds"] == 0
    assert not any(t["stage"] == "dual" for t in off.info["trace"])
    assert proved(off) and off.objective == pytest.approx(best, abs=1e-7)
