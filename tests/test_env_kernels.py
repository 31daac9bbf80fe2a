"""EnvConfig(kernels="numba"): the compiled step gives the numpy step's numbers, bit for bit.

Seeded random-action rollouts of two environments, one with the numpy code (the
reference that defines the behaviour) and one with the kernels, compared after every
step: observations, rewards, terminations, truncations, infos and the whole world
(maps, victim maps, victims' cells and health, detections, the walk's generator).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")
pytest.importorskip("numba", reason="EnvConfig(kernels='numba') needs numba (the fast extra)")

from saropt.env import EnvConfig, RewardConfig, SarBatchedParallelEnv, SarParallelEnv  # noqa: E402
from saropt.env import kernels  # noqa: E402
from saropt.world.scenario import load_scenario, parse_scenario  # noqa: E402
from conftest import small_scenario  # noqa: E402

PEERS = Path(__file__).resolve().parents[1] / "benchmarks" / "scenarios" / "peers_32x32.yaml"


def lone_walkers() -> dict:
    """One robot on 9 x 7 among 6 victims that move often and decay fast (health runs
    out, victims die, the robot meets them)."""
    return small_scenario(
        seed=3, steps=120, grid={"width": 9, "height": 7},
        obstacles={"random_count": 6}, initial_certainty={"default": 0.2},
        victims={"stay_probability": 0.2, "random_count": 6, "random_health": [5, 60],
                 "health_model": {"alpha": 2.0, "beta": 0.02, "gamma": 1.5, "critical": 40}},
        robots=[{"start": [0, 0], "perception_radius": 2.5, "eta": 0.2}])


def crowded(freeze: bool) -> dict:
    """Three robots on 10 x 8 among 12 walking victims, health frozen on detection or not."""
    return small_scenario(
        seed=11, steps=150, grid={"width": 10, "height": 8},
        obstacles={"random_count": 10},
        victims={"stay_probability": 0.3, "random_count": 12, "random_health": [10, 90],
                 "health_freezes_on_detection": freeze},
        robots=[{"start": [0, 0], "perception_radius": 3, "eta": 0.1},
                {"start": [9, 7], "perception_radius": 2, "eta": 0.5},
                {"start": [5, 4], "perception_radius": 1.5, "eta": 0.3}])


def world(env: SarParallelEnv) -> dict:
    """Everything the world's state is made of, as plain values and arrays."""
    sim = env.core.sim
    know = sim.knowledge
    return {"step": sim.step_count, "cells": sim.cells, "global_z": know.global_z,
            "local_z": know.local_z, "occupancy": know.occupancy, "known": know.local_known,
            "seen_cell": know.seen_cell, "seen_health": know.seen_health,
            "seen_step": know.seen_step, "visited": know.visited_mask,
            "victims": sim.victim_positions, "health": sim.victim_health,
            "found": sorted(sim.found), "detections": list(sim.detections),
            "rng": sim.walk_rng.bit_generator.state, "visited_sets": know.visited}


