"""One conformance suite for every supervisory backend (cvxpy / Gymnasium style).

Every registered backend whose library is installed runs on the same seeded
random problems; backends whose module is missing (or does not import yet) are
reported as skipped.  A backend must return feasible paths, report the
evaluator's J, never do worse than its warm start, give a valid bound if it
gives one, and honour its time limit.  Each (backend, problem) pair is solved
once and the checks share the result.
"""

from __future__ import annotations

import numpy as np
import pytest
from saropt.formulations.evaluator import check_feasible, evaluate
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import legal_prefix, repair, stay_paths
from saropt.solvers import get_solver_class, make_solver, solver_names

pytestmark = pytest.mark.solver

TIME_LIMIT_S = 0.3


def time_slack(limit: float) -> float:
    """Allowed wall time: generous (model building, first imports), but bounded."""
    return 1.5 * limit + 1.5


def _backend_params() -> list:
    out = []
    for name in solver_names():
        try:
            cls = get_solver_class(name)
            ok, why = cls.is_available(), "library not installed"
        except Exception as exc:  # noqa: BLE001 -- a module being written must not break collection
            ok, why = False, f"cannot import: {type(exc).__name__}: {exc}"
        marks = () if ok else (pytest.mark.skip(reason=f"{name}: {why}"),)
        out.append(pytest.param(name, id=name, marks=marks))
    return out


BACKENDS = _backend_params()


def make_problem(size: str, exclusivity: str, seed: int,
                 normalise: bool = True) -> SupervisorProblem:
    """A seeded random problem: ``size`` small/medium, ``exclusivity`` none/hard/chance."""
    rng = np.random.default_rng(seed)
    if size == "small":
        lx, ly, n, h = int(rng.integers(8, 10)), int(rng.integers(8, 10)), 2, 3
    else:
        lx, ly, n = int(rng.integers(10, 13)), int(rng.integers(10, 13)), 3
        h = int(rng.integers(4, 6))
    obstacles = rng.random((lx, ly)) < 0.12
    free = np.argwhere(~obstacles)
    starts = free[rng.choice(len(free), n, replace=False)]
    nv = 0 if exclusivity == "none" else int(rng.integers(2, 5))
    # victims near the robots, so that exclusivity actually binds
    near = free[np.abs(free[:, None, :] - starts[None, :, :]).max(axis=2).min(axis=1) <= 2]
    victims = near[rng.choice(len(near), min(nv, len(near)), replace=False)] if nv else \
        np.zeros((0, 2), dtype=int)
    nv = len(victims)
    return SupervisorProblem(
        starts=starts,
        radius=rng.uniform(1.5, 3.5, n),
        eta=rng.uniform(0.1, 0.6, n),
        priority=rng.uniform(0.0, 100.0, (n, lx, ly)),
        z=rng.uniform(0.0, 1.0, (lx, ly)),
        obstacles=obstacles,
        victim_pos=victims,
        victim_age=rng.integers(0, 3, nv),
        victim_health=rng.uniform(10.0, 100.0, nv),
        horizon=h,
        chance_epsilon=float(rng.uniform(0.05, 0.3)) if exclusivity == "chance" else None,
        normalise=normalise,
    )


