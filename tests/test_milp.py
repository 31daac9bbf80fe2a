"""The time-expanded model and the tangent-cut MILP against the exact evaluator.

Tiny instances (2 robots, 5 x 5 grid, horizon 3) are solved by brute force: every
pair of feasible simple paths is scored (the pair's certainty factorises over the
robots, so all pairs are scored at once from per-path scans computed by the
evaluator, and the best candidates are re-scored by :func:`evaluate` itself).
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest
from conftest import simple_paths
from saropt.formulations.evaluator import (
    check_feasible,
    evaluate,
    meeting_probabilities,
    predicted_uncertainty,
)
from saropt.formulations.milp import MilpFormulation
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.time_expanded import TimeExpandedModel
from saropt.formulations.victim_spread import NEIGHBOURS
from saropt.solvers.base import SolverError, SolverOptionError, SolveStatus
from saropt.solvers.highs_engine import HighsEngine
from saropt.solvers.hybrid import SearchThenMilpSolver
from saropt.solvers.milp_highs import HighsMilpSolver
from saropt.solvers.milp_scip import ScipMilpSolver

pytestmark = pytest.mark.solver

BACKENDS = {"milp": HighsMilpSolver, "scip": ScipMilpSolver}
# solved to the end: no node limit to speak of, refinement until the model is exact
EXACT = {"gap_tol": 1e-7, "refine_rounds": 30, "refine_tol": 1e-7, "node_limit": 10**6}


# ---------------------------------------------------------------- instances
def tiny_problem(seed: int, victim: bool = False, epsilon: float | None = None,
                 horizon: int = 3) -> SupervisorProblem:
    """2 robots on a 5 x 5 grid with random priorities, uncertainty and obstacles."""
    rng = np.random.default_rng(seed)
    lx = ly = 5
    starts = np.array([[1, 1], [3, 3]])
    obstacles = rng.random((lx, ly)) < 0.15
    obstacles[starts[:, 0], starts[:, 1]] = False
    priority = rng.uniform(0, 100, size=(2, lx, ly))
    priority[:, obstacles] = 0.0
    z = rng.uniform(0.2, 1.0, size=(lx, ly))
    kw = {}
    if victim:
        cell = np.array([[2, 2]])
        obstacles[2, 2] = False
        priority[:, 2, 2] = 100.0  # both robots want it
        kw = {"victim_pos": cell, "victim_age": np.array([1]), "victim_health": np.array([40.0])}
    return SupervisorProblem(starts=starts, radius=np.array([2.0, 1.5]), eta=np.array([0.1, 0.3]),
                             priority=priority, z=z, obstacles=obstacles, horizon=horizon,
                             chance_epsilon=epsilon, **kw)


def brute_force(problem: SupervisorProblem) -> tuple[float, tuple[np.ndarray, ...]]:
    """The best J over all feasible path pairs, scored by the evaluator."""
    per = [simple_paths(problem, i) for i in range(2)]
    stay = [problem.starts[i][None, :] for i in range(2)]
    grades, factors, meets = [], [], []
    for i in range(2):
        g, f, m = [], [], []
        for path in per[i]:
            pair = [stay[0], stay[1]]
            pair[i] = path
            ev = evaluate(problem, pair, check=False)
            g.append(ev.grades[i])
            f.append(predicted_uncertainty(problem, pair).ravel() / problem.z.ravel())
            if problem.n_victims:
                m.append(meeting_probabilities(problem, pair)[i])
        grades.append(np.array(g))
        factors.append(np.array(f))
        meets.append(np.array(m))
    z = problem.z.ravel()
    zpred = (factors[0] * z) @ factors[1].T
    grade = grades[0][:, None] + grades[1][None, :]
    scale = problem.c2 * problem.rho_max
    j = problem.w1 * grade / scale + problem.w2 * (z.sum() - zpred)
    feasible = np.ones_like(j, dtype=bool)
    if problem.n_victims and problem.chance_epsilon is None:
        cell = problem.victim_pos[0]
        on = [np.array([(p[1:] == cell).all(axis=1).any() for p in per[i]]) for i in range(2)]
        feasible &= ~(on[0][:, None] & on[1][None, :])
    elif problem.n_victims:
        over = [meets[i][:, 0] > problem.chance_epsilon + 1e-9 for i in range(2)]
        feasible &= ~(over[0][:, None] & over[1][None, :])
    j = np.where(feasible, j, -np.inf)
    best = np.argsort(j, axis=None)[::-1][:5]
    scored = []
    for k in best:
        a, b = np.unravel_index(k, j.shape)
        pair = (per[0][a], per[1][b])
        ev = evaluate(problem, pair)
        assert ev.feasible
        assert ev.objective == pytest.approx(j[a, b], abs=1e-9)
        scored.append((ev.objective, pair))
    return max(scored, key=lambda s: s[0])


def random_simple_path(problem: SupervisorProblem, robot: int, rng: np.random.Generator) -> np.ndarray:
    paths = simple_paths(problem, robot)
    return paths[rng.integers(len(paths))]


# ---------------------------------------------------------------- model
@pytest.mark.parametrize("seed", range(4))
def test_encode_decode_roundtrip_and_model_objective(seed: int) -> None:
    problem = tiny_problem(seed, victim=seed % 2 == 1)
    model = TimeExpandedModel(problem)
    form = MilpFormulation(model)
    rng = np.random.default_rng(seed)
    for _ in range(60):
        paths = [random_simple_path(problem, i, rng) for i in range(2)]
        y = model.encode(paths)
        back = model.decode(y)
        assert all(np.array_equal(a, b) for a, b in zip(back, paths))
        ev = evaluate(problem, paths)
        assert model.is_feasible(y) == ev.feasible
        assert model.objective(y) == pytest.approx(ev.objective, abs=1e-9 + model.truncation_error)
        np.testing.assert_allclose(model.predicted_uncertainty(y),
                                   predicted_uncertainty(problem, paths), atol=1e-12)
        # tangents under-estimate exp: the MILP's value is above J, by at most max_error
        diff = form.model_objective(y) - ev.objective
        assert -1e-9 <= diff <= form.max_error + 1e-9
        # the full column vector satisfies every row of the MILP when the paths are feasible
        if ev.feasible:
            col = form.columns(y)
            act = form.A @ col
            assert np.all(act >= form.row_lower - 1e-9) and np.all(act <= form.row_upper + 1e-9)


def test_grade_is_linear_in_x() -> None:
    problem = tiny_problem(7)
    model = TimeExpandedModel(problem)
    rng = np.random.default_rng(0)
    for _ in range(20):
        paths = [random_simple_path(problem, i, rng) for i in range(2)]
        y = model.encode(paths)
        ev = evaluate(problem, paths, check=False)
        assert model.grade_const + model.grade_coef @ y == pytest.approx(sum(ev.grades), abs=1e-9)


def test_default_size_is_documented_order() -> None:
    """The module docstring's sizes for the default problem stay honest."""
    rng = np.random.default_rng(0)
    obstacles = rng.random((40, 25)) < 0.1
    starts = np.array([[9, 7], [12, 9]])
    for s in starts:
        obstacles[s[0] - 1:s[0] + 2, s[1] - 1:s[1] + 2] = False
    problem = SupervisorProblem(starts=starts, radius=np.array([6.0, 4.0]), eta=np.array([0.1, 0.3]),
                                priority=np.full((2, 40, 25), 50.0), z=np.ones((40, 25)),
                                obstacles=obstacles, horizon=6)
    size = TimeExpandedModel(problem).size()
    assert 600 <= size["x"] <= 1200 and 200 <= size["visit"] <= 400
    assert 300 <= size["sensed_cells"] <= 700