def assert_same(a, b, where: str) -> None:
    """``a`` and ``b`` equal bit for bit (arrays: same dtype, shape and values)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for key in a:
            assert_same(a[key], b[key], f"{where}/{key}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape, where
        assert np.array_equal(a, b) and a.tobytes() == b.tobytes(), where
    elif isinstance(a, (list, tuple)) and not isinstance(a, type(None)) and any(
            isinstance(x, (dict, list, tuple, np.ndarray)) for x in a):
        assert type(a) is type(b) and len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{k}]")
    else:
        assert a == b, where


def rollout(scenario, steps: int, seed: int, **config) -> int:
    """Step a numpy and a compiled environment with the same random actions for ``steps``
    steps (resetting when an episode ends), comparing everything; returns the episodes."""
    ref = SarParallelEnv(scenario, EnvConfig(**config))
    fast = SarParallelEnv(scenario, EnvConfig(kernels="numba", **config))
    assert fast.core._compiled is not None and ref.core._compiled is None
    out = [ref.reset(seed=seed), fast.reset(seed=seed)]
    assert_same(out[0], out[1], "reset")
    rng = np.random.default_rng(seed)
    episodes = 1
    for k in range(steps):
        actions = {a: int(m) for a, m in zip(ref.possible_agents, rng.integers(0, 9, ref.core.n))}
        out = [ref.step(actions), fast.step(actions)]
        assert_same(out[0], out[1], f"step {k}")
        assert_same(world(ref), world(fast), f"world after step {k}")
        if not ref.agents:
            out = [ref.reset(), fast.reset()]
            assert_same(out[0], out[1], f"reset after step {k}")
            episodes += 1
    return episodes


@pytest.mark.parametrize("radius", [None, 1, 3, 5])
def test_peers_scenario_windows_and_full_maps(radius):
    rollout(load_scenario(PEERS), 300, seed=7, obs_radius=radius)


@pytest.mark.parametrize("radius", [None, 2])
def test_one_robot_dying_victims_and_episode_ends(radius):
    episodes = rollout(parse_scenario(lone_walkers()), 400, seed=1, obs_radius=radius,
                       reward=RewardConfig(victim_bonus=3.0, illegal_move_penalty=0.5))
    assert episodes > 1                          # the rollout crossed resets


@pytest.mark.parametrize("freeze", [True, False])
@pytest.mark.parametrize("config", [
    {"obs_radius": 2, "channels": ("robots", "health", "uncertainty")},
    {"obs_radius": 4, "channels": ("victims", "obstacles"), "terminate_when_all_found": False},
    {"reward": RewardConfig(certainty_scope="team", certainty_weight=0.5)},
    {"channels": ("health", "robots"), "copy_observations": True, "action_mask": False},
])
def test_three_robots_configs(freeze, config):
    rollout(parse_scenario(crowded(freeze)), 250, seed=5, **config)


def test_the_rollouts_detect_and_kill_victims():
    """The scenarios above exercise detections and deaths (so the comparisons cover them)."""
    env = SarParallelEnv(parse_scenario(crowded(True)), EnvConfig(kernels="numba",
                                                                 terminate_when_all_found=False))
    env.reset(seed=5)
    rng = np.random.default_rng(5)
    for _ in range(150):
        env.step({a: int(rng.integers(0, 9)) for a in env.agents})
    sim = env.core.sim
    assert len(sim.detections) > 3 and sim.deceased() > 0


@pytest.mark.parametrize("n", [0, 1, 5, 7, 8, 9, 16, 17, 100, 128, 129, 300, 1000])
def test_pairwise_sum_is_numpys(n):
    rng = np.random.default_rng(n)
    a = rng.random(n + 3) * 10.0 ** rng.integers(-8, 8, n + 3)
    assert kernels.pairwise_sum(a, 3, n) == a[3:].sum()
    if n:
        assert a[3] + kernels.pairwise_sum(a, 4, n - 1) == np.add.reduceat(a[3:], [0])[0]


@pytest.mark.parametrize("model", [(2.0, 0.02, 1.5, 40.0), (0.3, 0.05, 0.7, 55.0)])
def test_health_block_is_the_trajectorys(model):
    """The kernel's block equals HealthTrajectory's, block after block: victims above,
    at, and below h_crit, dying to 0 within a block, dead from the start."""
    from saropt.world.victims import HealthTrajectory
    start = np.array([100.0, 90.5, model[3], model[3] - 1e-9, 41.0, 20.0, 3.0, 0.5, 0.0])
    traj = HealthTrajectory(start, *model, block=16)
    last = start.copy()
    for _ in range(6):
        rows = np.empty((16, len(start)))
        kernels.health_block(last, np.array(model), rows)
        expected = np.array([traj.next() for _ in range(16)])
        assert np.array_equal(rows.view(np.int64), expected.view(np.int64))       # bit for bit
        last = rows[-1].copy()
    assert last[-3:].tolist() == [0.0, 0.0, 0.0]


def batch_state(env) -> dict:
    """The batched worlds' whole state."""
    w = env.core.world
    names = ("cells", "step", "global_z", "local_z", "occupancy", "victim_cells", "health",
             "found", "visited", "known", "seen_cell", "seen_health", "seen_step")
    return {**{k: getattr(w, k) for k in names}, "frozen": w._frozen, "free": w._free,
            "rngs": [r.bit_generator.state for r in w._rngs], "drawn": w._drawn}


