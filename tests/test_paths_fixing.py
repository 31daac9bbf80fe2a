"""The bounds the fixing relies on and the lead ascent, against brute force on tiny instances.

Every simple path of a robot comes from :func:`conftest.simple_paths` (plain recursion,
independent of the enumeration); values from :func:`~saropt.formulations.path_columns.columns_of`.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import simple_paths
from test_paths import INSTANCES, brute, tiny

from saropt.formulations.path_claims import claim_rule
from saropt.formulations.path_columns import columns_of
from saropt.formulations.path_set import joint_value
from saropt.registry import make_solver
from saropt.solvers.base import SolveStatus
from saropt.solvers.paths import group
from saropt.solvers.paths.fixing import ResponseBound, response_bounds
from saropt.solvers.paths.frame import robot_frame

pytestmark = pytest.mark.solver


def _prefixes(paths: list[np.ndarray]) -> list[tuple[int, int]]:
    """(path, moves) for every proper prefix of every path."""
    return [(k, m) for k, p in enumerate(paths) for m in range(len(p) - 1)]


@pytest.mark.parametrize("seed", INSTANCES[::3])
def test_prefix_bound_bounds_every_completion(seed: int) -> None:
    problem = tiny(seed)
    rule = claim_rule(problem)
    for i in range(problem.n_robots):
        fr = robot_frame(problem, i, rule)
        paths = simple_paths(problem, i)
        full = columns_of(fr, paths)
        for k, m in _prefixes(paths):
            pre = columns_of(fr, [paths[k][:m + 1]])
            end = pre.cells[0, m]
            assert pre.value[0] + fr.ext[m][end] >= full.value[k] - 1e-12


@pytest.mark.parametrize("seed", INSTANCES[::3])
def test_response_bound_falls_along_every_path_and_bounds_the_best_response(seed: int) -> None:
    problem = tiny(seed)
    rule = claim_rule(problem)
    frames = [robot_frame(problem, i, rule) for i in range(2)]
    paths = [simple_paths(problem, i) for i in range(2)]
    cols = [columns_of(frames[i], paths[i]) for i in range(2)]
    for i, j in ((0, 1), (1, 0)):
        bound = ResponseBound(frames[i], frames[j])
        full = bound(cols[i].cells)
        np.testing.assert_array_equal(full, response_bounds(cols[i], frames[j]))
        for k, m in _prefixes(paths[i]):
            pre = columns_of(frames[i], [paths[i][k][:m + 1]])
            assert bound(pre.cells)[0] >= full[k] - 1e-12
        for p in range(0, len(cols[i]), max(1, len(cols[i]) // 20)):
            pair = [cols[0], cols[1]]
            best = max(joint_value(problem, pair, [p, q] if i == 0 else [q, p])
                       for q in range(len(cols[j]))) - cols[i].value[p]
            assert full[p] >= best - 1e-12


@pytest.mark.parametrize("seed", INSTANCES[::2])
def test_backend_with_the_lead_ascent_equals_brute_force(seed: int, monkeypatch) -> None:
    # every group's first enumeration is "large": the lead ascent runs first
    monkeypatch.setattr(group, "LEAD_AFTER", 1)
    problem = tiny(seed)
    best, _ = brute(seed)
    res = make_solver("paths").solve(problem, None)
    assert res.status is SolveStatus.OPTIMAL, res.message
    assert res.objective == pytest.approx(best, abs=1e-7)
    assert res.bound >= best - 1e-9