# ---------------------------------------------------------------- exactness
@pytest.mark.parametrize("backend", list(BACKENDS))
@pytest.mark.parametrize("seed,victim", [(0, False), (1, False), (2, True), (3, True)])
def test_milp_equals_brute_force(backend: str, seed: int, victim: bool) -> None:
    problem = tiny_problem(seed, victim=victim)
    best, _ = brute_force(problem)
    res = BACKENDS[backend](**EXACT).solve(problem)
    assert res.status is SolveStatus.OPTIMAL, res.message
    assert not check_feasible(problem, res.paths)
    assert res.objective == pytest.approx(evaluate(problem, res.paths).objective, abs=1e-12)
    assert res.objective == pytest.approx(best, abs=1e-6)
    assert res.bound is not None and res.bound >= best - 1e-6
    assert res.bound >= res.objective - 1e-9  # a bound is never raised to J: rounding only


COARSE = {"tangent_tol": 0.5, "refine_rounds": 0}
"""Tangents so coarse that the library ranks an incumbent of higher exact J below its
final one (milp: seed 24; scip: seed 23 with a victim)."""


@pytest.mark.parametrize("backend", list(BACKENDS))
@pytest.mark.parametrize("seed,victim,opts", [
    (0, False, EXACT), (3, True, EXACT), (1, False, {"node_limit": 1, "refine_rounds": 1}),
    (24, False, COARSE), (23, True, COARSE)])
