"""One conformance suite for every supervisory backend (cvxpy / Gymnasium style).

Every registered backend whose library is installed runs on the same seeded
random problems with its default options (the "default" work budget, no wall
clock); backends whose module is missing (or does not import yet) are reported
as skipped.  A backend must return feasible paths, report the evaluator's J,
never do worse than its warm start, give a valid bound exactly when it says it
gives bounds, repeat itself exactly, stop when the opt-in wall clock runs out, validate its
options, and let bugs (any exception it does not declare) propagate.  Each
(backend, problem) pair is solved once and the checks share the result.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import simple_paths
from saropt.formulations.evaluator import check_feasible, evaluate
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import legal_prefix, repair, stay_paths
from saropt.registry import SOLVERS, make_solver, register_solver, solver_names
from saropt.solvers.base import (
    BUDGETS,
    InjectedFault,
    SearchOutcome,
    Solver,
    SolverOptionError,
    SolveStatus,
)

get_solver_class = SOLVERS.get_class

pytestmark = pytest.mark.solver

TIME_LIMIT_S = 0.3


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
        result = make_solver(name).solve(problem, warm)
        _SOLVED[key] = (problem, warm, result)
    return _SOLVED[key]


@pytest.fixture(params=list(CASES), ids=list(CASES))
def case(request) -> str:
    return request.param


@pytest.mark.xdist_group("conformance")  # one worker solves each (backend, case) once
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
        assert "InvalidBound" not in r.message
        if not get_solver_class(name).gives_bound:
            assert r.bound is None
            return
        assert r.bound is not None, f"{name} gives bounds but gave none: {r.message}"
        assert np.isfinite(r.bound)
        assert r.bound >= r.objective - 1e-6 * (1.0 + abs(r.objective))
        assert r.gap is not None and r.gap >= 0.0

    def test_status_and_statistics(self, name: str, case: str) -> None:
        _, _, r = solved(name, case)
        cls = get_solver_class(name)
        assert r.status is not SolveStatus.TIME_LIMIT  # no wall clock by default
        if r.status is SolveStatus.OPTIMAL:
            assert r.gap is not None and r.gap <= 1e-6
        assert r.budget == "default" and r.work_unit == cls.work_unit
        assert r.work >= 0 and r.iterations >= 0 and r.wall_time_s >= 0.0
        assert r.info["source"] in ("search", "warm_start")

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
    r = make_solver(name).solve(problem)
    assert r.status.has_solution, f"{r.status}: {r.message}"
    assert check_feasible(problem, r.paths) == ()
    assert r.objective >= evaluate(problem, stay_paths(problem)).objective - 1e-9


@pytest.mark.parametrize("name", BACKENDS)
def test_a_wall_clock_that_ran_out_stops_every_backend(name: str, expired_clock) -> None:
    """The opt-in wall clock stops even the large budget at its first check (the clock is
    made to run out, so the outcome does not depend on the machine): the warm start or
    better, or a declared failure that keeps the warm start in force; never a run to the
    budget's end."""
    size, excl, seed, normalise = CASES["medium-hard"]
    problem = make_problem(size, excl, seed, normalise)
    warm = random_warm_start(problem, seed + 1000)
    r = make_solver(name, {"time_limit_s": TIME_LIMIT_S}, budget="large").solve(problem, warm)
    searches = get_solver_class(name).anytime or get_solver_class(name).gives_bound
    allowed = {SolveStatus.TIME_LIMIT, SolveStatus.FAILED} if searches else {SolveStatus.FEASIBLE}
    assert r.status in allowed, f"{r.status}: {r.message}"
    if r.status is SolveStatus.FAILED:
        assert r.info["error"] == "NothingFound", r.message  # nothing new found in time
    assert check_feasible(problem, r.paths) == ()
    assert r.objective >= evaluate(problem, warm).objective - 1e-9


