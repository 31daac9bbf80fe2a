"""Groups of three to five robots: pricing on the dual-adjusted map against full enumeration,
the Lagrangian bound and the branch-and-price optimum against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import simple_paths
from saropt.formulations.evaluator import evaluate, grade_scale
from saropt.formulations.path_claims import claim_rule
from saropt.formulations.path_columns import columns_of
from saropt.formulations.path_lagrange import cell_terms
from saropt.formulations.path_set import constant_term
from saropt.formulations.problem import SupervisorProblem
from saropt.solvers.paths.team_colgen import ColumnPool, column_generation, price_all
from saropt.solvers.paths.team_search import TeamBudget, _State, solve_team
from saropt.solvers.paths.neighbourhood import (_overlaps, _potential, feasible, move_sets,
                                               neighbourhood_search)
from saropt.solvers.paths.enumerate import enumerate_paths
from saropt.solvers.paths.frame import robot_frame
from saropt.solvers.paths.pricing import best_paths, dual_map, reduced_value_of
from saropt.solvers.paths.team import make_team
from test_paths import RADII, _pieces

pytestmark = pytest.mark.solver


def team_instance(seed: int) -> SupervisorProblem:
    """A seeded tiny problem with 3-5 robots close together: 5 x 5 or 6 x 6, horizon 1-2,
    hard or chance exclusivity (or none) on victims every robot wants."""
    rng = np.random.default_rng(7000 + seed)
    n = 3 + seed % 3
    size = 5 + (seed // 3) % 2
    h = 2 if n == 3 else 1
    excl = ("hard", "chance", "none")[(seed // 2) % 3]
    obstacles = rng.random((size, size)) < 0.1
    free = np.argwhere(~obstacles)
    centre = free[rng.integers(len(free))]
    near = free[np.abs(free - centre).max(axis=1) <= 2]
    if len(near) < n:
        near = free
    starts = near[rng.choice(len(near), n, replace=False)]
    nv = 0 if excl == "none" else int(rng.integers(1, 4))
    close = free[np.abs(free[:, None, :] - starts[None]).max(axis=2).min(axis=1) == 1]
    victims = close[rng.choice(len(close), min(nv, len(close)), replace=False)] if nv else \
        np.zeros((0, 2), int)
    nv = len(victims)
    prio = rng.uniform(0, 100, (n, size, size))
    if nv:
        prio[:, victims[:, 0], victims[:, 1]] = 100.0
    return SupervisorProblem(
        starts=starts, radius=np.array([RADII[(seed + k) % 4] for k in range(n)]),
        eta=rng.uniform(0.1, 0.6, n), priority=prio, z=rng.uniform(0.05, 1.0, (size, size)),
        obstacles=obstacles, victim_pos=victims, victim_age=rng.integers(0, 3, nv),
        victim_health=rng.uniform(10, 100, nv), horizon=h,
        chance_epsilon=float(rng.uniform(0.05, 0.3)) if excl == "chance" else None,
        normalise=seed % 5 != 4)


SEEDS = list(range(24))


def brute_optimum(problem: SupervisorProblem) -> float:
    """The best J over every feasible combination of simple paths (any number of robots),
    from the evaluator's pieces; the best combination is re-scored by the evaluator."""
    per = [simple_paths(problem, i) for i in range(problem.n_robots)]
    pieces = [_pieces(problem, i, per[i]) for i in range(problem.n_robots)]
    z = problem.z.ravel()
    gw = problem.w1 / grade_scale(problem)
    grade, fac, claims = pieces[0]
    idx = np.arange(len(per[0]))[:, None]
    ok = np.ones(len(grade), dtype=bool)
    for g2, f2, c2 in pieces[1:]:
        n1, n2 = len(grade), len(g2)
        grade = (grade[:, None] + g2[None, :]).ravel()
        fac = (fac[:, None, :] * f2[None, :, :]).reshape(n1 * n2, -1)
        ok = (ok[:, None] & ~(claims[:, None, :] & c2[None, :, :]).any(axis=2)).ravel()
        claims = (claims[:, None, :] | c2[None, :, :]).reshape(n1 * n2, -1)
        idx = np.concatenate([np.repeat(idx, n2, axis=0), np.tile(np.arange(n2), n1)[:, None]],
                             axis=1)
    j = constant_term(problem) + gw * grade + problem.w2 * (z.sum() - fac @ z)
    j = np.where(ok, j, -np.inf)
    best = int(np.argmax(j))
    paths = [per[i][k] for i, k in enumerate(idx[best])]
    ev = evaluate(problem, paths)
    assert ev.feasible and abs(ev.objective - j[best]) <= 1e-9
    return float(j[best])


_BRUTE: dict[int, float] = {}