def test_trace_is_anytime_valid_and_changes_nothing(backend: str, seed: int, victim: bool,
                                                    opts: dict) -> None:
    """The library's trace: incumbents (exact J) never fall, never exceed the optimum and
    start at the warm start's J; the last value and the last bound are the result's; every
    bound is at least the optimum; and the result is the same with the trace switched off."""
    problem = tiny_problem(seed, victim=victim)
    best, _ = brute_force(problem)
    seen: list[dict] = []
    on = BACKENDS[backend](**opts).solve(problem, progress=seen.append)
    off = BACKENDS[backend](**opts, trace=False).solve(problem)
    trace = on.info["trace"]
    assert seen == trace and len(trace) >= 3
    assert "trace" not in off.info
    assert trace[0]["stage"] == "start" and trace[0]["value"] == on.info["warm_objective"]
    values = [t["value"] for t in trace]
    assert all(b >= a for a, b in pairwise(values))
    assert values[-1] <= best + 1e-9
    assert values[-1] == pytest.approx(on.objective, abs=1e-12)
    assert any(t["stage"] == "round 0" for t in trace)  # the library's own callbacks
    bounds = [t["bound"] for t in trace if t["bound"] is not None]
    assert bounds and all(b >= best - 1e-6 for b in bounds)
    assert all(b >= on.objective - 1e-9 for b in bounds)
    assert all(b2 <= b1 for b1, b2 in pairwise(bounds))
    assert bounds[-1] == pytest.approx(on.bound, abs=1e-12)
    works = [t["work"] for t in trace]
    assert all(b >= a for a, b in pairwise(works)) and works[-1] == on.work
    assert (on.status, on.objective, on.bound, on.work) == \
        (off.status, off.objective, off.bound, off.work)
    assert all(np.array_equal(a, b) for a, b in zip(on.paths, off.paths))


@pytest.mark.parametrize("backend", list(BACKENDS))
def test_hard_exclusivity_is_respected(backend: str) -> None:
    problem = tiny_problem(5, victim=True)
    free = SupervisorProblem(**{**_fields(problem), "victim_pos": np.zeros((0, 2), int),
                                "victim_age": np.zeros(0, int), "victim_health": np.zeros(0)})
    cell = problem.victim_pos[0]
    unconstrained = HighsMilpSolver(**EXACT).solve(free)
    both = all((p[1:] == cell).all(axis=1).any() for p in unconstrained.paths)
    assert both, "instance should make both robots want the victim's cell"
    res = BACKENDS[backend](**EXACT).solve(problem)
    on = [bool((p[1:] == cell).all(axis=1).any()) for p in res.paths]
    assert sum(on) <= 1
    assert res.objective <= unconstrained.objective + 1e-9


def _fields(problem: SupervisorProblem) -> dict:
    names = ("starts", "radius", "eta", "priority", "z", "obstacles", "victim_pos", "victim_age",
             "victim_health", "horizon", "w1", "w2", "lam", "c1", "c2", "rho_max", "normalise",
             "chance_epsilon", "stay_probability", "step")
    return {k: getattr(problem, k) for k in names}


@pytest.mark.parametrize("backend", list(BACKENDS))
def test_chance_constrained_equals_brute_force(backend: str) -> None:
    problem = tiny_problem(2, victim=True, epsilon=0.15)
    best, _ = brute_force(problem)
    res = BACKENDS[backend](**EXACT).solve(problem)
    assert res.status is SolveStatus.OPTIMAL, res.message
    assert not check_feasible(problem, res.paths)
    assert res.objective == pytest.approx(best, abs=1e-6)


