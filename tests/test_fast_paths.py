"""The stepper's fast paths against their plain references: the same numbers, bit for bit.

- :class:`saropt.world.victims.VictimWalk` against :func:`walk_step` (and the
  one-victim-at-a-time walk of test_stepper);
- :meth:`Knowledge.scan` / :meth:`Knowledge.perceive_cells` against
  :meth:`Knowledge.scan_reference` / :meth:`Knowledge.perceive`, through
  ``Simulation(reference=True)``;
- the environment's observation buffer against :meth:`EnvCore.observe_reference`.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import small_scenario
from hypothesis import given, settings
from hypothesis import strategies as st
from test_stepper import crowded_walk, reference_walk

from saropt.simulation import Simulation
from saropt.world import victims as victims_module
from saropt.world.maps import Knowledge
from saropt.world.scenario import default_scenario, parse_scenario
from saropt.world.sensor import Sensor
from saropt.world.victims import (HealthTrajectory, VictimWalk, health_step, neighbour_table,
                                  walk_step)

BLOCK = 4


# ------------------------------------------------------------------ the walk
class ShortRanksWalk(VictimWalk):
    """A walk whose conflict marks start again after every few rounds."""

    _ROUNDS = 1


@pytest.mark.parametrize("walk_class", [VictimWalk, ShortRanksWalk])
@settings(max_examples=80, deadline=None)
@given(st.integers(3, 9), st.integers(3, 9), st.integers(0, 10_000), st.floats(0, 1),
       st.integers(1, 40))
def test_victim_walk_equals_walk_step_on_crowded_grids(walk_class, lx, ly, seed, stay, n_vic):
    obstacles, pos, alive = crowded_walk(lx, ly, seed, n_vic)
    a, b, c = (np.random.default_rng(seed + 1) for _ in range(3))
    walk = walk_class(obstacles, pos, stay, c, block=BLOCK)
    table = neighbour_table(obstacles)
    p_ref, p_one = pos, pos
    for k in range(2 * BLOCK):   # victims block each other: the walk needs several rounds
        if k in (BLOCK // 2 + 1, BLOCK, BLOCK + 3):
            alive = ~alive       # the living change (as when health reaches 0), mid-block too
        p_ref = reference_walk(p_ref, alive, obstacles, stay, a)
        p_one = walk_step(p_one, alive, obstacles, stay, b, table)
        walk.step(alive)
        assert (walk.positions == p_ref).all() and (p_one == p_ref).all()
    # whole blocks drawn: the generators are where one draw per step leaves them
    assert a.random() == b.random() == c.random()


def test_victim_walk_without_victims_draws_nothing():
    rng = np.random.default_rng(0)
    walk = VictimWalk(np.zeros((4, 4), dtype=bool), np.zeros((0, 2), dtype=int), 0.5, rng)
    walk.step(np.zeros(0, dtype=bool))
    assert walk.positions.shape == (0, 2)
    assert rng.random() == np.random.default_rng(0).random()


def test_draw_intervals_give_int_w_times_n():
    """The walk's table lookup by interval of w equals min(int(w * n), n - 1), also one
    double either side of every threshold."""
    thresholds = victims_module._THRESHOLDS
    ws = [0.0, float(np.nextafter(1.0, 0.0))]
    for t in thresholds.tolist():
        ws += [float(np.nextafter(t, 0.0)), t, float(np.nextafter(t, 1.0))]
    ws += np.random.default_rng(0).random(2000).tolist()
    q = thresholds.searchsorted(np.array(ws), "right")
    for pattern in (1, 3, 7, 0b10110, 0b111011, 0b1111111, 0xFF, 0b10000001):
        cols = [j for j in range(8) if pattern >> j & 1]
        n = len(cols)
        expect = [cols[min(int(w * n), n - 1)] for w in ws]
        assert victims_module._PICK[pattern, q].tolist() == expect
    assert (victims_module._PICK[0] == 8).all()      # no free neighbour: stay


# ------------------------------------------------------------------ the health
@settings(max_examples=150, deadline=None)
@given(st.lists(st.one_of(st.floats(0, 100), st.sampled_from([0.0, 30.0, 0.25, 100.0])),
                max_size=12),
       st.floats(0.01, 40), st.floats(0.001, 0.5), st.floats(0.01, 5), st.floats(0.5, 99),
       st.integers(1, 7))
def test_health_trajectory_equals_health_step_each_step(health, alpha, beta, gamma, critical,
                                                        block):
    h = np.array(health, dtype=float)
    track = HealthTrajectory(h, alpha, beta, gamma, critical, block=block)
    for _ in range(3 * block + 40):
        h = health_step(h, alpha, beta, gamma, critical)
        assert track.next().tobytes() == h.tobytes()


# ------------------------------------------------------------------ the stepper
def _state(sim: Simulation) -> dict:
    know = sim.knowledge
    return {"positions": sim.positions, "victims": sim.victim_positions,
            "health": sim.victim_health, "global_z": know.global_z, "local_z": know.local_z,
            "occupancy": know.occupancy, "local_known": know.local_known,
            "seen_cell": know.seen_cell, "seen_pos": know.seen_pos,
            "seen_health": know.seen_health, "seen_step": know.seen_step,
            "visited": know.visited_mask}


def _assert_same(fast: Simulation, ref: Simulation) -> None:
    a, b = _state(fast), _state(ref)
    for name in a:
        assert np.array_equal(a[name], b[name]), name
    assert fast.detections == ref.detections and fast.found == ref.found
    assert fast.knowledge.known_victims() == ref.knowledge.known_victims()


SCENARIOS = {
    "small": lambda: parse_scenario(small_scenario()),
    # robots that start on one cell, overlap, sit in corners, see victims on their cells
    "crowded": lambda: parse_scenario(small_scenario(
        grid={"width": 7, "height": 6}, obstacles={"random_count": 3},
        victims={"random_count": 12, "stay_probability": 0.2},
        robots=[{"start": [0, 0], "perception_radius": 2, "eta": 0.3},
                {"start": [0, 0], "perception_radius": 3.5, "eta": 0.6},
                {"start": [6, 5], "perception_radius": 1.5, "eta": 0.1}])),
    "default": default_scenario,
}


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_fast_stepper_equals_the_reference_stepper(name):
    scn = SCENARIOS[name]()
    fast, ref = Simulation(scn, 3), Simulation(scn, 3, reference=True)
    _assert_same(fast, ref)
    rng = np.random.default_rng(1)
    for episode in range(2):
        for _ in range(60):
            moves = rng.integers(0, 9, fast.n_robots)
            ra, ia = fast.step_moves(moves)
            rb, ib = ref.step_moves(moves)
            assert ra == rb and (ia == ib).all()
            _assert_same(fast, ref)
        fast.reset(10 + episode)
        ref.reset(10 + episode)
        _assert_same(fast, ref)


def test_scan_of_overlapping_fields_multiplies_in_robot_order():
    sensors = (Sensor(2.5, 0.3), Sensor(4.0, 0.7), Sensor(1.0, 0.1))
    z0 = np.random.default_rng(0).random((9, 7))
    obstacles = np.random.default_rng(1).random((9, 7)) < 0.2
    fast, ref = Knowledge(z0, sensors), Knowledge(z0, sensors)
    rng = np.random.default_rng(2)
    for _ in range(30):
        pos = np.column_stack([rng.integers(0, 9, 3), rng.integers(0, 7, 3)])
        pos[2] = pos[0]                                  # two robots on one cell
        fast.scan(pos, obstacles)
        ref.scan_reference(pos, obstacles)
        for name in ("global_z", "local_z", "occupancy"):
            assert np.array_equal(getattr(fast, name), getattr(ref, name)), name
    assert (fast.occupancy <= obstacles).all() and fast.occupancy.any()


def test_scan_gain_is_the_certainty_each_robot_gained():
    sensors = (Sensor(3.0, 0.2), Sensor(2.0, 0.5))
    know = Knowledge(np.full((10, 8), 0.9), sensors)
    obstacles = np.zeros((10, 8), dtype=bool)
    for pos in ([[1, 1], [2, 2]], [[9, 7], [2, 3]], [[2, 3], [2, 3]]):
        before = know.local_z.sum(axis=(1, 2))
        know.scan(np.array(pos), obstacles)
        np.testing.assert_allclose(know.scan_gain(), before - know.local_z.sum(axis=(1, 2)),
                                   rtol=1e-12)
        cells, values = know.scan_changes()
        assert (know.local_z.reshape(-1)[cells] == values).all()


# ------------------------------------------------------------------ the environment
gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

from saropt.env import CHANNELS, EnvConfig, SarParallelEnv  # noqa: E402
from saropt.env.core import EnvCore  # noqa: E402


@pytest.mark.parametrize("channels", [CHANNELS, ("robots", "uncertainty"), ("health",),
                                      ("health", "obstacles", "victims")])
@pytest.mark.parametrize("name", ["small", "crowded"])
def test_observation_buffer_equals_the_reference_observation(name, channels):
    scn = SCENARIOS[name]()
    config = EnvConfig(channels=channels, terminate_when_all_found=False, max_steps=40)
    fast, ref = EnvCore(scn, config), EnvCore(scn, config, reference=True)
    rng = np.random.default_rng(0)
    for episode in range(2):
        fast.reset(episode)
        ref.reset(episode)
        assert np.array_equal(fast.observe(), ref.observe())
        for _ in range(40):
            moves = rng.integers(0, 9, fast.n)
            a, b = fast.step(moves), ref.step(moves)
            np.testing.assert_allclose(a[0], b[0], rtol=1e-12, atol=1e-12)     # rewards
            assert a[1:3] == b[1:3] and (a[3] == b[3]).all()
            assert np.array_equal(fast.observe(), ref.observe())
            assert np.array_equal(fast.observe(1), ref.observe(1))
            assert np.array_equal(fast.observe(), fast.observe_reference())


def test_observations_are_read_only_views_updated_in_place_until_reset():
    env = SarParallelEnv(parse_scenario(small_scenario()))
    first, _ = env.reset(seed=0)
    o = first["robot_0"]
    assert not o.flags.writeable
    with pytest.raises(ValueError):
        o[0, 0, 0] = 0.5
    kept = o.copy()
    obs, *_ = env.step({"robot_0": 8, "robot_1": 1})
    assert obs["robot_0"] is o or np.shares_memory(obs["robot_0"], o)
    assert not np.array_equal(o, kept)                      # the step updated it in place
    after = o.copy()
    new, _ = env.reset(seed=1)
    assert np.array_equal(o, after)                         # a reset starts a new buffer
    assert not np.shares_memory(new["robot_0"], o)


def test_copy_observations_gives_new_arrays():
    env = SarParallelEnv(parse_scenario(small_scenario()), EnvConfig(copy_observations=True))
    first, _ = env.reset(seed=0)
    kept = first["robot_1"].copy()
    obs, *_ = env.step({"robot_0": 8, "robot_1": 1})
    assert np.array_equal(first["robot_1"], kept) and first["robot_1"].flags.writeable
    assert not np.shares_memory(obs["robot_1"], first["robot_1"])
    assert obs["robot_1"] in env.observation_space("robot_1")


def test_observation_follows_a_simulation_stepped_behind_the_environment():
    core = EnvCore(parse_scenario(small_scenario()))
    core.reset(4)
    core.sim.step_moves([8, 1])                             # not through core.step
    assert np.array_equal(core.observe(), core.observe_reference())
    core.step([0, 3])
    assert np.array_equal(core.observe(), core.observe_reference())