def brute(seed: int) -> float:
    if seed not in _BRUTE:
        _BRUTE[seed] = brute_optimum(team_instance(seed))
    return _BRUTE[seed]


def _team(problem: SupervisorProblem):
    rule = claim_rule(problem)
    frames = [robot_frame(problem, i, rule) for i in range(problem.n_robots)]
    return make_team(range(problem.n_robots), frames, problem.z.ravel(), problem.w2), frames


def _multipliers(team, rng, scale: float):
    m = team.n_cells
    lam = -rng.exponential(scale, m) * (rng.random(m) < 0.8) + rng.normal(0, scale / 10, m)
    sig = rng.exponential(scale, m) * (rng.random(m) < 0.5)
    return lam, sig, rng.exponential(scale, team.rule.n)


def test_instances_cover_the_requested_kinds() -> None:
    kinds = {(team_instance(s).n_robots, team_instance(s).chance_epsilon is not None,
              team_instance(s).n_victims > 0) for s in SEEDS}
    assert {n for n, _, _ in kinds} == {3, 4, 5}
    assert any(c for _, c, v in kinds if v) and any(not c for _, c, v in kinds if v)


@pytest.mark.parametrize("seed", SEEDS[::2])
def test_reduced_value_is_the_master_columns_reduced_cost(seed: int) -> None:
    """``reduced_value_of`` equals cost + lam.logF + sig.g - pi.claims from the master's
    coefficients of the same paths (the definition)."""
    problem = team_instance(seed)
    team, frames = _team(problem)
    rng = np.random.default_rng(seed)
    lam, sig, pi = _multipliers(team, rng, 0.05)
    for k, fr in enumerate(frames):
        paths = simple_paths(problem, k)
        cols = columns_of(fr, paths)
        cost, log_coef, det_coef, claims = team.coefficients(k, cols)
        direct = cost + log_coef.T @ lam + det_coef.T @ sig - claims.T @ pi[team.victims]
        dm = dual_map(fr, team.cells, lam, sig, pi)
        assert np.allclose(reduced_value_of(dm, cols.cells), direct, atol=1e-12)


@pytest.mark.parametrize("seed", SEEDS)
def test_pricing_equals_full_enumeration(seed: int) -> None:
    """The labelling search returns the best reduced value of all paths and, above a
    threshold, every cell set (with claims) that reaches it, at its best order."""
    problem = team_instance(seed)
    team, frames = _team(problem)
    rng = np.random.default_rng(100 + seed)
    for scale in (0.0, 0.02, 0.2):
        lam, sig, pi = _multipliers(team, rng, scale)
        for k, fr in enumerate(frames):
            dm = dual_map(fr, team.cells, lam, sig, pi)
            cols = columns_of(fr, simple_paths(problem, k))
            ref = reduced_value_of(dm, cols.cells)
            best = {}
            for c in range(len(cols)):
                key = (frozenset(map(tuple, cols.path(c)[1:].tolist())), cols.claims[c].tobytes())
                best[key] = max(best.get(key, -np.inf), ref[c])
            want = np.sort(np.array(list(best.values())))[::-1]
            thr = want[min(4, len(want) - 1)] - 1e-9  # (clear of rounding at the threshold)
            got = best_paths(dm, threshold=thr)
            assert got.complete
            assert np.allclose(got.value, want[want >= thr], atol=1e-12)
            assert np.allclose(reduced_value_of(dm, got.cells), got.value, atol=1e-12)
            top = best_paths(dm, keep_top=3)
            assert np.allclose(top.value[:3], want[:3], atol=1e-12)
            assert top.upper_bound >= ref.max() - 1e-12


@pytest.mark.parametrize("seed", SEEDS)
def test_lagrangian_bound_is_never_below_brute_force(seed: int) -> None:
    """For any multipliers, and at every round of column generation, the bound computed
    from the priced maxima is at least the brute-force optimum."""
    problem = team_instance(seed)
    best = brute(seed) - constant_term(problem)
    team, frames = _team(problem)
    rng = np.random.default_rng(200 + seed)
    for scale in (0.001, 0.05, 0.5):
        lam, sig, pi = _multipliers(team, rng, scale)
        _, priced, _ = price_all(team, lam, sig, pi, np.full(team.size, -np.inf), 1, None)
        lr = pi[team.victims].sum() + sum(p.upper_bound for p in priced) \
            + cell_terms(team, lam, sig).sum()
        assert lr >= best - 1e-9
    pool = ColumnPool(team)
    stay = [problem.starts[i][None, :] for i in range(problem.n_robots)]
    for k, fr in enumerate(frames):
        pool.add(k, columns_of(fr, [stay[k]]))
    out = column_generation(team, pool, np.zeros(team.n_cells), -np.inf, 40, 5, None)
    assert all(b >= best - 1e-9 for b in out.trace)