def batch_rollout(scenario, worlds: int, steps: int, seed: int, **config) -> None:
    """A numpy and a compiled SarBatchedParallelEnv with the same random moves, compared
    after every step (with autoresets)."""
    ref = SarBatchedParallelEnv(scenario, worlds, EnvConfig(**config))
    fast = SarBatchedParallelEnv(scenario, worlds, EnvConfig(kernels="numba", **config))
    assert fast.core.world.kernels is not None and ref.core.world.kernels is None
    assert_same(ref.reset(seed=seed), fast.reset(seed=seed), "reset")
    rng = np.random.default_rng(seed)
    for k in range(steps):
        moves = rng.integers(0, 9, (worlds, ref.core.n))
        assert_same(ref.step_arrays(moves), fast.step_arrays(moves), f"step {k}")
        assert_same(batch_state(ref), batch_state(fast), f"worlds after step {k}")


@pytest.mark.parametrize("config", [
    {"obs_radius": 5},
    {"obs_radius": 2, "channels": ("health", "robots", "victims"),
     "reward": RewardConfig(certainty_scope="team", victim_bonus=4.0, illegal_move_penalty=0.5)},
    {},
])
def test_batched_env_peers_scenario(config):
    batch_rollout(load_scenario(PEERS), 6, 300, seed=2, **config)


@pytest.mark.parametrize("freeze", [True, False])
def test_batched_env_crowded_and_dying(freeze):
    batch_rollout(parse_scenario(crowded(freeze)), 5, 200, seed=4, obs_radius=3)
    batch_rollout(parse_scenario(lone_walkers()), 4, 300, seed=9, obs_radius=2,
                  max_steps=60)


@pytest.mark.parametrize("radius", [None, 2])
def test_pettingzoo_parallel_api_test_with_the_kernels(radius):
    from pettingzoo.test import parallel_api_test

    config = EnvConfig(obs_radius=radius, kernels="numba")
    parallel_api_test(SarParallelEnv(parse_scenario(small_scenario()), config), num_cycles=60)


@pytest.mark.parametrize("radius,channels", [
    (1, ("uncertainty", "victims", "health", "obstacles", "robots")),
    (3, ("robots", "health", "uncertainty")),
    (5, ("obstacles", "victims")),
    (5, ("uncertainty", "victims", "health", "obstacles", "robots")),
])
def test_windows_kernel_writes_every_entry(radius, channels):
    """The windows kernel gives EgoWindow's windows whatever its output held before (the
    callers pass np.empty): every entry written, on worlds with robots at the borders."""
    from saropt.env.egocentric import EgoWindow
    env = SarParallelEnv(load_scenario(PEERS), EnvConfig(obs_radius=radius))
    env.reset(seed=3)
    ego = EgoWindow(env.core.sim.shape, radius, channels)
    chan = np.array([channels.index(c) if c in channels else -1 for c in
                     ("uncertainty", "victims", "health", "obstacles", "robots")], dtype=np.int64)
    rng = np.random.default_rng(3)
    lx, ly = env.core.sim.shape
    border = 0                                   # steps with a window leaving the grid
    for k in range(120):
        env.step({a: int(rng.integers(0, 9)) for a in env.agents})
        sim, know = env.core.sim, env.core.sim.knowledge
        expected = ego.observe(sim.cells[None], know.local_z.reshape(1, sim.n_robots, -1),
                               know.occupancy.reshape(1, -1), know.local_known[None],
                               know.seen_cell[None], know.seen_health[None], padded=False)[0]
        out = np.full(expected.shape, np.nan, dtype=np.float32)
        kernels.windows(sim.cells, know.local_z.reshape(sim.n_robots, -1),
                        know.occupancy.reshape(-1), know.local_known, know.seen_cell,
                        know.seen_health, chan, radius, lx, ly, out)
        assert out.tobytes() == expected.tobytes(), f"step {k}"
        x, y = sim.cells // ly, sim.cells % ly
        edge = (x < radius) | (x >= lx - radius) | (y < radius) | (y >= ly - radius)
        border += bool(edge.any())
    assert border > 0


