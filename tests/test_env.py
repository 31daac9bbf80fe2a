"""saropt.env: the PettingZoo and Gymnasium APIs, equivalence with `saropt solve`, rewards, seeding."""

from __future__ import annotations

import csv
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test  # noqa: E402
from pettingzoo.utils.conversions import parallel_to_aec  # noqa: E402

from saropt.cli import main as cli_main  # noqa: E402
from saropt.env import (  # noqa: E402
    CHANNELS,
    MOVES,
    ControllerPolicy,
    EnvConfig,
    RewardConfig,
    SarGymEnv,
    SarParallelEnv,
    paths_to_moves,
)
from saropt.env.render import ROBOT_COLOURS  # noqa: E402
from saropt.world.scenario import default_scenario, parse_scenario  # noqa: E402
from saropt.world.sensor import Sensor, sigma_field  # noqa: E402
from saropt.simulation import simulate  # noqa: E402
from conftest import small_scenario  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def small_env(render_mode: str | None = None, **config) -> SarParallelEnv:
    return SarParallelEnv(parse_scenario(small_scenario()), EnvConfig(**config), render_mode)


def move(dx: int, dy: int) -> int:
    """The action index of the move (dx, dy)."""
    return int(np.flatnonzero((MOVES == (dx, dy)).all(axis=1))[0])


def lone_scenario(**over) -> dict:
    """8 x 6, one robot at (1, 1), no obstacles; victims as given (they never move)."""
    data = {
        "seed": 1, "steps": 10, "grid": {"width": 8, "height": 6},
        "victims": {"stay_probability": 1.0, "placed": []},
        "robots": [{"start": [1, 1], "perception_radius": 2.5, "eta": 0.3}],
        "controller": "selfish", "solver": "local",
    }
    data.update(over)
    return data


# ------------------------------------------------------------------ the APIs' own checkers
def test_pettingzoo_parallel_api_test():
    parallel_api_test(small_env(), num_cycles=60)


def test_pettingzoo_parallel_seed_test():
    parallel_seed_test(lambda: small_env(), num_cycles=40)


def test_pettingzoo_aec_api_and_seed_tests_on_the_converted_env():
    api_test(parallel_to_aec(small_env()), num_cycles=30)
    seed_test(lambda: parallel_to_aec(small_env()), num_cycles=30)


