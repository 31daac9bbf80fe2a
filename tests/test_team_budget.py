"""The simplex work of the branch-and-price groups' LPs: its unit, that it is counted
deterministically, and that its budget stops the branch and bound with an exact bound."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import simple_paths
from saropt import SolveStatus, solve
from saropt.formulations.evaluator import evaluate
from saropt.formulations.path_columns import columns_of
from saropt.formulations.path_set import constant_term
from saropt.solvers.paths.branching import branch_and_bound
from saropt.solvers.paths.work import LP_UNIT_NONZEROS, lp_iterations_within, lp_work
from test_teams import _team, brute, team_instance

pytestmark = pytest.mark.solver

#: a five-robot instance whose group runs ~100 branch-and-bound nodes at gap_tol 1e-9
SEED = 2
OPTS = {"gap_tol": 1e-9, "advanced": {"team_lns": 0, "best_responses": False}}


def test_lp_work_unit() -> None:
    assert LP_UNIT_NONZEROS == 1000
    assert lp_work(0, 5000) == 0
    assert lp_work(3, 1000) == 3
    assert lp_work(3, 1500) == 5           # ceil(4.5)
    assert lp_work(7, 1) == 1              # ceil(0.007)
    assert lp_work(2, 0) == 1              # an empty matrix still costs its iterations
    assert lp_iterations_within(10, 2000) == 5
    assert lp_iterations_within(10, 3000) == 3
    assert lp_iterations_within(2, 3000) == 0  # not one iteration fits
    for work, nnz in [(10, 2000), (10, 3000), (123, 4567)]:
        assert lp_work(lp_iterations_within(work, nnz), nnz) <= work


def test_lp_work_is_counted_and_deterministic() -> None:
    problem = team_instance(SEED)
    assert problem.n_robots == 5
    a, b = solve(problem, "paths", **OPTS), solve(problem, "paths", **OPTS)
    assert a.info["work"] == b.info["work"]
    assert a.work == b.work == sum(a.info["work"].values())
    assert a.info["work"]["lp_work"] > 0
    (group,) = a.info["groups"]
    assert group["bb_nodes"] > 1 and 0 < group["bb_lp_work"] <= a.info["work"]["lp_work"]
    assert all((p == q).all() for p, q in zip(a.paths, b.paths))
    assert a.status is SolveStatus.OPTIMAL


@pytest.mark.parametrize("budget", [1, 30])
def test_lp_work_budget_stops_with_an_exact_bound(budget: int) -> None:
    problem = team_instance(SEED)
    full = solve(problem, "paths", **OPTS)
    opts = {**OPTS, "advanced": {**OPTS["advanced"], "team_lp_work": budget}}
    res = solve(problem, "paths", **opts)
    (group,) = res.info["groups"]
    assert group["stopped"] == "team_lp_work"
    assert group["bb_nodes"] < full.info["groups"][0]["bb_nodes"]
    assert res.status is SolveStatus.BUDGET
    ev = evaluate(problem, res.paths)
    assert ev.feasible and abs(ev.objective - res.objective) <= 1e-9
    assert res.bound >= res.objective
    assert res.bound >= brute(SEED) - 1e-9 * (1.0 + abs(brute(SEED)))
    assert res.bound >= full.objective - 1e-9 * (1.0 + abs(full.objective))
    again = solve(problem, "paths", **opts)
    assert again.info["work"] == res.info["work"] and again.bound == res.bound


@pytest.mark.parametrize("seed", [0, 2, 3, 6, 9])
@pytest.mark.parametrize("max_work", [1, 10, 50])
def test_branch_and_bound_work_budget_keeps_the_bound(seed: int, max_work: int) -> None:
    """Over every simple path, a tree stopped by its LP work budget returns a bound never
    below the brute-force optimum and never uses more than the budget."""
    problem = team_instance(seed)
    best = brute(seed) - constant_term(problem)
    team, frames = _team(problem)
    cols = [columns_of(fr, simple_paths(problem, i)) for i, fr in enumerate(frames)]

    def value_of(choice):
        ev = evaluate(problem, [c.path(k) for c, k in zip(cols, choice)])
        return ev.objective - constant_term(problem) if ev.feasible else None

    free = branch_and_bound(team, cols, value_of, -np.inf, 0.0, 500, 0, 1)
    res = branch_and_bound(team, cols, value_of, -np.inf, 0.0, 500, 0, 1, max_work=max_work)
    assert res.bound >= best - 1e-9 * (1.0 + abs(best))
    if free.lp_work > max_work:
        assert not res.finished and res.nodes <= free.nodes
    else:
        assert res.finished == free.finished and res.nodes == free.nodes
    assert res.lp_work <= max_work