# ---------------------------------------------------------------- chance, simulated
def _walk(start: np.ndarray, steps: int, obstacles: np.ndarray, stay: float, n: int,
          rng: np.random.Generator) -> np.ndarray:
    """Positions (n, steps + 1, 2) of n independent random walks (the victims' model)."""
    lx, ly = obstacles.shape
    pos = np.tile(start, (n, 1))
    out = [pos.copy()]
    for _ in range(steps):
        cand = pos[:, None, :] + NEIGHBOURS[None, :, :]
        inside = ((cand[..., 0] >= 0) & (cand[..., 0] < lx) & (cand[..., 1] >= 0)
                  & (cand[..., 1] < ly))
        cx, cy = np.clip(cand[..., 0], 0, lx - 1), np.clip(cand[..., 1], 0, ly - 1)
        free = inside & ~obstacles[cx, cy]
        nfree = free.sum(axis=1)
        move = (rng.random(n) >= stay) & (nfree > 0)
        # pick uniformly among the free neighbours
        r = rng.random((n, 8)) * free
        choice = np.argmax(r, axis=1)
        pos = np.where(move[:, None], cand[np.arange(n), choice], pos)
        out.append(pos.copy())
    return np.stack(out, axis=1)


def test_chance_constraint_holds_in_simulation() -> None:
    eps = 0.1
    problem = tiny_problem(2, victim=True, epsilon=eps, horizon=3)
    res = HighsMilpSolver(**EXACT).solve(problem)
    assert res.status.has_solution
    rng = np.random.default_rng(12345)
    n = 40000
    age = int(problem.victim_age[0])
    walks = _walk(problem.victim_pos[0], age + problem.horizon, problem.obstacles,
                  problem.stay_probability, n, rng)

    def meets(path: np.ndarray) -> np.ndarray:
        hit = np.zeros(n, dtype=bool)
        for j, cell in enumerate(path[1:], start=1):
            hit |= (walks[:, age + j] == cell).all(axis=1)
        return hit

    both = meets(res.paths[0]) & meets(res.paths[1])
    sd = np.sqrt(eps * (1 - eps) / n)
    assert both.mean() <= eps + 4 * sd
    # the constraint matters here: without it both robots meet the victim more often
    free = SupervisorProblem(**{**_fields(problem), "chance_epsilon": None,
                                "victim_pos": np.zeros((0, 2), int), "victim_age": np.zeros(0, int),
                                "victim_health": np.zeros(0)})
    unc = HighsMilpSolver(**EXACT).solve(free)
    assert (meets(unc.paths[0]) & meets(unc.paths[1])).mean() > eps


# ---------------------------------------------------------------- contract
def _default_like(seed: int = 0, horizon: int = 6) -> SupervisorProblem:
    rng = np.random.default_rng(seed)
    lx, ly = 40, 25
    obstacles = rng.random((lx, ly)) < 0.1
    starts = np.array([[9, 7], [12, 9]])
    for s in starts:
        obstacles[s[0] - 1:s[0] + 2, s[1] - 1:s[1] + 2] = False
    xs, ys = np.meshgrid(np.arange(lx), np.arange(ly), indexing="ij")
    base = 50 + 40 * np.sin(xs / 5.0) * np.cos(ys / 4.0)
    priority = np.clip(np.stack([base + rng.normal(0, 10, (lx, ly)) for _ in range(2)]), 0, 100)
    priority[:, obstacles] = 0.0
    z = np.ones((lx, ly))
    z[:15, :12] = rng.uniform(0.05, 0.5, (15, 12))
    return SupervisorProblem(starts=starts, radius=np.array([6.0, 4.0]), eta=np.array([0.1, 0.3]),
                             priority=priority, z=z, obstacles=obstacles, horizon=horizon)


def _straight_paths(problem: SupervisorProblem) -> list[np.ndarray]:
    out = []
    for s in problem.starts:
        path = [tuple(s)]
        for _ in range(2):
            q = (path[-1][0] + 1, path[-1][1])
            if problem.obstacles[q]:
                break
            path.append(q)
        out.append(np.array(path))
    return out


@pytest.mark.parametrize("backend", list(BACKENDS))
def test_a_node_limit_stops_the_search_with_valid_paths(backend: str) -> None:
    """The work budget (nodes per round, rounds) stops the search; the paths stay valid."""
    problem = _default_like(horizon=3)
    warm = _straight_paths(problem)
    res = BACKENDS[backend](node_limit=1, refine_rounds=1).solve(problem, warm_start=warm)
    assert res.status in (SolveStatus.BUDGET, SolveStatus.OPTIMAL, SolveStatus.FEASIBLE), res.message
    assert res.work <= 2 and res.info["rounds"] <= 2
    assert not check_feasible(problem, res.paths)
    assert res.objective >= evaluate(problem, warm).objective - 1e-12
    if res.bound is not None:
        assert res.bound >= res.objective - 1e-9


