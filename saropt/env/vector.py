"""Vector environments: ``B`` worlds of one scenario stepped together (:class:`VectorCore`).

- :class:`SarVectorEnv`: a Gymnasium ``VectorEnv`` with one sub-environment per robot of
  each world (``num_envs = B * N``, the robots sharing one policy);
- :class:`SarBatchedParallelEnv`: the PettingZoo ``ParallelEnv`` API with a world axis:
  dicts keyed by agent whose values are arrays over the ``B`` worlds.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from saropt.env.config import EnvConfig
from saropt.env.vector_core import VectorCore
from saropt.errors import InputError
from saropt.world.scenario import Scenario

__all__ = ["SarBatchedParallelEnv", "SarVectorEnv"]


def _moves(actions, shape: tuple[int, int]) -> np.ndarray:
    """``actions`` as a ``(B, N)`` int array of moves; ValueError outside 0..8."""
    m = np.asarray(actions)
    if m.size != shape[0] * shape[1] or m.dtype.kind not in "iu":      # an integer dtype
        raise InputError(f"actions: {shape[0] * shape[1]} integers in 0..8 needed, got "
                         f"{m.dtype} of shape {m.shape}")
    m = m.astype(np.intp, copy=False).reshape(shape)
    if m.size and m.view(np.uintp).max() > 8:           # a negative move reads as > 8
        raise InputError("actions: moves are integers in 0..8 (Discrete(9))")
    return m


class SarVectorEnv(VectorEnv):
    """``n_worlds`` worlds of a scenario as a Gymnasium ``VectorEnv``, one sub-environment
    per robot: sub-environment ``k`` is robot ``k % N`` of world ``k // N``.

    - ``single_observation_space``: the observation of
      :class:`saropt.env.SarParallelEnv` (full map, or the egocentric window with
      ``EnvConfig.obs_radius``); ``observation_space`` stacks ``num_envs = B * N`` of them.
    - ``single_action_space`` ``Discrete(9)``; ``action_space`` ``MultiDiscrete``.
    - Rewards ``(B * N,)`` per robot (:class:`saropt.env.config.RewardConfig`);
      ``terminations`` / ``truncations`` are the world's, the same for its N robots.
    - Autoreset ``AutoresetMode.NEXT_STEP`` (``metadata["autoreset_mode"]``): the step
      after a world's episode ended resets that world (the actions of its robots are
      ignored) and returns its first observation, reward 0, not terminated, not
      truncated.  Its seed: the next of the world's sequence (as ``reset()`` of a single
      env after an episode).
    - ``reset(seed=s)``: world b from seed ``s + b`` (a list: one seed per world);
      ``reset()`` first: the scenario's seed + b.
    - Infos: ``action_mask`` ``(B * N, 9)`` int8 (if configured), ``illegal_move``
      ``(B * N,)`` after a step, ``step`` ``(B * N,)``.

    World ``b`` follows, step for step, an :class:`saropt.env.SarParallelEnv` with the
    same scenario and config reset with the same seeds (the tests check it).

    ValueError (the Gymnasium convention for a bad call) for actions that are not
    ``B * N`` integers in 0..8, a seed list of the wrong length, or ``n_worlds < 1``.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, scenario: Scenario | str | Path | None = None, n_worlds: int = 8,
                 config: EnvConfig | None = None) -> None:
        self.core = VectorCore(scenario, n_worlds, config)
        self.n_worlds, self.n_robots = self.core.b, self.core.n
        self.num_envs = self.n_worlds * self.n_robots
        self.single_observation_space = spaces.Box(0.0, 1.0, self.core.obs_shape, dtype=np.float32)
        self.single_action_space = spaces.Discrete(9)
        self.observation_space = spaces.Box(0.0, 1.0, (self.num_envs, *self.core.obs_shape),
                                            dtype=np.float32)
        self.action_space = spaces.MultiDiscrete(np.full(self.num_envs, 9))
        self.render_mode = None

    def _flat(self, obs: np.ndarray) -> np.ndarray:
        return obs.reshape(self.num_envs, *self.core.obs_shape)

    def _infos(self, illegal: np.ndarray | None) -> dict[str, Any]:
        core = self.core
        info: dict[str, Any] = {"step": np.repeat(core.world.step, self.n_robots)}
        if core.config.action_mask:
            info["action_mask"] = core.action_masks().reshape(self.num_envs, 9)
        if illegal is not None:
            info["illegal_move"] = illegal.reshape(-1)
        return info

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        obs = self.core.reset(seed)
        return self._flat(obs), self._infos(None)

    def step(self, actions):
        obs, rewards, term, trunc, illegal = self.core.step(
            _moves(actions, (self.n_worlds, self.n_robots)))
        n = self.n_robots
        return (self._flat(obs), rewards.reshape(-1), np.repeat(term, n), np.repeat(trunc, n),
                self._infos(illegal))


