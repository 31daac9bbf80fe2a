"""saropt.env: the egocentric window and the vector environments (B worlds against B single envs)."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import AutoresetMode  # noqa: E402
from pettingzoo.test import parallel_api_test  # noqa: E402

from saropt.env import (  # noqa: E402
    CHANNELS,
    EnvConfig,
    RewardConfig,
    SarBatchedParallelEnv,
    SarGymEnv,
    SarParallelEnv,
    SarVectorEnv,
)
from saropt.env.core import EnvCore  # noqa: E402
from saropt.world.scenario import default_scenario, parse_scenario  # noqa: E402
from conftest import small_scenario  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def crowded_scenario() -> dict:
    """12 x 10, 2 robots, 40 victims that always try to move: the walk's rounds settle
    many movers that see each other's cells."""
    return small_scenario(steps=30, victims={"stay_probability": 0.0, "random_count": 40,
                                             "placed": []})


def findable_scenario() -> dict:
    """One victim next to robot 0 that never moves: an episode terminates when it is found."""
    return small_scenario(steps=12, victims={"stay_probability": 1.0, "random_count": 0,
                                             "placed": [{"position": [2, 2], "health": 80}]})


# ------------------------------------------------------------------ the egocentric window
@pytest.mark.parametrize("radius,channels", [(1, CHANNELS), (3, CHANNELS), (5, CHANNELS),
                                             (2, ("robots", "health", "uncertainty"))])
def test_window_is_the_full_map_cut_around_the_robot(radius, channels):
    """Each robot's window == its full-map observation, bordered as documented (obstacles 1,
    every other channel 0 outside the grid), cut at ``[x - r, x + r] x [y - r, y + r]``."""
    scn = parse_scenario(small_scenario(steps=40))
    ego = EnvCore(scn, EnvConfig(obs_radius=radius, channels=channels))
    full = EnvCore(scn, EnvConfig(channels=channels))
    lx, ly = ego.sim.shape
    w = 2 * radius + 1
    rng = np.random.default_rng(radius)
    for episode in (3, 4):
        ego.reset(episode)
        full.reset(episode)
        for _ in range(40):
            windows = ego.observe()
            assert windows.shape == (2, len(channels), w, w) and windows.dtype == np.float32
            assert np.array_equal(windows, ego.observe_reference())     # buffer == from scratch
            bordered = np.zeros((2, len(channels), lx + 2 * radius, ly + 2 * radius), np.float32)
            if "obstacles" in channels:
                bordered[:, channels.index("obstacles")] = 1.0
            bordered[:, :, radius:radius + lx, radius:radius + ly] = full.observe()
            for i, (x, y) in enumerate(ego.sim.positions):
                assert np.array_equal(windows[i], bordered[i, :, x:x + w, y:y + w])
                if "robots" in channels:
                    assert windows[i, channels.index("robots"), radius, radius] == 1.0
            moves = rng.integers(0, 9, 2)
            ego.step(moves)
            full.step(moves)


def test_window_at_the_corner_by_hand():
    """Robot at (0, 0), radius 2, nothing scanned before: the entries by hand."""
    scn = parse_scenario(small_scenario(
        robots=[{"start": [0, 0], "perception_radius": 1.5, "eta": 0.5}],
        obstacles={"cells": [[1, 1]]}, victims={"placed": [], "random_count": 0},
        initial_certainty={"default": 0.0}))
    env = SarParallelEnv(scn, EnvConfig(obs_radius=2))
    obs, _ = env.reset()
    o = obs["robot_0"]
    assert o.shape == (5, 5, 5) and env.observation_space("robot_0").shape == (5, 5, 5)
    unc, vic, hea, obst, rob = o
    assert (obst[:2, :] == 1).all() and (obst[:, :2] == 1).all()     # x < 0 or y < 0: outside
    assert obst[3, 3] == 1.0                                          # (1, 1) seen in the field
    assert obst[2:, 2:].sum() == 1.0
    assert (unc[:2, :] == 0).all() and (unc[:, :2] == 0).all()
    # eq. 1-3 from (0, 0), z0 = 1: sigma = 1 - (1 - eta) e^-r inside r <= 1.5
    assert unc[2, 2] == np.float32(0.5)                               # r = 0: eta
    assert unc[2, 3] == unc[3, 2] == np.float32(1 - 0.5 * np.exp(-1.0))
    assert unc[3, 3] == np.float32(1 - 0.5 * np.exp(-np.hypot(1, 1)))
    assert unc[2, 4] == 1.0 and unc[4, 4] == 1.0                      # r > 1.5: not scanned
    assert rob[2, 2] == 1.0 and rob.sum() == 1.0
    assert vic.sum() == 0 and hea.sum() == 0