@pytest.mark.parametrize("backend", list(BACKENDS))
def test_a_wall_clock_that_ran_out_stops_the_search(backend: str, expired_clock) -> None:
    """With the opt-in wall clock run out, the MILP stops at once: the warm start or better with
    status time_limit, or the declared failure NothingFound (nothing new found in time),
    which keeps the warm start in force."""
    problem = _default_like(horizon=3)
    warm = _straight_paths(problem)
    res = BACKENDS[backend](budget="large", time_limit_s=1.0).solve(problem, warm_start=warm)
    assert res.status in (SolveStatus.TIME_LIMIT, SolveStatus.FAILED), res.message
    if res.status is SolveStatus.FAILED:
        assert res.info["error"] == "NothingFound"
    assert not check_feasible(problem, res.paths)
    assert res.objective >= evaluate(problem, warm).objective - 1e-12


def test_warm_start_kept_when_better_and_failure_is_reported(monkeypatch) -> None:
    problem = tiny_problem(0)
    best, pair = brute_force(problem)
    solver = HighsMilpSolver(**EXACT)
    res = solver.solve(problem, warm_start=pair)
    assert res.objective == pytest.approx(best, abs=1e-6)

    def boom(*args, **kwargs):
        raise SolverError("backend exploded")

    monkeypatch.setattr(HighsEngine, "run", boom)
    res = solver.solve(problem, warm_start=pair)
    assert res.status is SolveStatus.FAILED
    assert "backend exploded" in res.message
    assert all(np.array_equal(a, b) for a, b in zip(res.paths, pair))


def test_a_library_error_is_a_failure_and_a_bug_is_not(monkeypatch) -> None:
    import highspy

    problem = tiny_problem(0)

    def library_error(*args, **kwargs):
        raise highspy.HighsError("HiGHS said no")

    monkeypatch.setattr(HighsEngine, "run", library_error)
    res = HighsMilpSolver().solve(problem)
    assert res.status is SolveStatus.FAILED and "HighsError: HiGHS said no" in res.message

    def bug(*args, **kwargs):
        raise RuntimeError("not a solver failure")

    monkeypatch.setattr(HighsEngine, "run", bug)
    with pytest.raises(RuntimeError, match="not a solver failure"):
        HighsMilpSolver().solve(problem)


def test_milp_is_pure_and_hybrid_searches_first() -> None:
    """"milp" finds its paths with the MILP alone; "hybrid" runs the search, then the MILP."""
    problem = tiny_problem(1)
    best, _ = brute_force(problem)
    pure = HighsMilpSolver(**EXACT).solve(problem)
    assert "kicks" not in pure.info and pure.work_unit == "nodes"
    assert pure.objective == pytest.approx(best, abs=1e-6)
    solver = SearchThenMilpSolver(**EXACT)
    both = solver.solve(problem)
    assert both.info["kicks"] == solver.options.max_iterations > 0
    assert both.info["found_by"] in ("search", "milp")
    assert both.status is SolveStatus.OPTIMAL and both.objective == pytest.approx(best, abs=1e-6)


def test_node_limit_is_the_budget() -> None:
    problem = _default_like(horizon=3)
    res = HighsMilpSolver(node_limit=1, refine_rounds=0).solve(problem, _straight_paths(problem))
    assert res.status in (SolveStatus.BUDGET, SolveStatus.OPTIMAL), res.message
    assert res.work == res.info["nodes"] <= 1 and res.info["rounds"] == 1
    if res.status is SolveStatus.BUDGET:
        assert res.gap is not None and res.gap > 1e-6


def test_unknown_option_is_an_error() -> None:
    with pytest.raises(SolverOptionError, match=r"supervisor\.solver_options\.gap: unknown option"):
        HighsMilpSolver(gap=0.1)


def test_registry_names() -> None:
    from saropt.registry import SOLVERS

    get_solver_class = SOLVERS.get_class

    assert get_solver_class("milp") is HighsMilpSolver
    assert get_solver_class("scip") is ScipMilpSolver
    assert get_solver_class("hybrid") is SearchThenMilpSolver
    assert HighsMilpSolver.gives_bound and HighsMilpSolver.exact and HighsMilpSolver.anytime
