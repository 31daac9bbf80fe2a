"""The convex relaxation against the evaluator, brute force, and across its two builders."""

from __future__ import annotations

import importlib.util
import warnings

import numpy as np
import pytest
from conftest import simple_paths
from saropt.formulations.evaluator import evaluate, grade_scale
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.relaxation import ConvexRelaxation
from saropt.formulations.repair import repair
from saropt.formulations.rounding import ROUNDINGS, round_solution
from saropt.formulations.time_expanded import TimeExpandedModel

from saropt.world.sensor import Sensor, sigma_field

HAS_CVXPY = all(importlib.util.find_spec(m) is not None for m in ("cvxpy", "clarabel"))
HAS_CASADI = importlib.util.find_spec("casadi") is not None

VARIANTS = {
    "exp-only": {"flow": False, "secant": False},
    "flow": {"flow": True, "secant": False},
    "flow-secant": {},
    "chain": {"chain": True},
}


def random_problem(seed: int, chance: bool = False, normalise: bool = True, shape=(9, 8),
                   horizon: int = 4) -> SupervisorProblem:
    rng = np.random.default_rng(seed)
    lx, ly = shape
    obstacles = rng.random((lx, ly)) < 0.1
    free = np.argwhere(~obstacles)
    starts = free[rng.choice(len(free), 2, replace=False)]
    victims = free[rng.choice(len(free), 3, replace=False)]
    return SupervisorProblem(
        starts=starts, radius=rng.uniform(1.5, 3.0, 2), eta=rng.uniform(0.1, 0.5, 2),
        priority=rng.uniform(0, 100, (2, lx, ly)), z=rng.uniform(0, 1, (lx, ly)),
        obstacles=obstacles, victim_pos=victims, victim_age=rng.integers(0, 3, 3),
        victim_health=rng.uniform(10, 100, 3), horizon=horizon,
        chance_epsilon=0.2 if chance else None, normalise=normalise)