def test_gymnasium_check_env_on_the_registered_env():
    env = gymnasium.make("saropt.env.registration:saropt/SearchAndRescue-v0", scenario=parse_scenario(small_scenario()),
                         render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")       # check_env reports problems as warnings too
        check_env(env.unwrapped, skip_render_check=False)
    assert env.unwrapped.spec is not None   # so check_env compared reset(seed) observations


def test_spaces_are_the_documented_ones():
    env = small_env()
    obs, _ = env.reset(seed=2)
    space = env.observation_space("robot_0")
    assert space.shape == (len(CHANNELS), 12, 10) and space.dtype == np.float32
    assert (space.low == 0).all() and (space.high == 1).all()
    assert env.action_space("robot_1").n == 9
    assert env.possible_agents == ["robot_0", "robot_1"]
    assert all(o in space for o in obs.values())
    assert [tuple(m) for m in MOVES] == [(0, 0), (-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1),
                                         (1, -1), (1, 0), (1, 1)]


# ------------------------------------------------------------------ equivalence with saropt solve
def _drive(env: SarParallelEnv, policy: ControllerPolicy) -> dict:
    """Positions, victims' cells and health per step of a run driven by ``policy``."""
    sim = env.sim
    track = {"positions": [sim.positions.copy()], "victims": [sim.victim_positions.copy()],
             "health": [sim.victim_health.copy()], "certainty": [sim.total_certainty()]}
    while env.agents:
        env.step(policy(env))
        track["positions"].append(sim.positions.copy())
        track["victims"].append(sim.victim_positions.copy())
        track["health"].append(sim.victim_health.copy())
        track["certainty"].append(sim.total_certainty())
    return {k: np.array(v) for k, v in track.items()}


@pytest.mark.slow
def test_selfish_policy_on_the_env_reproduces_saropt_solve(tmp_path):
    """The default scenario, 300 steps: trajectories.csv of the CLI == the env's run, exactly."""
    scn = default_scenario()
    out = tmp_path / "run"
    assert cli_main(["solve", "--controller", "selfish", "--out", str(out), "--quiet",
                     "--no-plots"]) == 0
    with open(out / "trajectories.csv") as fh:
        rows = [tuple(map(int, r)) for r in list(csv.reader(fh))[1:]]
    env = SarParallelEnv(scn, EnvConfig(terminate_when_all_found=False))
    env.reset(seed=scn.seed)
    run = _drive(env, ControllerPolicy("selfish"))
    assert len(run["positions"]) == scn.steps + 1
    mine = [(k, i, int(x), int(y)) for k, step in enumerate(run["positions"])
            for i, (x, y) in enumerate(step)]
    assert mine == rows
    with open(out / "victims.csv") as fh:
        vrows = list(csv.reader(fh))[1:]
    assert [(int(k), int(v), int(x), int(y)) for k, v, x, y, _ in vrows] == \
        [(k, v, int(x), int(y)) for k, step in enumerate(run["victims"]) for v, (x, y) in enumerate(step)]
    assert [float(h) for *_, h in vrows] == run["health"].ravel().tolist()


@pytest.mark.parametrize("controller,extra", [
    ("selfish", {}),
    ("cooperative", {"steps": 15, "supervisor": {"tau_int": 0, "horizon": 3, "time_limit_s": 5}}),
    ("exhaustive", {}),
])
def test_controller_policies_match_simulate(controller, extra):
    scn = parse_scenario(small_scenario(controller=controller, **extra))
    rec = simulate(scn)
    env = SarParallelEnv(scn, EnvConfig(terminate_when_all_found=False))
    env.reset(seed=scn.seed)
    policy = ControllerPolicy(controller)
    run = _drive(env, policy)
    assert (run["positions"] == rec.positions).all()
    assert (run["victims"] == rec.victim_track).all()
    assert (run["health"] == rec.health_track).all()
    assert run["certainty"].tolist() == rec.certainty.tolist()
    assert [(c.step, c.status) for c in policy.supervisor_calls] == \
        [(c.step, c.status) for c in rec.supervisor_calls]
    if controller == "cooperative":
        assert rec.supervisor_calls, "the case should exercise the supervisor"


def test_gym_env_with_selfish_agent_and_selfish_others_matches_simulate():
    scn = parse_scenario(small_scenario())
    rec = simulate(scn)
    env = SarGymEnv(scn, EnvConfig(terminate_when_all_found=False), robot=1, others="selfish")
    env.reset(seed=scn.seed)
    positions = [env.sim.positions.copy()]
    done = False
    while not done:
        sim = env.sim
        mine = paths_to_moves(env.others.decide(env).paths, sim.positions)[1]
        _, _, term, trunc, _ = env.step(mine)
        positions.append(env.sim.positions.copy())
        done = term or trunc
    assert (np.array(positions) == rec.positions).all()


# ------------------------------------------------------------------ rewards
def test_reward_is_own_certainty_gained_by_hand():
    env = small_env(reward=RewardConfig(victim_bonus=0.0))
    env.reset(seed=5)
    sim = env.sim
    z_before = sim.knowledge.local_z.copy()
    start = sim.positions.copy()
    legal = sim.legal_moves()
    acts = [int(np.flatnonzero(legal[i])[-1]) for i in range(2)]   # some legal move each
    _, rewards, *_ = env.step(dict(zip(env.agents, acts)))
    scn = env.scenario
    for i, agent in enumerate(env.agents):
        new = tuple(start[i] + MOVES[acts[i]])
        assert tuple(sim.positions[i]) == new
        sensor = Sensor(scn.robots[i].perception_radius, scn.robots[i].eta)
        z_after = z_before[i] * sigma_field(z_before[i].shape, new, sensor)   # eq. 1-3
        assert_allclose(rewards[agent], (z_before[i] - z_after).sum(), rtol=1e-12)  # sum of C gains
        assert rewards[agent] > 0


def test_team_reward_is_the_global_certainty_gain_for_everyone():
    env = small_env(reward=RewardConfig(certainty_scope="team", victim_bonus=0.0))
    env.reset(seed=5)
    before = env.sim.total_certainty()
    _, rewards, *_ = env.step({"robot_0": move(1, 1), "robot_1": move(-1, -1)})
    gain = env.sim.total_certainty() - before
    assert gain > 0
    assert_allclose(list(rewards.values()), [gain, gain], rtol=1e-12)


def test_victim_bonus_once_per_victim_found_alive_and_both_finders_get_it():
    scn = parse_scenario(lone_scenario(
        robots=[{"start": [1, 2], "perception_radius": 2.5, "eta": 0.3},
                {"start": [3, 2], "perception_radius": 2.5, "eta": 0.3}],
        victims={"stay_probability": 1.0, "placed": [{"position": [2, 2], "health": 50},
                                                      {"position": [6, 4], "health": 0}]}))
    env = SarParallelEnv(scn, EnvConfig(reward=RewardConfig(certainty_weight=0.0, victim_bonus=7.0)))
    env.reset()
    _, r, term, *_ = env.step({"robot_0": move(1, 0), "robot_1": move(-1, 0)})
    assert r == {"robot_0": 7.0, "robot_1": 7.0}
    _, r, *_ = env.step({"robot_0": 0, "robot_1": 0})        # still on it: found already
    assert r == {"robot_0": 0.0, "robot_1": 0.0}
    # the deceased victim at (6, 4): found, no bonus
    for a in (move(1, 1), move(1, 1), move(1, 0), move(1, 0)):
        _, r, term, *_ = env.step({"robot_0": 0, "robot_1": a})
    assert tuple(env.sim.positions[1]) == (6, 4) and 1 in env.sim.found
    assert r == {"robot_0": 0.0, "robot_1": 0.0}
    assert all(term.values()) and env.agents == []          # every victim found


# ------------------------------------------------------------------ moves, episode end
def test_illegal_move_means_stay_and_is_flagged():
    scn = parse_scenario(lone_scenario(robots=[{"start": [0, 0], "perception_radius": 2.5, "eta": 0.3}],
                                       obstacles={"cells": [[1, 0]]}))
    env = SarParallelEnv(scn, EnvConfig(reward=RewardConfig(illegal_move_penalty=2.0)))
    obs, info = env.reset()
    assert info["robot_0"]["action_mask"].tolist() == [1, 0, 0, 0, 0, 1, 0, 0, 1]
    z = env.sim.knowledge.local_z[0].copy()
    for bad in (move(-1, 0), move(0, -1), move(-1, -1), move(1, 0)):   # off the grid, obstacle
        _, r, _, _, info = env.step({"robot_0": bad})
        assert tuple(env.sim.positions[0]) == (0, 0)
        assert info["robot_0"]["illegal_move"] is True
        gain = (z - env.sim.knowledge.local_z[0]).sum()       # the scan from (0, 0) again
        assert_allclose(r["robot_0"], gain - 2.0, rtol=1e-12)
        z = env.sim.knowledge.local_z[0].copy()
    _, _, _, _, info = env.step({"robot_0": move(0, 1)})
    assert tuple(env.sim.positions[0]) == (0, 1) and info["robot_0"]["illegal_move"] is False
    with pytest.raises(ValueError):
        env.step({"robot_0": 9})
    with pytest.raises(ValueError):
        env.step({"robot_7": 0})


def test_missing_action_stays_and_truncation_at_max_steps():
    env = small_env(max_steps=4)
    env.reset(seed=0)
    start = env.sim.positions.copy()
    for k in range(1, 5):
        _, _, term, trunc, info = env.step({"robot_0": 0})
        assert (env.sim.positions[1] == start[1]).all()
        assert trunc == dict.fromkeys(["robot_0", "robot_1"], k == 4)
        assert not any(term.values()) and info["robot_0"]["step"] == k
    assert env.agents == []
    with pytest.raises(RuntimeError):
        env.step({})


def test_observation_channels():
    env = small_env()
    obs, _ = env.reset(seed=3)
    for _ in range(4):
        obs, *_ = env.step({"robot_0": move(1, 1), "robot_1": move(-1, 0)})
    sim, know = env.sim, env.sim.knowledge
    ch = {c: k for k, c in enumerate(CHANNELS)}
    for i, agent in enumerate(env.agents):
        o = obs[agent]
        assert o.dtype == np.float32 and o.shape == (5, 12, 10)
        assert_allclose(o[ch["uncertainty"]], know.local_z[i], atol=1e-7)
        assert (o[ch["obstacles"]] == know.occupancy).all()
        expect = np.zeros((12, 10))
        expect[tuple(sim.positions[1 - i])] = 0.5
        expect[tuple(sim.positions[i])] = 1.0
        assert (o[ch["robots"]] == expect).all()
        vic = np.zeros((12, 10))
        hea = np.zeros((12, 10))
        for kv in know.known_victims(i):
            vic[kv.position] = 1.0
            hea[kv.position] = kv.health / 100
        assert (o[ch["victims"]] == vic).all()
        assert_allclose(o[ch["health"]], hea, atol=1e-7)
    assert any(know.known_victims(i) for i in range(2)), "the case should see a victim"


def test_channel_subset_and_order():
    env = small_env(channels=("robots", "uncertainty"))
    obs, _ = env.reset(seed=3)
    assert obs["robot_1"].shape == (2, 12, 10)
    assert obs["robot_1"][0][tuple(env.sim.positions[1])] == 1.0
    assert_allclose(obs["robot_1"][1], env.sim.knowledge.local_z[1], atol=1e-7)
    with pytest.raises(ValueError):
        EnvConfig(channels=("robots", "robots"))


# ------------------------------------------------------------------ seeding
def test_seeding_is_deterministic():
    a, b = small_env(), small_env()
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    assert all((oa[k] == ob[k]).all() for k in oa)
    assert (a.sim.obstacles == b.sim.obstacles).all()
    acts = [{"robot_0": int(m), "robot_1": int(n)}
            for m, n in np.random.default_rng(0).integers(0, 9, (20, 2))]
    for act in acts:
        ra, rb = a.step(act), b.step(act)
        assert ra[1] == rb[1]
        assert all((ra[0][k] == rb[0][k]).all() for k in ra[0])
    # a new episode without a seed differs from the last one, reproducibly
    a.reset()
    b.reset()
    assert a.np_random_seed == b.np_random_seed != 11
    assert (a.sim.victim_positions == b.sim.victim_positions).all()
    c = small_env()
    c.reset(seed=12)
    assert not ((c.sim.obstacles == a.sim.obstacles).all() and
                (c.sim.victim_positions == a.sim.victim_positions).all())


def test_first_reset_without_seed_uses_the_scenario_seed():
    env = small_env()
    env.reset()
    assert env.np_random_seed == 5 and env.sim.seed == 5
    rec = simulate(parse_scenario(small_scenario()))
    assert (env.sim.layout.obstacles == rec.layout.obstacles).all()


# ------------------------------------------------------------------ rendering
def test_render_rgb_array_marks_robots_obstacles_and_victims():
    env = small_env("rgb_array")
    env.reset(seed=5)
    img = env.render()
    px = env.config.render_cell_px
    assert img.shape == (10 * px, 12 * px, 3) and img.dtype == np.uint8

    def centre(cell):
        x, y = cell
        return img[(9 - y) * px + px // 2, x * px + px // 2]

    for i, p in enumerate(env.sim.positions):
        assert (centre(p) == ROBOT_COLOURS[i].astype(np.uint8)).all()
    for cell in np.argwhere(env.sim.obstacles & env.sim.knowledge.occupancy):
        assert (centre(cell) == (235, 120, 20)).all()
    for v, cell in enumerate(env.sim.victim_positions):
        if not (env.sim.positions == cell).all(axis=1).any():
            assert (centre(cell) == (225, 30, 30)).all()      # not found yet: red


def test_render_without_mode_returns_none():
    env = small_env()
    env.reset(seed=0)
    with pytest.warns(UserWarning):
        assert env.render() is None


# ------------------------------------------------------------------ packaging and documentation
def test_saropt_imports_without_gymnasium_and_pettingzoo():
    code = ("import sys; sys.modules['gymnasium'] = None; sys.modules['pettingzoo'] = None\n"
            "import saropt, saropt.simulation, saropt.cli, saropt.env\n"
            "try:\n    from saropt.env import SarParallelEnv\nexcept ImportError as e:\n"
            "    print(e)\nelse:\n    print('imported')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO,
                         check=True).stdout
    assert "pip install 'saropt[env]'" in out and "pettingzoo" in out


def test_the_loop_in_docs_env_md_runs(capsys):
    text = (REPO / "docs" / "env.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert len(code.strip().splitlines()) <= 10
    exec(compile(code, "docs/env.md", "exec"), {})
    printed = capsys.readouterr().out
    assert "robot_0" in printed and "(200, 320, 3)" in printed