@pytest.mark.xdist_group("conformance")
@pytest.mark.parametrize("name", BACKENDS)
def test_default_options_repeat_exactly(name: str) -> None:
    """Two solves with default options (fresh instances) give the same paths, J, bound and work."""
    problem, warm, a = solved(name, "medium-hard")
    b = make_solver(name).solve(problem, warm)
    assert a.status is b.status and a.status.has_solution, a.message
    assert len(a.paths) == len(b.paths) == problem.n_robots
    assert all(np.array_equal(p, q) for p, q in zip(a.paths, b.paths))
    assert a.objective == b.objective and a.bound == b.bound
    assert a.work == b.work and a.iterations == b.iterations and a.message == b.message


@pytest.mark.parametrize("name", BACKENDS)
def test_options_are_validated(name: str) -> None:
    cls = get_solver_class(name)
    with pytest.raises(SolverOptionError, match=r"supervisor\.solver_options\.no_such_option"):
        make_solver(name, {"no_such_option": 1})
    with pytest.raises(SolverOptionError, match=r"supervisor\.solver_options\.gap_tol"):
        make_solver(name, {"gap_tol": -1.0})
    with pytest.raises(SolverOptionError, match=r"supervisor\.budget"):
        make_solver(name, budget="huge")
    assert set(cls.budgets) == set(BUDGETS)
    for budget, preset in cls.budgets.items():
        assert "time_limit_s" not in preset  # a preset is a work budget, never a wall clock
        solver = make_solver(name, budget=budget)
        assert solver.budget == budget and solver.options.time_limit_s is None
        got = solver.options.model_dump()
        for key, value in preset.items():  # a nested options model: the keys the preset sets
            assert ({k: got[key][k] for k in value} if isinstance(value, dict)
                    else got[key]) == value
    assert make_solver(name, {"seed": 3}).options.seed == 3


@pytest.mark.parametrize("name", BACKENDS)
def test_declared_failures_are_narrow(name: str) -> None:
    """No backend declares the exceptions that mean a bug."""
    declared = get_solver_class(name).declared_failures()
    for bug in (AttributeError, TypeError, KeyError, IndexError, ValueError, NameError):
        assert not issubclass(bug, declared), f"{name} treats {bug.__name__} as a solver failure"


@pytest.mark.parametrize("name", BACKENDS)
def test_injected_fault_is_failed_with_the_warm_start(name: str) -> None:
    problem = make_problem("small", "hard", 12)
    warm = random_warm_start(problem, 5)
    r = make_solver(name).solve(problem, warm, fault=InjectedFault("injected"))
    assert r.status is SolveStatus.FAILED and not r.status.has_solution
    assert "InjectedFault: injected" in r.message
    assert all(np.array_equal(p, q) for p, q in zip(r.paths, warm))
    assert r.objective == pytest.approx(evaluate(problem, warm).objective, abs=1e-12)


# where an AttributeError is raised inside each backend's own search (a name the
# backend's code looks up during its search); other backends: in their _search
_INSIDE = {
    "search": "saropt.solvers.ils.SearchState",
    "hybrid": "saropt.solvers.ils.SearchState",
    "pattern": "saropt.solvers.pattern.FastObjective",
    "milp": "saropt.solvers.tangent_milp.TimeExpandedModel",
    "scip": "saropt.solvers.tangent_milp.TimeExpandedModel",
    "relax": "saropt.solvers.rounded_relaxation.TimeExpandedModel",
    "nlp": "saropt.solvers.rounded_relaxation.TimeExpandedModel",
}


def _raise_attribute_error(*args, **kwargs):
    raise AttributeError("a bug inside the backend")


@pytest.mark.parametrize("name", BACKENDS)
def test_a_bug_inside_a_backend_propagates(name: str, monkeypatch) -> None:
    """An AttributeError is a bug, not a solver failure: it leaves solve() unchanged."""
    if name in _INSIDE:
        monkeypatch.setattr(_INSIDE[name], _raise_attribute_error)
    else:
        monkeypatch.setattr(get_solver_class(name), "_search", _raise_attribute_error)
    problem = make_problem("small", "hard", 12)
    with pytest.raises(AttributeError, match="a bug inside the backend"):
        make_solver(name).solve(problem, random_warm_start(problem, 5))