@pytest.mark.parametrize("seed", SEEDS)
def test_branch_and_price_optimum_equals_brute_force(seed: int) -> None:
    problem = team_instance(seed)
    best = brute(seed) - constant_term(problem)
    team, _ = _team(problem)
    stay = [problem.starts[i][None, :] for i in range(problem.n_robots)]
    res = solve_team(problem, team, stay, 0.0, TeamBudget(lns_moves=2 if seed % 2 else 0))
    assert res.finished
    assert res.bound >= best - 1e-9
    assert abs(res.value - best) <= 1e-9 * (1.0 + abs(best))
    assert abs(evaluate(problem, res.paths).objective - constant_term(problem) - res.value) <= 1e-9


def test_move_sets_most_overlapping_first() -> None:
    over = np.array([[0.0, 3.0, 1.0, 0.0],
                     [3.0, 0.0, 0.0, 2.0],
                     [1.0, 0.0, 0.0, 0.5],
                     [0.0, 2.0, 0.5, 0.0]])
    assert move_sets(over, 2) == [(0, 1), (1, 3), (0, 2), (2, 3)]
    # (0,1)+2 (links 1) and +3 (links 2): 3 wins, 3+0+2 = 5; (1,3)+0: the same trio;
    # (0,2)+1 (3): (0,1,2) worth 3+1+0 = 4; (2,3)+1 (2): (1,2,3) worth 0+2+0.5 = 2.5
    assert move_sets(over, 3) == [(0, 1, 3), (0, 1, 2), (1, 2, 3)]


@pytest.mark.parametrize("seed", [s for s in SEEDS if s % 3 == 0])
def test_neighbourhood_search_of_the_whole_group_is_exact(seed: int) -> None:
    """Three robots re-optimised together by one move reach the brute-force optimum when
    they can interact (else no move applies); never worse than the start; deterministic."""
    problem = team_instance(seed)
    best = brute(seed) - constant_term(problem)
    team, frames = _team(problem)
    tops = [enumerate_paths(problem, i, keep_top=1, frame=frames[i]).path(0)
            for i in range(problem.n_robots)]
    start = tops if feasible(team, tops) else [problem.starts[i][None, :]
                                               for i in range(problem.n_robots)]
    runs = []
    for _ in range(2):
        st = _State(problem, team, start, None, None)
        first = st.value
        neighbourhood_search(st, moves=5, size=3)
        runs.append(st)
        assert st.value >= first
        assert st.value <= best + 1e-9 * (1.0 + abs(best))
        assert abs(evaluate(problem, st.paths).objective - constant_term(problem)
                   - st.value) <= 1e-9
    a, b = runs
    assert all((p == q).all() for p, q in zip(a.paths, b.paths))
    final = _State(problem, team, a.paths, None, None)
    if move_sets(_overlaps(final), 3, _potential(team)):
        # the trio was re-optimised at the final paths without gain: they are optimal
        scale = 1.0 + abs(best) + abs(constant_term(problem))
        assert a.value >= best - 2e-6 * scale


def _team_scenario() -> dict:
    from conftest import small_scenario

    data = small_scenario(controller="cooperative", solver="paths", steps=8)
    data["robots"] = [{"start": [2 + (k % 2), 2 + k // 2], "perception_radius": 2.5, "eta": 0.2}
                      for k in range(4)]
    data["supervisor"] = {"tau_int": 3, "horizon": 2}
    return data


@pytest.mark.slow
def test_warm_started_closed_loop_decides_as_cold_calls() -> None:
    """At gap_tol 1e-6 a solver instance that starts each call from the previous call's paths
    and multipliers moves the robots exactly as one that starts every call cold, and a
    re-run of the warm-started closed loop gives byte-identical trajectories."""
    import saropt
    from saropt.solvers.paths import PathsSolver

    runs = []
    for memory in (True, False, True):
        solver = PathsSolver(gap_tol=1e-6, advanced={"teams_from": 4, "team_memory": memory})
        runs.append(saropt.run(_team_scenario(), solver=solver))
        if memory:
            assert solver._team_memory.step is not None  # the memory was kept
            assert solver._team_memory.duals
    warm, cold, again = runs
    assert int(warm.conflict.sum()) >= 3
    np.testing.assert_array_equal(warm.positions, cold.positions)
    assert warm.positions.tobytes() == again.positions.tobytes()  # a re-run is byte-identical
    calls = [c for c in warm.metrics["solver_stats"] if c["solver"] == "paths"]
    assert calls and all(c["status"] == "optimal" for c in calls)