def test_gymnasium_check_env_with_the_window():
    env = gymnasium.make("saropt.env.registration:saropt/SearchAndRescue-v0",
                         scenario=parse_scenario(small_scenario()), config=EnvConfig(obs_radius=3),
                         render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")       # check_env reports problems as warnings too
        check_env(env.unwrapped, skip_render_check=False)
    assert isinstance(env.unwrapped, SarGymEnv) and env.observation_space.shape == (5, 7, 7)


def test_pettingzoo_parallel_api_test_with_the_window():
    parallel_api_test(SarParallelEnv(parse_scenario(small_scenario()), EnvConfig(obs_radius=4)),
                      num_cycles=60)


# ------------------------------------------------------------------ B worlds == B single envs
def _compare(scenario: dict, config: EnvConfig, worlds: int = 4, steps: int = 80,
             seed: int = 3) -> tuple[int, int]:
    """Drives a SarBatchedParallelEnv and ``worlds`` SarParallelEnvs with the same random
    actions; asserts equal observations, rewards, terminations, truncations, infos; the
    single env of a world whose episode ended is reset() when the vector env autoresets.
    Returns how many episodes terminated and how many were truncated."""
    scn = parse_scenario(scenario)
    vec = SarBatchedParallelEnv(scn, worlds, config)
    singles = [SarParallelEnv(scn, config) for _ in range(worlds)]
    vobs, vinfo = vec.reset(seed=seed)
    sobs = [env.reset(seed=seed + b)[0] for b, env in enumerate(singles)]
    agents = vec.possible_agents
    rng = np.random.default_rng(seed)
    ended, terminated, truncated = [False] * worlds, 0, 0
    for _ in range(steps):
        for b in range(worlds):
            for a in agents:
                assert np.array_equal(vobs[a][b], sobs[b][a])
        moves = rng.integers(0, 9, (worlds, len(agents)))
        vobs, vrew, vterm, vtrunc, vinfo = vec.step({a: moves[:, i] for i, a in enumerate(agents)})
        for b, env in enumerate(singles):
            if ended[b]:
                sobs[b], _ = env.reset()
                ended[b] = False
                assert all(vrew[a][b] == 0.0 and not vterm[a][b] and not vtrunc[a][b] for a in agents)
                continue
            obs, rew, term, trunc, info = env.step({a: int(moves[b, i]) for i, a in enumerate(agents)})
            sobs[b] = obs
            for a in agents:
                assert vrew[a][b] == rew[a]                       # exactly, not approximately
                assert (vterm[a][b], vtrunc[a][b]) == (term[a], trunc[a])
                assert vinfo[a]["illegal_move"][b] == info[a]["illegal_move"]
                assert vinfo[a]["step"][b] == info[a]["step"]
                assert np.array_equal(vinfo[a]["action_mask"][b], info[a]["action_mask"])
            ended[b] = bool(term[agents[0]] or trunc[agents[0]])
            terminated += term[agents[0]]
            truncated += trunc[agents[0]]
    return terminated, truncated


@pytest.mark.parametrize("config", [
    EnvConfig(),
    EnvConfig(obs_radius=3),
    EnvConfig(obs_radius=2, channels=("health", "robots"),
              reward=RewardConfig(certainty_scope="team", illegal_move_penalty=0.5,
                                  certainty_weight=0.3, victim_bonus=4.0)),
], ids=["full-maps", "window", "team-reward"])
def test_vector_worlds_follow_single_envs(config):
    assert _compare(small_scenario(), config)[1] >= 8             # truncations and autoresets


@pytest.mark.parametrize("scenario,config,worlds", [
    (small_scenario(victims={"placed": [], "random_count": 0}), EnvConfig(obs_radius=2), 3),
    (small_scenario(victims={"placed": [], "random_count": 0}), EnvConfig(), 1),
    (small_scenario(robots=[{"start": [1, 1], "perception_radius": 3, "eta": 0.1}]),
     EnvConfig(obs_radius=20), 2),
    (small_scenario(robots=[{"start": [1, 1], "perception_radius": 3, "eta": 0.1}]),
     EnvConfig(reward=RewardConfig(certainty_scope="team")), 2),
], ids=["no-victims", "one-world", "one-robot-window-beyond-the-grid", "one-robot-team"])
def test_vector_worlds_follow_single_envs_in_corner_cases(scenario, config, worlds):
    assert _compare(scenario, config, worlds=worlds, steps=60)[1] >= worlds


def test_vector_worlds_follow_single_envs_through_crowded_walks(monkeypatch):
    """Crowded victims that all try to move: the walk's rounds settle conflicts world by world."""
    from saropt.env.batch import BatchWorld

    rounds = []
    late = BatchWorld._late

    def counted(self, *args):
        rounds.append(len(args[0]))
        return late(self, *args)

    monkeypatch.setattr(BatchWorld, "_late", counted)
    assert _compare(crowded_scenario(), EnvConfig(obs_radius=2), worlds=6, steps=70)[1] >= 6
    assert len(rounds) > 2 * 70                   # most steps need more than one round


def test_vector_worlds_follow_single_envs_through_terminations():
    env = SarParallelEnv(parse_scenario(findable_scenario()))
    env.reset(seed=3)
    env.step({"robot_0": 8, "robot_1": 0})                       # (1, 1) -> (2, 2): found
    assert env.agents == []                                       # so episodes terminate
    config = EnvConfig(obs_radius=2, reward=RewardConfig(victim_bonus=5.0))
    assert _compare(findable_scenario(), config, worlds=6, steps=60)[0] >= 1


def test_a_longer_run_of_the_default_scenario():
    """The built-in scenario (40 x 25, 25 victims), one full episode and the next."""
    scn = default_scenario()
    vec = SarBatchedParallelEnv(scn, 2, EnvConfig(obs_radius=5))
    singles = [SarParallelEnv(scn, EnvConfig(obs_radius=5)) for _ in range(2)]
    vobs, _ = vec.reset(seed=[7, 11])
    sobs = [singles[0].reset(seed=7)[0], singles[1].reset(seed=11)[0]]
    rng = np.random.default_rng(0)
    for _ in range(scn.steps):
        moves = rng.integers(0, 9, (2, 2))
        vobs, vrew, *_ = vec.step({"robot_0": moves[:, 0], "robot_1": moves[:, 1]})
        for b in range(2):
            sobs[b], rew, *_ = singles[b].step({"robot_0": int(moves[b, 0]), "robot_1": int(moves[b, 1])})
            assert all(np.array_equal(vobs[a][b], sobs[b][a]) and vrew[a][b] == rew[a] for a in rew)
    assert not singles[0].agents and vec.core.ended.all()


# ------------------------------------------------------------------ the Gymnasium VectorEnv
def test_gymnasium_vector_env_is_the_batched_env_flattened():
    scn = parse_scenario(small_scenario())
    cfg = EnvConfig(obs_radius=3)
    venv = SarVectorEnv(scn, 3, cfg)
    benv = SarBatchedParallelEnv(scn, 3, cfg)
    assert venv.num_envs == 6 and venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.single_observation_space.shape == (5, 7, 7)
    assert venv.observation_space.shape == (6, 5, 7, 7)
    assert venv.single_action_space.n == 9 and venv.action_space.shape == (6,)
    obs, info = venv.reset(seed=[1, 2, 3])
    bobs, _ = benv.reset(seed=[1, 2, 3])
    assert obs in venv.observation_space and info["action_mask"].shape == (6, 9)
    rng = np.random.default_rng(1)
    for _ in range(60):
        actions = rng.integers(0, 9, 6)
        obs, rew, term, trunc, info = venv.step(actions)
        bobs, brew, bterm, btrunc, _ = benv.step_arrays(actions.reshape(3, 2))
        assert np.array_equal(obs, bobs.reshape(6, 5, 7, 7)) and np.array_equal(rew, brew.reshape(-1))
        assert np.array_equal(term, np.repeat(bterm, 2)) and np.array_equal(trunc, np.repeat(btrunc, 2))
        assert obs in venv.observation_space
    with pytest.raises(ValueError):
        venv.step(np.full(6, 9))
    with pytest.raises(ValueError):
        venv.step(np.zeros(5, dtype=int))
    with pytest.raises(ValueError):
        venv.reset(seed=[1, 2])


def test_vector_reset_seeds():
    scn = parse_scenario(small_scenario())
    env = SarBatchedParallelEnv(scn, 3)
    env.reset(seed=10)
    assert env.core.world.seeds.tolist() == [10, 11, 12]
    env.reset()                                          # the next seed of each world's sequence
    again = SarBatchedParallelEnv(scn, 3)
    again.reset(seed=10)
    again.reset()
    assert env.core.world.seeds.tolist() == again.core.world.seeds.tolist() != [10, 11, 12]
    fresh = SarBatchedParallelEnv(scn, 2)
    fresh.reset()
    assert fresh.core.world.seeds.tolist() == [scn.seed, scn.seed + 1]
    with pytest.raises(ValueError):
        env.step({"robot_9": np.zeros(3, dtype=int)})
    with pytest.raises(ValueError):
        env.step({"robot_0": np.zeros(3)})                 # floats
    with pytest.raises(ValueError):
        env.step({"robot_0": np.full(3, -1)})
    with pytest.raises(ValueError):
        SarBatchedParallelEnv(scn, 0)


# ------------------------------------------------------------------ registration
def test_import_saropt_env_registers_nothing_and_the_module_id_does():
    code = ("import gymnasium, saropt.env\n"
            "assert saropt.env.GYM_ID not in gymnasium.registry\n"
            "env = gymnasium.make('saropt.env.registration:' + saropt.env.GYM_ID)\n"
            "print(type(env.unwrapped).__name__, saropt.env.GYM_ID in gymnasium.registry)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO,
                         check=True).stdout
    assert out.split() == ["SarGymEnv", "True"]


def test_every_example_in_docs_env_md_runs(capsys):
    import re

    text = (REPO / "docs" / "env.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) >= 3
    for k, code in enumerate(blocks):
        exec(compile(code, f"docs/env.md block {k}", "exec"), {})
    printed = capsys.readouterr().out
    assert "(5, 11, 11)" in printed and "128 (128, 5, 11, 11)" in printed