def test_solve_needs_a_problem() -> None:
    with pytest.raises(TypeError, match="SupervisorProblem"):
        make_solver("local").solve(None)
    problem = make_problem("small", "none", 11)
    with pytest.raises(TypeError, match="fault"):
        make_solver("local").solve(problem, fault=RuntimeError("not a SolverError"))


class _BuggySolver(Solver):
    """A backend with a bug: its search dereferences None."""

    name = "buggy"

    def _search(self, problem, ctx):
        return None.candidates  # AttributeError


class _LowBoundSolver(Solver):
    """A backend that claims a bound below the J of the paths it returns."""

    name = "low-bound"
    gives_bound = True

    def _search(self, problem, ctx):
        return SearchOutcome(candidates=[ctx.warm], bound=ctx.warm_objective - 0.5)


class _NothingSolver(Solver):
    """A backend that returns only infeasible candidates."""

    name = "nothing"

    def _search(self, problem, ctx):
        too_long = [np.vstack([p, p + 100]) for p in ctx.warm]
        return SearchOutcome(candidates=[too_long], work=3)


def test_an_invalid_bound_is_failed_with_invalid_bound() -> None:
    problem = make_problem("small", "hard", 12)
    r = _LowBoundSolver().solve(problem, random_warm_start(problem, 5))
    assert r.status is SolveStatus.FAILED and "InvalidBound" in r.message
    assert r.info["error"] == "InvalidBound" and r.bound is None


def test_infeasible_candidates_are_dropped_and_nothing_found_is_failed() -> None:
    problem = make_problem("small", "hard", 12)
    r = _NothingSolver().solve(problem)
    assert r.status is SolveStatus.FAILED and "nothing found" in r.message
    assert "infeasible candidate dropped" in r.message and r.work == 3


def test_a_bug_inside_a_backend_propagates_out_of_the_closed_loop() -> None:
    from conftest import small_scenario
    from saropt.simulation import simulate
    from saropt.world.scenario import parse_scenario

    data = small_scenario(controller="cooperative", solver="conformance-buggy", steps=15)
    data["supervisor"] = {"tau_int": 3, "horizon": 3}
    data["robots"][1]["start"] = [3, 2]  # close to robot 0: conflicts from the start
    register_solver("conformance-buggy", _BuggySolver)
    try:
        with pytest.raises(AttributeError, match="candidates"):
            simulate(parse_scenario(data))
    finally:
        SOLVERS.unregister("conformance-buggy")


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
                          ("paths", "work")])
def test_same_seed_same_result(name: str, option: str) -> None:
    problem = make_problem("medium", "chance", 5)
    runs = [make_solver(name, seed=7, **{option: 30}).solve(problem) for _ in range(2)]
    assert runs[0].objective == runs[1].objective
    assert all((a == b).all() for a, b in zip(runs[0].paths, runs[1].paths))


def test_search_finds_the_optimum_of_tiny_problems() -> None:
    for seed in range(4):
        rng = np.random.default_rng(seed)
        problem = SupervisorProblem(
            starts=[[1, 1], [3, 4]], radius=[2.0, 1.5], eta=[0.2, 0.4],
            priority=rng.uniform(0, 100, (2, 5, 5)), z=rng.uniform(0, 1, (5, 5)),
            obstacles=np.isin(np.arange(25).reshape(5, 5), [4, 20, 13 + seed]),
            victim_pos=[[2, 2]], victim_age=[0], victim_health=[40.0], horizon=2)
        best = -np.inf
        for a in simple_paths(problem, 0):
            for b in simple_paths(problem, 1):
                ev = evaluate(problem, [a, b])
                if ev.feasible:
                    best = max(best, ev.objective)
        r = make_solver("search", max_iterations=10).solve(problem)
        assert r.objective == pytest.approx(best, abs=1e-9)
