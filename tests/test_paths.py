"""The path-set formulation and the "paths" backend against brute force and the evaluator.

Brute force: every simple path of every robot is enumerated here (recursively,
independently of the backend's enumeration), each path's sensing
product and grade come from the evaluator's own functions, every combination of
paths is scored at once from them, and the best few are re-scored by
:func:`~saropt.formulations.evaluator.evaluate` itself.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import simple_paths
from saropt.formulations.evaluator import (
    check_feasible,
    evaluate,
    grade_scale,
    meeting_probabilities,
    predicted_uncertainty,
)
from path_reference import build_path_set
from saropt.errors import InputError
from saropt.formulations.path_claims import claim_rule
from saropt.formulations.path_columns import columns_of
from saropt.formulations.path_master import build_master
from saropt.formulations.path_set import (
    constant_term,
    fixing_threshold,
    joint_value,
    separable_overlap_bounds,
    shared_cells,
)
from saropt.formulations.problem import SupervisorProblem
from saropt.formulations.repair import stay_paths
from saropt.world.sensor import stencil
from saropt.registry import make_solver
from saropt.solvers.base import SolveResult, SolveStatus
from saropt.solvers.paths import PathsSolver, pairs
from saropt.solvers.paths.enumerate import enumerate_paths
from saropt.solvers.paths.fixing import response_bounds
from saropt.solvers.paths.frame import robot_frame
from saropt.solvers.paths.heuristics import coordinate_ascent
from saropt.solvers.paths.master import solve_master

pytestmark = pytest.mark.solver

RADII = (1.5, 2.0, 2.5, 3.0)  # 2.0 and 3.0: cells at exactly the radius get half the weight


# ---------------------------------------------------------------- instances
def tiny(seed: int) -> SupervisorProblem:
    """A seeded tiny problem: 5 x 5 or 6 x 6, 2 or 3 robots, horizon 2-3, none/hard/chance."""
    rng = np.random.default_rng(1000 + seed)
    size = 5 + seed % 2
    n = 2 if seed % 4 < 3 else 3
    h = (2, 3)[seed % 3 == 0] if n == 2 else 2
    excl = ("hard", "chance", "none")[seed % 3]
    obstacles = rng.random((size, size)) < 0.12
    free = np.argwhere(~obstacles)
    starts = free[rng.choice(len(free), n, replace=False)]
    near = free[np.abs(free[:, None, :] - starts[None]).max(axis=2).min(axis=1) <= 2]
    nv = 0 if excl == "none" else int(rng.integers(1, 4))
    victims = near[rng.choice(len(near), min(nv, len(near)), replace=False)] if nv else \
        np.zeros((0, 2), int)
    nv = len(victims)
    prio = rng.uniform(0, 100, (n, size, size))
    if nv:
        prio[:, victims[:, 0], victims[:, 1]] = 100.0  # every robot wants the victims
    return SupervisorProblem(
        starts=starts, radius=np.array([RADII[(seed + k) % 4] for k in range(n)]),
        eta=rng.uniform(0.1, 0.6, n), priority=prio, z=rng.uniform(0.05, 1.0, (size, size)),
        obstacles=obstacles, victim_pos=victims, victim_age=rng.integers(0, 3, nv),
        victim_health=rng.uniform(10, 100, nv), horizon=h,
        chance_epsilon=float(rng.uniform(0.05, 0.3)) if excl == "chance" else None,
        normalise=seed % 7 != 5)


INSTANCES = list(range(48))


def solve(problem: SupervisorProblem, options: dict | None = None, **kw) -> SolveResult:
    """The ``paths`` backend on ``problem`` from the stay paths."""
    return make_solver("paths", options).solve(problem, None, **kw)


def proved(res: SolveResult) -> bool:
    return res.status is SolveStatus.OPTIMAL


def _pieces(problem: SupervisorProblem, robot: int, paths: list[np.ndarray]):
    """Per path: grade, sensing product over the grid, claim bits -- from the evaluator."""
    stay = stay_paths(problem)
    grades, factors, claims = [], [], []
    for p in paths:
        trial = list(stay)
        trial[robot] = p
        grades.append(evaluate(problem, trial, check=False).grades[robot])
        factors.append((predicted_uncertainty(problem, trial) / problem.z).ravel())
        if problem.n_victims == 0:
            claims.append(np.zeros(0, dtype=bool))
        elif problem.chance_epsilon is None:
            claims.append(np.array([(p[1:] == v).all(axis=1).any() for v in problem.victim_pos]))
        else:
            claims.append(meeting_probabilities(problem, trial)[robot]
                          > problem.chance_epsilon + 1e-9)
    return np.array(grades), np.array(factors), np.array(claims).reshape(len(paths), -1)


def brute_force(problem: SupervisorProblem) -> tuple[float, tuple[np.ndarray, ...]]:
    """The optimum over all feasible combinations, re-scored by the evaluator."""
    n = problem.n_robots
    per = [simple_paths(problem, i) for i in range(n)]
    pieces = [_pieces(problem, i, per[i]) for i in range(n)]
    z = problem.z.ravel()
    gw = problem.w1 / grade_scale(problem)
    const = constant_term(problem)
    g0, f0, c0 = pieces[0]
    g1, f1, c1 = pieces[1]
    scored = []
    rest = [()] if n == 2 else [(k,) for k in range(len(per[2]))]
    for tail in rest:
        zz = z if not tail else z * pieces[2][1][tail[0]]
        zpred = (f0 * zz) @ f1.T
        grade = g0[:, None] + g1[None, :] + (pieces[2][0][tail[0]] if tail else 0.0)
        j = const + gw * grade + problem.w2 * (z.sum() - zpred)
        ok = ~(c0[:, None, :] & c1[None, :, :]).any(axis=2)
        if tail:
            c2 = pieces[2][2][tail[0]]
            ok &= ~(c0 & c2).any(axis=1)[:, None] & ~(c1 & c2).any(axis=1)[None, :]
        j = np.where(ok, j, -np.inf)
        k = np.argmax(j)
        a, b = np.unravel_index(k, j.shape)
        scored.append((float(j[a, b]), (a, b) + tail))
    scored.sort(key=lambda s: -s[0])
    best_j, best = -np.inf, None
    for _, idx in scored[:3]:
        paths = tuple(per[i][k] for i, k in enumerate(idx))
        ev = evaluate(problem, paths)
        assert ev.feasible
        if ev.objective > best_j:
            best_j, best = ev.objective, paths
    assert abs(best_j - scored[0][0]) <= 1e-9
    return best_j, best


_BRUTE: dict[int, tuple[float, tuple]] = {}


def brute(seed: int):
    if seed not in _BRUTE:
        _BRUTE[seed] = brute_force(tiny(seed))
    return _BRUTE[seed]


# ---------------------------------------------------------------- backend vs brute force
def test_instances_cover_the_requested_kinds() -> None:
    kinds = {(tiny(s).shape[0], tiny(s).n_robots, tiny(s).horizon,
              "chance" if tiny(s).chance_epsilon is not None else
              ("hard" if tiny(s).n_victims else "none")) for s in INSTANCES}
    assert {k[0] for k in kinds} == {5, 6} and {k[1] for k in kinds} == {2, 3}
    assert {k[2] for k in kinds} == {2, 3} and {k[3] for k in kinds} == {"none", "hard", "chance"}
    assert any(k[1] == 3 and k[3] == "hard" for k in kinds)
    assert any(k[1] == 3 and k[3] == "chance" for k in kinds)
    # radii 2 and 3 have cells exactly on the rim, at half weight (eq. 3 with sign(0) = 0)
    for r in (2.0, 3.0):
        st = stencil(r, 0.5)
        rim = st.r == r
        assert rim.any()
        np.testing.assert_allclose(st.sigma[rim], 1 - 0.5 * np.exp(-r) / 2)


@pytest.mark.parametrize("seed", INSTANCES)
def test_backend_optimum_equals_brute_force(seed: int) -> None:
    problem = tiny(seed)
    best, _ = brute(seed)
    res = make_solver("paths").solve(problem, None)
    assert res.status is SolveStatus.OPTIMAL, res.message
    assert check_feasible(problem, res.paths) == ()
    assert res.objective == evaluate(problem, res.paths).objective
    assert res.objective == pytest.approx(best, abs=1e-7)
    assert res.bound >= best - 1e-9
    assert res.gap <= 1e-6


@pytest.mark.parametrize("seed", [3, 7, 11, 15, 19])
def test_scip_master_agrees(seed: int) -> None:
    problem = tiny(seed)
    assert problem.n_robots == 3
    best, _ = brute(seed)
    out = solve(problem, {"advanced": {"master": "scip"}})
    assert proved(out)
    assert out.objective == pytest.approx(best, abs=1e-7)
    assert out.bound >= best - 1e-9


@pytest.mark.parametrize("seed", [0, 1, 2, 4, 5, 6])
def test_master_on_two_robots_equals_brute_force(seed: int) -> None:
    """The master program (not only the pair search) solves two-robot groups exactly."""
    problem = tiny(seed)
    best, _ = brute(seed)
    ps = build_path_set(problem)
    model = build_master(range(problem.n_robots), ps.robots, problem.w2)
    stay = model.flat_choice([int(np.flatnonzero(r.length == 1)[0]) for r in ps.robots])
    out = solve_master(model, stay, model.exact_value(stay))
    assert out.finished
    value = max(out.value, model.exact_value(stay))
    assert ps.constant + value == pytest.approx(best, abs=1e-7)
    assert ps.constant + out.bound >= best - 1e-7


@pytest.mark.parametrize("seed", [0, 3, 8, 13])
def test_small_budget_keeps_a_valid_bound(seed: int) -> None:
    problem = tiny(seed)
    best, _ = brute(seed)
    out = solve(problem, {"advanced": {"max_pairs": 1, "max_master_nodes": 1, "max_rounds": 1,
                                       "pool": 1}})
    assert check_feasible(problem, out.paths) == ()
    assert out.bound >= best - 1e-9
    assert out.objective <= best + 1e-9


# ---------------------------------------------------------------- formulation vs evaluator
@pytest.mark.parametrize("seed", INSTANCES[::3])
def test_j_from_pieces_equals_the_evaluator(seed: int) -> None:
    problem = tiny(seed)
    ps = build_path_set(problem)
    rng = np.random.default_rng(seed)
    for _ in range(60):
        choice = [int(rng.integers(len(r))) for r in ps.robots]
        paths = ps.paths(choice)
        ev = evaluate(problem, paths)
        assert ps.objective(choice) == pytest.approx(ev.objective, abs=1e-9)
        assert ps.objective_from_values(choice) == pytest.approx(ev.objective, abs=1e-9)
        assert ps.feasible(choice) == ev.feasible
        for i, r in enumerate(ps.robots):
            alone = list(stay_paths(problem))
            alone[i] = paths[i]
            solo = evaluate(problem, alone, check=False).objective
            base = evaluate(problem, stay_paths(problem), check=False).objective
            stay_value = ps.robots[i].frame.grade_weight * evaluate(
                problem, stay_paths(problem), check=False).grades[i]
            # a_i(P): J with robot i on P and the others staying, minus the others' stay grades
            assert r.value[choice[i]] == pytest.approx(solo - base + stay_value, abs=1e-9)


@pytest.mark.parametrize("seed", INSTANCES[::4])
def test_enumeration_keeps_the_best_order_of_every_cell_set(seed: int) -> None:
    problem = tiny(seed)
    rule = claim_rule(problem)
    for i in range(problem.n_robots):
        brute_paths = simple_paths(problem, i)
        grades, _, claims = _pieces(problem, i, brute_paths)
        rel = claims[:, rule.victims] if len(rule.victims) else claims[:, :0]
        key_best: dict = {}
        for p, g, c in zip(brute_paths, grades, rel):
            key = (frozenset(map(tuple, p)), tuple(c) if rule.chance else ())
            key_best[key] = max(key_best.get(key, -np.inf), g)
        got = enumerate_paths(problem, i)
        assert len(got) == len(key_best)
        for k in range(len(got)):
            p = got.path(k)
            c = tuple(_pieces(problem, i, [p])[2][0][rule.victims]) if rule.chance else ()
            assert got.grade[k] == pytest.approx(key_best[(frozenset(map(tuple, p)), c)],
                                                 abs=1e-9)
        plain = enumerate_paths(problem, i, dominance=False)
        np.testing.assert_allclose(np.sort(plain.value), np.sort(got.value), atol=1e-12)


@pytest.mark.parametrize("seed", INSTANCES[::5])
def test_threshold_and_top_k_lose_nothing_above_them(seed: int) -> None:
    problem = tiny(seed)
    for i in range(problem.n_robots):
        full = enumerate_paths(problem, i)
        for q in (0.0, 0.5, 0.9):
            thr = float(np.quantile(full.value, q))
            part = enumerate_paths(problem, i, threshold=thr)
            assert part.complete
            np.testing.assert_allclose(part.value, full.value[full.value >= thr], atol=1e-12)
        for k in (1, 5):
            top = enumerate_paths(problem, i, keep_top=k)
            np.testing.assert_allclose(top.value[:k], full.value[:k], atol=1e-12)
        beam = enumerate_paths(problem, i, beam=2)  # complete only when the beam cut nothing
        assert len(beam) <= len(full) and beam.complete == (len(beam) == len(full))


@pytest.mark.parametrize("seed", INSTANCES[::3])
def test_fixing_test_never_drops_an_optimal_column(seed: int) -> None:
    problem = tiny(seed)
    best, paths = brute(seed)
    ps = build_path_set(problem)
    bounds = ps.value_bounds()
    for i, r in enumerate(ps.robots):
        col = columns_of(r.frame, [paths[i]])
        # the optimum's path, and the representative of its cell set, pass the test
        for incumbent in (best, best - 0.1):
            thr = fixing_threshold(bounds, i, incumbent, ps.constant)
            assert col.value[0] >= thr
        keep = ps.fixing_keep(best)[i]
        cells = {frozenset(map(tuple, r.path(k))) for k in keep}
        assert frozenset(map(tuple, paths[i])) in cells


@pytest.mark.parametrize("seed", INSTANCES[::6])
def test_response_bound_bounds_every_best_response(seed: int) -> None:
    problem = tiny(seed)
    ps = build_path_set(problem)
    a, b = ps.robots[0], ps.robots[1]
    resp = response_bounds(a, b.frame)
    for p in range(0, len(a), max(1, len(a) // 25)):
        best = max(joint_value(problem, [a, b], [p, q]) for q in range(len(b))) - a.value[p]
        assert resp[p] >= best - 1e-12


@pytest.mark.parametrize("seed", INSTANCES[::6])
def test_master_model_over_estimates_and_is_exact_at_its_tangents(seed: int) -> None:
    problem = tiny(seed)
    ps = build_path_set(problem)
    model = build_master(range(problem.n_robots), ps.robots, problem.w2)
    rng = np.random.default_rng(seed)
    cells = np.arange(model.n_cells)
    a, lo, up = model.base_rows()
    for _ in range(40):
        choice = [int(rng.integers(len(r))) for r in ps.robots]
        flat = model.flat_choice(choice)
        exact = model.exact_value(flat)
        assert ps.constant + exact == pytest.approx(ps.objective(choice), abs=1e-9)
        zero = (cells, np.zeros(model.n_cells))
        assert model.model_value(flat, zero) >= exact - 1e-12
        at = (cells, model.log_sums(flat))
        assert model.model_value(flat, at) == pytest.approx(exact, abs=1e-12)
        x = model.point(flat)
        act = a @ x
        rows_ok = np.all(act >= lo - 1e-9) and np.all(act <= up + 1e-9)
        assert rows_ok == ps.feasible(choice)
        ta, tlo, tup = model.tangent_rows(*at)
        assert np.all(ta @ x <= tup + 1e-9)


# ---------------------------------------------------------------- contract
def test_a_wrong_bound_is_an_error(monkeypatch) -> None:
    """A formulation that under-counts J (here: a wrong constant) must not pass as a proof."""
    import saropt.solvers.paths.search as mod

    problem = tiny(1)
    monkeypatch.setattr(mod, "constant_term", lambda p: -1.0)
    res = PathsSolver().solve(problem, None)
    assert res.status is SolveStatus.FAILED and "InvalidBound" in res.message


def test_unknown_or_invalid_option_is_named() -> None:
    with pytest.raises(InputError, match="max_pair"):
        PathsSolver(max_pair=3)
    with pytest.raises(InputError, match=r"advanced\.max_pair: unknown option .*`max_pairs`"):
        PathsSolver(advanced={"max_pair": 3})
    with pytest.raises(InputError, match="gap_tol"):
        PathsSolver(gap_tol=-1)
    with pytest.raises(InputError, match=r"advanced\.master"):
        PathsSolver(advanced={"master": "cplex"})


def test_work_budget_is_shared_out_by_the_rule_and_presets_keep_their_budgets() -> None:
    b = PathsSolver(work=1000).options.stage_budgets()
    assert (b.prefixes, b.pairs, b.response_pairs, b.response_bounds, b.master_nodes) == \
        (200, 1000, 200, 10, 2)
    mine = PathsSolver(work=1000, advanced={"max_pairs": 7}).options.stage_budgets()
    assert mine.pairs == 7 and mine.prefixes == 200
    small = PathsSolver(budget="small", advanced={"pool": 3}).options
    assert small.advanced.pool == 3 and small.advanced.max_rounds == 10  # merged with the preset
    sb = small.stage_budgets()
    assert (sb.prefixes, sb.pairs, sb.response_pairs, sb.response_bounds, sb.master_nodes) == \
        (2_000_000, 2_000_000, 1_000_000, 500_000, 20_000)
    lb = PathsSolver(budget="large").options.stage_budgets()
    assert (lb.prefixes, lb.pairs, lb.response_pairs, lb.response_bounds, lb.master_nodes) == \
        (200_000_000, 1_000_000_000, 200_000_000, 20_000_000, 2_000_000)


def test_a_highs_rejection_is_a_declared_failure(monkeypatch) -> None:
    """HiGHS refusing the master program makes the solve FAILED (the local paths stay)."""
    import highspy
    import saropt.solvers.paths.master as master

    real = master.new_highs

    class Rejecting:
        def __init__(self, h) -> None:
            self._h = h

        def __getattr__(self, key):
            return getattr(self._h, key)

        def passModel(self, *args):
            return highspy.HighsStatus.kError

    three = [s for s in INSTANCES if tiny(s).n_robots == 3]
    hit = [s for s in three if any(str(g.get("method", "")).startswith("master")
                                    for g in solve(tiny(s)).info["groups"])]
    assert hit
    monkeypatch.setattr(master, "new_highs", lambda verbose: Rejecting(real(verbose)))
    res = solve(tiny(hit[0]))
    assert res.status is SolveStatus.FAILED and res.info["error"] == "HighsFailure"


def test_same_problem_same_answer() -> None:
    problem = tiny(3)
    runs = [solve(problem) for _ in range(2)]
    assert runs[0].objective == runs[1].objective and runs[0].bound == runs[1].bound
    assert all(np.array_equal(p, q) for p, q in zip(runs[0].paths, runs[1].paths))
    assert runs[0].info["work"] == runs[1].info["work"]


def test_time_limit_option_stops_work() -> None:
    problem = tiny(0)
    out = solve(problem, {"time_limit_s": 1e-9})
    assert out.status in (SolveStatus.TIME_LIMIT, SolveStatus.OPTIMAL)
    assert check_feasible(problem, out.paths) == ()
    assert out.bound >= brute(0)[0] - 1e-9


def test_trace_is_anytime_and_bounds_never_cross() -> None:
    problem = tiny(6)
    seen = []
    out = solve(problem, progress=seen.append)
    assert seen == out.info["trace"] and len(seen) >= 3
    works = [t["work"] for t in seen]
    assert works == sorted(works)
    for t in seen:
        assert t["bound"] >= t["value"] - 1e-9
        assert t["bound"] >= brute(6)[0] - 1e-9


def test_warm_start_is_kept_when_it_is_the_optimum() -> None:
    best, paths = brute(2)
    res = make_solver("paths").solve(tiny(2), paths)
    assert res.objective >= best - 1e-12


def test_coordinate_ascent_never_worsens() -> None:
    problem = tiny(7)
    ps = build_path_set(problem)
    rng = np.random.default_rng(0)
    for _ in range(10):
        start = [int(rng.integers(len(r))) for r in ps.robots]
        if not ps.feasible(start):
            continue
        end = coordinate_ascent(problem, ps.robots, start)
        assert ps.feasible(end)
        assert ps.objective(end) >= ps.objective(start) - 1e-12


def test_far_apart_robots_split_into_groups() -> None:
    problem = tiny(4)
    far = dataclasses.replace(
        problem, z=np.pad(problem.z, ((0, 14), (0, 0)), constant_values=0.5),
        obstacles=np.pad(problem.obstacles, ((0, 14), (0, 0))),
        priority=np.pad(problem.priority, ((0, 0), (0, 14), (0, 0)), constant_values=50.0),
        starts=np.array([problem.starts[0], [18, 2]]), victim_pos=np.zeros((0, 2), int),
        victim_age=np.zeros(0, int), victim_health=np.zeros(0), chance_epsilon=None)
    out = solve(far)
    assert [g["method"] for g in out.info["groups"]] == ["single", "single"]
    assert proved(out)
    frames = [robot_frame(far, i) for i in range(2)]
    tops = [enumerate_paths(far, i, frame=frames[i]).best_value for i in range(2)]
    assert out.objective == pytest.approx(constant_term(far) + sum(tops), abs=1e-9)


@pytest.mark.parametrize("seed", INSTANCES[::6])
def test_separable_overlap_bound_bounds_every_pair(seed: int) -> None:
    """v(P, Q) <= (a_1(P) - c_1(P)) + (a_2(Q) - c_2(Q)) + c_0 for every pair (claims ignored)."""
    problem = tiny(seed)
    ps = build_path_set(problem)
    a, b = ps.robots[0], ps.robots[1]
    wa, wb, zq = shared_cells(a.frame, b.frame)
    g1 = a.footprints(np.arange(len(a)), wa)
    g2 = b.footprints(np.arange(len(b)), wb) * (problem.w2 * zq)
    c1, c2, c0 = separable_overlap_bounds(g1, g2)
    np.testing.assert_array_less(c1[:, None] + c2[None, :] - c0, g1 @ g2.T + 1e-12)
    for p in range(0, len(a), max(1, len(a) // 12)):
        for q in range(0, len(b), max(1, len(b) // 12)):
            v = joint_value(problem, [a, b], [p, q]) - ps.constant
            assert v <= a.value[p] - c1[p] + b.value[q] - c2[q] + c0 + 1e-12


@pytest.mark.parametrize("seed", [s for s in INSTANCES if tiny(s).n_robots == 2][:12])
def test_pair_search_on_separable_bands_equals_brute_force(seed: int, monkeypatch) -> None:
    """The bands over the separable bound (forced on, the prefix-group bound off: every
    path kept) reach the brute-force optimum."""
    monkeypatch.setattr(pairs, "SEPARATE_MIN_PAIRS", -1)
    monkeypatch.setattr(pairs, "prefix_group_bounds",
                        lambda first, second, r1, r2, beat, *_: (np.arange(len(first)),
                                                             np.arange(len(second)), -np.inf, 0))
    used = []
    monkeypatch.setattr(pairs, "separable_overlap_bounds",
                        lambda g1, g2: used.append(1) or separable_overlap_bounds(g1, g2))
    problem = tiny(seed)
    best, _ = brute(seed)
    out = solve(problem)
    ps = build_path_set(problem)
    assert used or not len(shared_cells(ps.robots[0].frame, ps.robots[1].frame)[0]) or \
        out.info["groups"][0].get("method") != "pairs"
    assert proved(out)
    assert out.objective == pytest.approx(best, abs=1e-7)
    assert out.bound >= best - 1e-9


def long_horizon(seed: int, excl: str) -> SupervisorProblem:
    """A 6 x 6 two-robot problem at horizon 4 (brute force still fits), two robots close
    together so that their footprints overlap; ``excl`` "hard" or "chance"."""
    base = tiny(4 * seed + 1)  # (an index with two robots)
    rng = np.random.default_rng(77 + seed)
    size = 6
    obstacles = rng.random((size, size)) < 0.08
    free = np.argwhere(~obstacles)
    starts = free[rng.choice(len(free), 2, replace=False)]
    victims = free[rng.choice(len(free), 2, replace=False)]
    prio = rng.uniform(0, 100, (2, size, size))
    prio[:, victims[:, 0], victims[:, 1]] = 100.0
    return dataclasses.replace(
        base, starts=starts, radius=np.array([2.0, 2.5]), eta=np.array([0.3, 0.5]),
        priority=prio, z=rng.uniform(0.05, 1.0, (size, size)), obstacles=obstacles,
        victim_pos=victims, victim_age=np.array([0, 1]), victim_health=np.array([40.0, 80.0]),
        horizon=4, chance_epsilon=0.15 if excl == "chance" else None, normalise=True)


@pytest.mark.parametrize("excl", ["hard", "chance"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pair_search_with_prefix_group_bound_equals_brute_force(seed: int, excl: str,
                                                                 monkeypatch) -> None:
    """Horizon 4: with the prefix-group bound forced on (the first bands stop at once), the
    pair search reaches the brute-force optimum and its bound is not below it."""
    monkeypatch.setattr(pairs, "SEPARATE_MIN_PAIRS", -1)
    seen = []
    orig = pairs.prefix_group_bounds
    monkeypatch.setattr(pairs, "prefix_group_bounds",
                        lambda *a: seen.append(orig(*a)) or seen[-1])
    problem = long_horizon(seed, excl)
    best, _ = brute_force(problem)
    out = solve(problem, {"gap_tol": 1e-9})
    assert proved(out)
    assert out.objective == pytest.approx(best, abs=1e-7)
    assert out.bound >= best - 1e-9
    if out.info["groups"][0].get("method") == "pairs":
        assert seen


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_prefix_group_bound_bounds_every_pair_it_drops(seed: int) -> None:
    """Every pair with a path the prefix-group bound drops is worth at most the bound it
    reports (claims ignored), for a value to beat between the best pair and max a_1 + a_2."""
    problem = long_horizon(seed, "hard")
    ps = build_path_set(problem)
    a, b = ps.robots[0], ps.robots[1]
    wa, wb, zq = shared_cells(a.frame, b.frame)
    g1 = a.footprints(np.arange(len(a)), wa)
    g2 = b.footprints(np.arange(len(b)), wb) * (problem.w2 * zq)
    v = a.value[:, None] + b.value[None, :] - g1 @ g2.T
    for beat in np.linspace(v.max() - 0.05 * abs(v.max()), a.value[0] + b.value[0], 4):
        k1, k2, dropped, work = pairs.prefix_group_bounds(a, b, lambda i: g1[i],
                                                          lambda i: g2[i], float(beat))
        out = np.ones(v.shape, dtype=bool)
        out[np.ix_(k1, k2)] = False
        assert work > 0
        if out.any():
            assert v[out].max() <= dropped + 1e-12
            assert dropped <= beat
        assert np.all(np.diff(k1) > 0) and np.all(np.diff(k2) > 0)
    # a value to beat below the best pair keeps that pair
    k1, k2, _, _ = pairs.prefix_group_bounds(a, b, lambda i: g1[i], lambda i: g2[i],
                                             float(v.max()) - 1e-6)
    p, q = np.unravel_index(np.argmax(v), v.shape)
    assert p in k1 and q in k2


@pytest.mark.parametrize("seed", INSTANCES[::5])
def test_response_bound_budget_spent_keeps_the_optimum(seed: int) -> None:
    """With no response bounds allowed the fixing test falls back to max a_j: more columns,
    the same optimum, a valid bound, and no response bound counted."""
    problem = tiny(seed)
    best, _ = brute(seed)
    out = solve(problem, {"advanced": {"max_response_bounds": 0}})
    assert out.info["work"]["response_bounds"] == 0
    assert proved(out) and out.objective == pytest.approx(best, abs=1e-7)
    assert out.bound >= best - 1e-9
    full = solve(problem)
    assert full.objective == pytest.approx(best, abs=1e-7)
    for weak, strong in zip(out.info["groups"], full.info["groups"]):
        assert sum(weak.get("columns", [])) >= sum(strong.get("columns", []))


@pytest.mark.parametrize("budget", [300, 3_000, 30_000])
def test_pair_search_with_prefix_group_bound_keeps_its_pair_budget(budget: int,
                                                                  monkeypatch) -> None:
    """The prefix-group bound and its probe count their work as pairs and stay within the
    pair budget; the bound stays valid whatever the budget stopped."""
    monkeypatch.setattr(pairs, "SEPARATE_MIN_PAIRS", 64)
    problem = long_horizon(0, "hard")
    best, _ = brute_force(problem)
    out = solve(problem, {"gap_tol": 1e-9, "advanced": {"max_pairs": budget}})
    group = out.info["groups"][0]
    assert group["method"] == "pairs"
    assert group["pairs"] <= budget + 1
    assert out.bound >= best - 1e-9
    assert out.objective <= best + 1e-9