class SarBatchedParallelEnv:
    """``n_worlds`` worlds of a scenario behind the PettingZoo ``ParallelEnv`` API, batched.

    ``possible_agents`` / ``agents`` are those of :class:`saropt.env.SarParallelEnv`
    (always all: the worlds reset themselves); ``observation_space(agent)`` and
    ``action_space(agent)`` describe one world.  ``reset(seed)`` returns
    ``(observations, infos)``, ``step(actions)`` ``(observations, rewards, terminations,
    truncations, infos)``, each a dict keyed by agent whose values have a leading axis of
    the ``B`` worlds: observations ``(B, C, ...)`` float32, rewards ``(B,)`` float,
    terminations / truncations ``(B,)`` bool, infos ``{"step": (B,), "action_mask": (B, 9),
    "illegal_move": (B,)}``.  ``actions`` maps each agent to ``(B,)`` moves (an agent left
    out stays).  Seeds, the next-step autoreset and the ValueErrors as in
    :class:`SarVectorEnv`; :meth:`step_arrays` takes and gives the arrays without dicts.
    """

    metadata = {"name": "saropt_sar_batched_v0", "autoreset_mode": "next_step"}

    def __init__(self, scenario: Scenario | str | Path | None = None, n_worlds: int = 8,
                 config: EnvConfig | None = None) -> None:
        self.core = VectorCore(scenario, n_worlds, config)
        self.n_worlds = self.core.b
        self.possible_agents = list(self.core.agents)
        self.agents = list(self.possible_agents)
        box = spaces.Box(0.0, 1.0, self.core.obs_shape, dtype=np.float32)
        self.observation_spaces = {a: box for a in self.possible_agents}
        self.action_spaces = {a: spaces.Discrete(9) for a in self.possible_agents}

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self.action_spaces[agent]

    def _infos(self, illegal: np.ndarray | None) -> dict[str, dict]:
        core = self.core
        step = core.world.step.copy()
        masks = core.action_masks() if core.config.action_mask else None
        infos = {}
        for i, a in enumerate(self.possible_agents):
            info: dict[str, Any] = {"step": step}
            if masks is not None:
                info["action_mask"] = masks[:, i]
            if illegal is not None:
                info["illegal_move"] = illegal[:, i]
            infos[a] = info
        return infos

    def reset(self, seed: int | list[int] | None = None, options: dict | None = None):
        obs = self.core.reset(seed)
        return dict(zip(self.possible_agents, obs.swapaxes(0, 1))), self._infos(None)

    def step_arrays(self, moves: np.ndarray):
        """``moves`` ``(B, N)`` -> ``(obs (B, N, C, ...), rewards (B, N), terminated (B,),
        truncated (B,), illegal (B, N))``."""
        return self.core.step(_moves(moves, (self.n_worlds, len(self.possible_agents))),
                              masks=False)

    def step(self, actions: dict[str, np.ndarray]):
        moves = np.zeros((self.n_worlds, len(self.possible_agents)), dtype=np.intp)
        index = {a: i for i, a in enumerate(self.possible_agents)}
        for agent, a in actions.items():
            if agent not in index:
                raise InputError(f"action for unknown agent {agent!r}; agents: {self.agents}")
            a = np.asarray(a)
            if not np.issubdtype(a.dtype, np.integer) or a.size not in (1, self.n_worlds):
                raise InputError(f"action of {agent}: an integer or {self.n_worlds} integers in 0..8, "
                                 f"got {a.dtype} of shape {a.shape}")
            moves[:, index[agent]] = a.reshape(-1)
        obs, rewards, term, trunc, illegal = self.core.step(_moves(moves, moves.shape))
        agents = self.possible_agents
        return (dict(zip(agents, obs.swapaxes(0, 1))), dict(zip(agents, rewards.T)),
                dict.fromkeys(agents, term), dict.fromkeys(agents, trunc), self._infos(illegal))

    def close(self) -> None:
        pass