def random_paths(problem: SupervisorProblem, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    walks = [np.vstack([s, s + np.cumsum(rng.integers(-1, 2, (problem.horizon, 2)), axis=0)])
             for s in problem.starts]
    return repair(problem, walks)


def tiny_problem(seed: int) -> SupervisorProblem:
    """2 robots, 5 x 5, H = 3, one victim (hard exclusivity)."""
    rng = np.random.default_rng(seed)
    obstacles = np.zeros((5, 5), dtype=bool)
    obstacles[rng.integers(0, 5), rng.integers(0, 5)] = True
    free = np.argwhere(~obstacles)
    pick = free[rng.choice(len(free), 3, replace=False)]
    return SupervisorProblem(
        starts=pick[:2], radius=[2.0, 1.5], eta=[0.2, 0.4],
        priority=rng.uniform(0, 100, (2, 5, 5)), z=rng.uniform(0, 1, (5, 5)),
        obstacles=obstacles, victim_pos=pick[2:], victim_age=[0], victim_health=[50.0],
        horizon=3)


def brute_force(problem: SupervisorProblem) -> float:
    """The best J over all feasible pairs of paths (2 robots, hard exclusivity), vectorised."""
    gw = problem.w1 / grade_scale(problem)
    const = problem.z.sum() if problem.normalise else problem.z.size
    fields, grades, on_victim = [], [], []
    for i in range(2):
        paths = simple_paths(problem, i)
        sensor = Sensor(float(problem.radius[i]), float(problem.eta[i]))
        f = np.ones((len(paths), problem.z.size))
        for k, p in enumerate(paths):
            for c in p[1:]:
                f[k] *= sigma_field(problem.shape, (int(c[0]), int(c[1])), sensor).ravel()
        fields.append(f)
        rho = problem.priority[i]
        grades.append(np.array([-problem.c1 * len(p) + problem.c2 * float(
            problem.lam ** np.arange(len(p)) @ rho[p[:, 0], p[:, 1]]) for p in paths]))
        on_victim.append(np.array([[(p[1:] == v).all(axis=1).any() for v in problem.victim_pos]
                                   for p in paths], dtype=int))
    z_pred = (fields[0] * problem.z.ravel()) @ fields[1].T
    j = gw * (grades[0][:, None] + grades[1][None, :]) + problem.w2 * (const - z_pred)
    j[(on_victim[0] @ on_victim[1].T) > 0] = -np.inf
    return float(j.max())


@pytest.mark.parametrize("variant", list(VARIANTS), ids=list(VARIANTS))
@pytest.mark.parametrize("seed,chance,normalise",
                         [(1, False, True), (2, True, True), (3, False, False)],
                         ids=["hard", "chance", "verbatim"])
def test_relaxation_at_integer_points_is_the_evaluators_j(variant, seed, chance, normalise) -> None:
    problem = random_problem(seed, chance, normalise)
    model = TimeExpandedModel(problem)
    relax = ConvexRelaxation(model, **VARIANTS[variant])
    for k in range(5):
        paths = random_paths(problem, 100 * seed + k)
        lin = relax.columns(model.encode(paths))
        assert relax.violation(lin) <= 1e-9
        exact = evaluate(problem, paths).objective
        assert relax.objective(lin) == pytest.approx(exact, abs=1e-6 + model.truncation_error)
        # the cuts are inactive at integer points: t is exp(L) itself
        n = relax.visit @ lin
        np.testing.assert_allclose(relax.uncertainty_factor(lin), np.exp(relax.sensing @ n),
                                   atol=1e-12)


@pytest.mark.solver
@pytest.mark.skipif(not HAS_CVXPY, reason="cvxpy/clarabel not installed")
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_relaxation_optimum_bounds_the_brute_force_optimum(seed) -> None:
    import cvxpy as cp
    from saropt.solvers.relax_cvxpy import cvxpy_problem

    problem = tiny_problem(seed)
    best = brute_force(problem)
    model = TimeExpandedModel(problem)
    for kw in VARIANTS.values():
        relax = ConvexRelaxation(model, **kw)
        prob, v = cvxpy_problem(relax)
        prob.solve(solver=cp.CLARABEL)
        assert prob.status == cp.OPTIMAL
        assert relax.bound(prob.value) >= best - 1e-9
        assert relax.objective(v.value) == pytest.approx(prob.value, abs=1e-5)


@pytest.mark.solver
@pytest.mark.skipif(not (HAS_CVXPY and HAS_CASADI), reason="cvxpy/clarabel or casadi not installed")
def test_cvxpy_and_casadi_builders_agree() -> None:
    import casadi as ca
    import cvxpy as cp
    from saropt.solvers.nlp_casadi import casadi_program
    from saropt.solvers.relax_cvxpy import cvxpy_problem

    problem = random_problem(4)
    model = TimeExpandedModel(problem)
    relax = ConvexRelaxation(model)
    prob, _ = cvxpy_problem(relax)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Solution may be inaccurate")
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-7, tol_gap_rel=1e-7, tol_feas=1e-7)
    assert prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
    prog = casadi_program(relax)
    solver = ca.nlpsol("r", "ipopt", prog.nlp, {"print_time": False, "ipopt.print_level": 0,
                                                "ipopt.sb": "yes"})
    x0 = relax.lifted_start(relax.columns(model.encode(random_paths(problem, 0))))
    sol = solver(x0=x0, lbx=prog.lbx, ubx=prog.ubx, lbg=prog.lbg, ubg=prog.ubg)
    assert solver.stats()["return_status"] == "Solve_Succeeded"
    assert -float(sol["f"]) == pytest.approx(prob.value, abs=1e-4)
    x = np.array(sol["x"]).ravel()
    assert relax.objective(x) == pytest.approx(-float(sol["f"]), abs=1e-6)


def test_rounding_an_integer_point_recovers_its_paths() -> None:
    problem = random_problem(5)
    model = TimeExpandedModel(problem)
    for k in range(4):
        paths = random_paths(problem, k)
        got, j, info = round_solution(problem, model, model.encode(paths), methods=("argmax",))
        assert evaluate(problem, got).feasible
        assert j >= evaluate(problem, paths).objective - 1e-9
        assert set(info) == {"argmax"}


def test_every_rounding_is_feasible_on_fractional_points() -> None:
    rng = np.random.default_rng(0)
    for seed, chance in ((6, False), (7, True)):
        problem = random_problem(seed, chance)
        model = TimeExpandedModel(problem)
        y = rng.random(model.n_vars)
        paths, j, info = round_solution(problem, model, y, methods=ROUNDINGS, samples=4, seed=1)
        assert evaluate(problem, paths).feasible
        assert j == pytest.approx(evaluate(problem, paths).objective, abs=1e-12)
        assert set(info) == set(ROUNDINGS)


@pytest.mark.solver
@pytest.mark.skipif(not HAS_CASADI, reason="casadi not installed")
def test_bonmin_finds_the_brute_force_optimum() -> None:
    from saropt.solvers.nlp_casadi import CasadiNlpSolver

    problem = tiny_problem(3)
    best = brute_force(problem)
    r = CasadiNlpSolver(minlp=True).solve(problem)
    if "Bonmin" not in r.message:
        pytest.skip(f"Bonmin not usable here: {r.message}")
    assert r.objective == pytest.approx(best, abs=1e-6)
    assert r.bound is not None and r.bound >= best - 1e-9