def random_warm_start(problem: SupervisorProblem, seed: int) -> list[np.ndarray]:
    """Feasible paths from random walks (repaired), as a local controller might propose."""
    rng = np.random.default_rng(seed)
    steps = np.array([(dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy])
    walks = []
    for s in problem.starts:
        moves = steps[rng.integers(0, 8, problem.horizon)]
        walks.append(np.vstack([s, s + np.cumsum(moves, axis=0)]))
    return repair(problem, walks)


CASES = {
    "small-free": ("small", "none", 11, True),
    "small-hard": ("small", "hard", 12, True),
    "small-chance": ("small", "chance", 13, True),
    "small-verbatim": ("small", "hard", 14, False),
    "medium-free": ("medium", "none", 21, True),
    "medium-hard": ("medium", "hard", 22, True),
    "medium-chance": ("medium", "chance", 23, True),
}

_SOLVED: dict[tuple[str, str], tuple] = {}


def solved(name: str, case: str):
    """(problem, warm start, result) of backend ``name`` on ``case``, solved once per session."""
    key = (name, case)
    if key not in _SOLVED:
        size, excl, seed, normalise = CASES[case]
        problem = make_problem(size, excl, seed, normalise)
        warm = random_warm_start(problem, seed + 1000)
        result = make_solver(name).solve(problem, warm, TIME_LIMIT_S)
        _SOLVED[key] = (problem, warm, result)
    return _SOLVED[key]


@pytest.fixture(params=list(CASES), ids=list(CASES))
def case(request) -> str:
    return request.param


@pytest.mark.parametrize("name", BACKENDS)
class TestConformance:
    def test_feasible_paths(self, name: str, case: str) -> None:
        problem, _, r = solved(name, case)
        assert r.status.has_solution, f"{r.status}: {r.message}"
        assert r.solver == name
        assert len(r.paths) == problem.n_robots
        assert check_feasible(problem, r.paths) == ()

    def test_objective_is_the_evaluators(self, name: str, case: str) -> None:
        problem, _, r = solved(name, case)
        assert abs(r.objective - evaluate(problem, r.paths).objective) <= 1e-9

    def test_not_below_warm_start(self, name: str, case: str) -> None:
        problem, warm, r = solved(name, case)
        assert r.objective >= evaluate(problem, warm).objective - 1e-9

    def test_bound_is_valid(self, name: str, case: str) -> None:
        _, _, r = solved(name, case)
        if r.bound is None:
            return
        assert np.isfinite(r.bound)
        assert r.bound >= r.objective - 1e-6 * (1.0 + abs(r.objective))
        assert r.gap is not None and r.gap >= 0.0

    def test_time_limit_honoured(self, name: str, case: str) -> None:
        _, _, r = solved(name, case)
        assert 0.0 <= r.wall_time_s <= time_slack(TIME_LIMIT_S)

    def test_save_load_roundtrip_keeps_j(self, name: str, case: str, tmp_path) -> None:
        problem, warm, r = solved(name, case)
        path = tmp_path / "problem.npz"
        problem.save(path)
        loaded = SupervisorProblem.load(path)
        assert evaluate(loaded, r.paths).objective == pytest.approx(r.objective, abs=1e-12)
        assert evaluate(loaded, warm).objective == pytest.approx(evaluate(problem, warm).objective,
                                                                 abs=1e-12)


@pytest.mark.parametrize("name", BACKENDS)
@pytest.mark.parametrize("case_name", ["small-hard", "medium-chance"])
def test_without_warm_start(name: str, case_name: str) -> None:
    size, excl, seed, normalise = CASES[case_name]
    problem = make_problem(size, excl, seed, normalise)
    r = make_solver(name).solve(problem, None, TIME_LIMIT_S)
    assert r.status.has_solution, f"{r.status}: {r.message}"
    assert check_feasible(problem, r.paths) == ()
    assert r.objective >= evaluate(problem, stay_paths(problem)).objective - 1e-9
    assert r.wall_time_s <= time_slack(TIME_LIMIT_S)


# ---------------------------------------------------------------- repair and heuristics

def test_repair_makes_any_candidate_feasible() -> None:
    for seed in range(30):
        problem = make_problem("small", ("none", "hard", "chance")[seed % 3], seed)
        rng = np.random.default_rng(seed)
        junk = [rng.integers(-2, 11, (int(rng.integers(0, 9)), 2)) for _ in range(problem.n_robots)]
        junk[0] = np.vstack([problem.starts[0], problem.starts[0] + np.cumsum(
            rng.integers(-1, 2, (8, 2)), axis=0)])
        fixed = repair(problem, junk)
        assert check_feasible(problem, fixed) == ()
        assert all(tuple(p[0]) == tuple(s) for p, s in zip(fixed, problem.starts))


def test_legal_prefix_cuts_at_the_first_illegal_move() -> None:
    problem = make_problem("small", "none", 3)
    s = problem.starts[0]
    free_moves = [d for d in ((1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, -1), (1, -1), (-1, 1))
                  if 0 <= s[0] + d[0] < problem.shape[0] and 0 <= s[1] + d[1] < problem.shape[1]
                  and not problem.obstacles[s[0] + d[0], s[1] + d[1]]]
    one = s + np.array(free_moves[0])
    path = np.array([s, one, s, one + 5])  # back to the start: a repeat
    assert legal_prefix(problem, 0, path).tolist() == [s.tolist(), one.tolist()]
    assert legal_prefix(problem, 0, None).tolist() == [s.tolist()]


def test_repair_keeps_the_better_robot_on_a_shared_victim() -> None:
    z = np.ones((6, 6))
    prio = np.zeros((2, 6, 6))
    prio[0, 2, 3] = 100.0  # the victim's cell is worth much more to robot 0
    problem = SupervisorProblem(starts=[[2, 1], [2, 5]], radius=[1.5, 1.5], eta=[0.5, 0.5],
                                priority=prio, z=z, obstacles=np.zeros((6, 6), dtype=bool),
                                victim_pos=[[2, 3]], victim_age=[0], victim_health=[50.0],
                                horizon=3)
    paths = [np.array([[2, 1], [2, 2], [2, 3], [2, 4]]), np.array([[2, 5], [2, 4], [2, 3], [2, 2]])]
    fixed = repair(problem, paths)
    assert check_feasible(problem, fixed) == ()
    assert fixed[0].tolist() == paths[0].tolist()
    assert fixed[1].tolist() == [[2, 5], [2, 4]]


@pytest.mark.parametrize("name,option",
                         [("search", "max_iterations"), ("pattern", "max_evaluations"),
                          ("paths", "max_pairs")])
def test_same_seed_same_result(name: str, option: str) -> None:
    problem = make_problem("medium", "chance", 5)
    runs = [make_solver(name, seed=7, **{option: 30}).solve(problem, None, 30.0) for _ in range(2)]
    assert runs[0].objective == runs[1].objective
    assert all((a == b).all() for a, b in zip(runs[0].paths, runs[1].paths))


def _all_simple_paths(problem: SupervisorProblem, robot: int) -> list[np.ndarray]:
    lx, ly = problem.shape
    out: list[np.ndarray] = []

    def rec(path: list[tuple[int, int]]) -> None:
        out.append(np.array(path))
        if len(path) > problem.horizon:
            return
        x, y = path[-1]
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                q = (x + dx, y + dy)
                if (dx or dy) and 0 <= q[0] < lx and 0 <= q[1] < ly and not problem.obstacles[q] \
                        and q not in path:
                    rec(path + [q])

    rec([tuple(int(v) for v in problem.starts[robot])])
    return out


def test_search_finds_the_optimum_of_tiny_problems() -> None:
    for seed in range(4):
        rng = np.random.default_rng(seed)
        problem = SupervisorProblem(
            starts=[[1, 1], [3, 4]], radius=[2.0, 1.5], eta=[0.2, 0.4],
            priority=rng.uniform(0, 100, (2, 5, 5)), z=rng.uniform(0, 1, (5, 5)),
            obstacles=np.isin(np.arange(25).reshape(5, 5), [4, 20, 13 + seed]),
            victim_pos=[[2, 2]], victim_age=[0], victim_health=[40.0], horizon=2)
        best = -np.inf
        for a in _all_simple_paths(problem, 0):
            for b in _all_simple_paths(problem, 1):
                ev = evaluate(problem, [a, b])
                if ev.feasible:
                    best = max(best, ev.objective)
        r = make_solver("search", max_iterations=10).solve(problem, None, 10.0)
        assert r.objective == pytest.approx(best, abs=1e-9)


@pytest.mark.parametrize("name", BACKENDS)
def test_a_broken_problem_gives_failed_not_an_exception(name):
    """The shared Solver.solve turns any backend exception into status FAILED."""
    from saropt.solvers.base import SolveStatus

    res = make_solver(name).solve(None, None, 0.1)
    assert res.status is SolveStatus.FAILED and "AttributeError" in res.message