def test_walk_draws_is_the_walks():
    """go and q of a block of draws as VictimWalk.step makes them, on random draws and on
    the thresholds themselves (and their neighbours), where searchsorted's side matters."""
    from saropt.world.victims import _THRESHOLDS
    rng = np.random.default_rng(0)
    draws = rng.random((32, 40, 2))
    edges = np.concatenate([_THRESHOLDS, np.nextafter(_THRESHOLDS, 0.0),
                            np.nextafter(_THRESHOLDS, 1.0), [0.0, 0.6, np.nextafter(0.6, 0.0)]])
    draws.reshape(-1, 2)[:len(edges), 1] = edges
    draws.reshape(-1, 2)[:len(edges), 0] = np.resize([0.6, np.nextafter(0.6, 0.0), 0.0], len(edges))
    go, q = np.empty((32, 40), dtype=bool), np.empty((32, 40), dtype=np.int64)
    kernels.walk_draws(draws, 0.6, _THRESHOLDS, go, q)
    assert np.array_equal(go, draws[..., 0] >= 0.6)
    assert np.array_equal(q, _THRESHOLDS.searchsorted(draws[..., 1], "right") * 256)


@pytest.mark.parametrize("others", [None, "selfish"])
def test_gym_env_with_the_kernels(others):
    """SarGymEnv with the kernels (the other robots by a controller reading the compiled
    step's state) follows the numpy one step for step."""
    from saropt.env import SarGymEnv
    scenario = parse_scenario(crowded(True))
    envs = [SarGymEnv(scenario, EnvConfig(obs_radius=3, **extra), robot=1, others=others)
            for extra in ({}, {"kernels": "numba"})]
    assert_same(envs[0].reset(seed=2), envs[1].reset(seed=2), "reset")
    rng = np.random.default_rng(2)
    for k in range(80):
        action = int(rng.integers(0, 9))
        out = [env.step(action) for env in envs]
        assert_same(out[0], out[1], f"step {k}")
        if out[0][2] or out[0][3]:
            assert_same(envs[0].reset(), envs[1].reset(), f"reset after step {k}")


def test_steps_of_the_simulation_between_the_compiled_steps():
    """Steps of the simulation made directly (numpy's step_moves) between the environment's
    compiled steps: the compiled step picks the world up from the simulation's state."""
    scenario = load_scenario(PEERS)
    envs = [SarParallelEnv(scenario, EnvConfig(obs_radius=4, **extra))
            for extra in ({}, {"kernels": "numba"})]
    for env in envs:
        env.reset(seed=4)
    rng = np.random.default_rng(4)
    for k in range(120):
        moves = rng.integers(0, 9, 2).tolist()
        if k % 7 == 3:
            for env in envs:
                env.core.sim.step_moves(moves)
            assert_same(world(envs[0]), world(envs[1]), f"world after direct step {k}")
            continue
        actions = dict(zip(envs[0].possible_agents, moves))
        out = [env.step(actions) for env in envs]
        assert_same(out[0], out[1], f"step {k}")
        assert_same(world(envs[0]), world(envs[1]), f"world after step {k}")


def test_upper_is_searchsorted_right():
    """The branch-free search counts the thresholds <= x as numpy's searchsorted does, for
    every threshold, its neighbours, the ends and random values, on lengths 1 to 30."""
    rng = np.random.default_rng(1)
    for n in range(1, 31):
        th = np.sort(rng.random(n))
        if n > 3:
            th[2] = th[3]                             # a repeated threshold
        xs = np.concatenate([th, np.nextafter(th, 0.0), np.nextafter(th, 1.0), [0.0, 1.0, -1.0],
                             rng.random(50)])
        for x in xs:
            assert kernels.upper(th, x) == np.searchsorted(th, x, side="right"), (n, x)
    assert kernels.upper(np.zeros(0), 0.5) == 0


