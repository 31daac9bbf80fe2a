"""The Gymnasium single-agent environment: one robot learns, saropt controls the others."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from saropt.controllers.base import Controller
from saropt.env.config import EnvConfig
from saropt.env.core import EnvCore, EpisodeSeeds
from saropt.env.policy import ControllerPolicy
from saropt.world.scenario import Scenario

__all__ = ["SarGymEnv"]


class SarGymEnv(gym.Env):
    """One robot of a saropt scenario as a Gymnasium ``Env``; the other robots follow a controller.

    - ``robot``: the index of the robot the agent moves (default 0).
    - ``others``: the saropt controller of the other robots (``"selfish"`` by
      default, any registered name or Controller class; None: they stay).  It
      decides every robot's path from the shared MissionView; the path it gives
      the agent's robot is ignored.
    - Observation ``Box(0, 1, (C, Lx, Ly), float32)``, action ``Discrete(9)``, reward,
      termination, truncation, seeding and rendering as in
      :class:`saropt.env.SarParallelEnv`, for the agent's robot.  The observation is a
      new array on every call.  The info carries
      ``step``, ``action_mask`` (if configured) and, after a step, ``illegal_move``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, scenario: Scenario | str | Path | None = None,
                 config: EnvConfig | None = None, robot: int = 0,
                 others: str | type[Controller] | None = "selfish",
                 render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}; supported: {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.core = EnvCore(scenario, config)
        if not 0 <= robot < self.core.n:
            raise ValueError(f"robot {robot}: the scenario has robots 0..{self.core.n - 1}")
        self.robot = int(robot)
        self.others = ControllerPolicy(others) if others is not None and self.core.n > 1 else None
        self.observation_space = spaces.Box(0.0, 1.0, self.core.obs_shape, dtype=np.float32)
        self.action_space = spaces.Discrete(9)
        self._seeds = EpisodeSeeds(self.core.scenario.seed)

    @property
    def sim(self):
        """The :class:`saropt.simulation.Simulation` of the current episode."""
        return self.core.sim

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        episode_seed = self._seeds.next(seed)
        self._np_random = self._seeds.rng
        self._np_random_seed = episode_seed
        self.core.reset(episode_seed)
        return self._observe(), self._info(None)

    def step(self, action):
        if self.others is not None:
            moves = self.others.moves(self)
        else:
            moves = np.zeros(self.core.n, dtype=np.int64)
        moves[self.robot] = int(action)
        rewards, term, trunc, illegal, _ = self.core.step(moves)
        return (self._observe(), float(rewards[self.robot]), term, trunc,
                self._info(bool(illegal[self.robot])))

    def _observe(self) -> np.ndarray:
        """The agent's observation, a new array (Gymnasium's checker requires new data on every
        call, whatever ``EnvConfig.copy_observations`` says)."""
        obs = self.core.observe(self.robot)
        core = self.core
        fresh = core.reference or core.ego is not None or core.config.copy_observations
        return obs if fresh else obs.copy()

    def _info(self, illegal: bool | None) -> dict[str, Any]:
        info: dict[str, Any] = {"step": self.core.sim.step_count}
        if self.core.config.action_mask:
            info["action_mask"] = self.core.action_masks()[self.robot]
        if illegal is not None:
            info["illegal_move"] = illegal
        return info

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() without render_mode: create the env with render_mode='rgb_array'")
            return None
        return self.core.render()