def test_stencil_rows_are_the_stencils_cells_in_order():
    """The runs along y, expanded, give back every robot's stencil offsets in their order,
    for discs of several radii side by side."""
    from saropt.env.batch import joined_stencils, stencil_rows
    sim = SarParallelEnv(parse_scenario(crowded(True))).core.sim
    offsets, _, starts = joined_stencils(sim)
    rows, row_starts = stencil_rows(offsets, starts)
    for i in range(len(starts) - 1):
        cells = [(dx, dy0 + j) for dx, dy0, n, first in rows[:, row_starts[i]:row_starts[i + 1]].T
                 for j in range(n)]
        firsts = rows[3, row_starts[i]:row_starts[i + 1]]
        assert cells == list(map(tuple, offsets[:, starts[i]:starts[i + 1]].T.tolist()))
        assert firsts[0] == starts[i] and np.all(np.diff(firsts) > 0)
    assert rows.shape[1] < offsets.shape[1]             # runs, not single cells


def test_walk_codes_are_the_walks_go_and_q():
    """The vector envs' walk codes equal VictimWalk's ``go`` and ``q`` for the walk's own
    thresholds: -1 where the first draw is below stay, else searchsorted(..., "right") * 256,
    for every threshold, its neighbours, the ends, the bins' edges and random draws, and
    only in the worlds asked for."""
    from saropt.env import batch_kernels
    from saropt.world.victims import _THRESHOLDS

    rng = np.random.default_rng(5)
    table = batch_kernels.code_table(_THRESHOLDS)
    edges = np.arange(len(table)) / (len(table) - 1)
    second = np.concatenate([_THRESHOLDS, np.nextafter(_THRESHOLDS, 0.0),
                             np.nextafter(_THRESHOLDS, 1.0), edges[:-1],
                             np.nextafter(edges[1:], 0.0),
                             [0.0, np.nextafter(1.0, 0.0)], rng.random(400)])
    n = len(second)
    draws = np.empty((3, 2, n, 2))
    draws[..., 0] = rng.random((3, 2, n))
    draws[..., 1] = second
    codes = np.full((3, 2, n), 7, dtype=np.int32)
    batch_kernels.walk_codes(draws, 0.6, _THRESHOLDS, table, codes, np.array([0, 2]))
    expected = np.where(draws[..., 0] >= 0.6,
                        np.searchsorted(_THRESHOLDS, draws[..., 1], side="right") * 256, -1)
    assert np.array_equal(codes[[0, 2]], expected[[0, 2]])
    assert (codes[1] == 7).all()


@pytest.mark.parametrize("action_mask", [True, False])
def test_vector_env_and_batched_dicts_with_the_kernels(action_mask):
    """SarVectorEnv and the dict API of SarBatchedParallelEnv with the kernels give the
    numpy code's observations, rewards, ends and infos (the action masks the kernels make
    with the step, also of the worlds an autoreset restarts), bit for bit."""
    from saropt.env import SarVectorEnv

    scenario = load_scenario(PEERS)
    config = {"obs_radius": 4, "max_steps": 9, "action_mask": action_mask}
    for make in (SarVectorEnv, SarBatchedParallelEnv):
        ref = make(scenario, 5, EnvConfig(**config))
        fast = make(scenario, 5, EnvConfig(kernels="numba", **config))
        assert_same(ref.reset(seed=6), fast.reset(seed=6), "reset")
        rng = np.random.default_rng(6)
        for k in range(30):                             # three episodes, two autoresets
            if make is SarVectorEnv:
                actions = rng.integers(0, 9, ref.num_envs)
            else:
                actions = {a: rng.integers(0, 9, 5) for a in ref.possible_agents}
            assert_same(ref.step(actions), fast.step(actions), f"{make.__name__} step {k}")
        assert_same(ref.core.action_masks(), fast.core.action_masks(), "masks again")
