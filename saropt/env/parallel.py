"""The PettingZoo ``ParallelEnv``: one agent per robot, all moving at once."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from saropt.env.config import EnvConfig
from saropt.env.core import EnvCore, EpisodeSeeds
from saropt.errors import InputError
from saropt.world.scenario import Scenario

__all__ = ["SarParallelEnv", "parallel_env"]


#: An action equal to a move index (an int, or a numpy integer) -> that index.
_MOVE_OF = {a: a for a in range(9)}


class SarParallelEnv(ParallelEnv):
    """Search and rescue with imperfect, non-identical sensors as a PettingZoo ``ParallelEnv``.

    - Agents: ``robot_0`` ... ``robot_{N-1}``, one per robot of the scenario, in
      its order.  All agents stay until the episode ends, then all leave together.
    - Observation of each agent: ``Box(0, 1, (C, Lx, Ly), float32)``, the channels of
      :class:`saropt.env.config.EnvConfig` (default ``uncertainty, victims, health,
      obstacles, robots``): the robot's own maps, indexed ``[channel, x, y]``.
    - Action: ``Discrete(9)``, an index into :data:`saropt.simulation.MOVES`
      (0 stay, then the 8 neighbours); a move off the grid or into an obstacle is
      replaced by staying (``info["illegal_move"]``).  An agent missing from the
      action dict stays.
    - Reward: :class:`saropt.env.config.RewardConfig` (certainty gained, a bonus per
      victim found alive, an optional penalty for illegal moves).
    - ``terminations``: every victim has been found (configurable);
      ``truncations``: ``max_steps`` (default the scenario's ``steps``) are done.
    - Infos: ``step``, ``action_mask`` (int8 of 9, if configured) and, after a step,
      ``illegal_move``.
    - Seeding: ``reset(seed=s)`` builds the world from ``s`` exactly as ``saropt
      solve`` with ``seed: s`` does; see :class:`saropt.env.core.EpisodeSeeds`.
    - ``render_mode="rgb_array"``: ``render()`` returns the image of
      :func:`saropt.env.render.render_rgb`.

    ``env.core.sim`` is the underlying :class:`saropt.simulation.Simulation`;
    ``env.view()`` its :class:`saropt.controllers.base.MissionView` (what a saropt
    controller reads, see :class:`saropt.env.policy.ControllerPolicy`).
    """

    metadata = {"name": "saropt_sar_v0", "render_modes": ["rgb_array"], "render_fps": 10,
                "is_parallelizable": True}

    def __init__(self, scenario: Scenario | str | Path | None = None,
                 config: EnvConfig | None = None, render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(f"render_mode {render_mode!r}; supported: {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.core = EnvCore(scenario, config)
        self.scenario = self.core.scenario
        self.config = self.core.config
        self.possible_agents = list(self.core.agents)
        self.agents = list(self.possible_agents)
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        box = spaces.Box(0.0, 1.0, self.core.obs_shape, dtype=np.float32)
        self.observation_spaces = {a: box for a in self.possible_agents}
        self.action_spaces = {a: spaces.Discrete(9) for a in self.possible_agents}
        self._seeds = EpisodeSeeds(self.scenario.seed)
        self._masks = self.config.action_mask
        self._shown: tuple = (None, {})             # the observations tuple and its dict
        self.np_random_seed: int | None = None

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Discrete:
        return self.action_spaces[agent]

    @property
    def sim(self):
        """The :class:`saropt.simulation.Simulation` of the current episode."""
        return self.core.sim

    def view(self):
        """The :class:`saropt.controllers.base.MissionView` a controller decides the next step on."""
        return self.core.sim.view()

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        self.np_random_seed = self._seeds.next(seed)
        self.core.reset(self.np_random_seed)
        self.agents = list(self.possible_agents)
        return self._observations(), self._infos(None)

    def step(self, actions: dict[str, int]):
        if not self.agents:
            raise InputError("the episode is over: call reset() first")
        agents = self.possible_agents
        try:                                     # every agent acts with a move 0..8 (the usual case)
            moves = [_MOVE_OF[actions[a]] for a in agents]
        except (KeyError, TypeError):            # an agent left out, or another kind of action
            moves = self._moves(actions)
        else:
            if len(actions) != len(agents):
                moves = self._moves(actions)
        core = self.core
        if core.fresh_windows:                  # the windows come with the kernels' step
            rewards, term, trunc, illegal, windows = core.step_windows(moves)
            obs = dict(zip(agents, windows))
        else:
            rewards, term, trunc, illegal, _ = core.step(moves, check=False)
            obs = self._observations()
        if self._masks:                         # _infos(illegal), written out for speed
            sim = core.sim
            k = sim.step_count
            infos = {a: {"step": k, "action_mask": m, "illegal_move": b}
                     for a, m, b in zip(agents, sim.legal_masks(), illegal.tolist())}
        else:
            infos = self._infos(illegal)
        rew = dict(zip(agents, rewards.tolist()))
        terminations = dict.fromkeys(agents, term)
        truncations = dict.fromkeys(agents, trunc)
        if term or trunc:
            self.agents = []
        return obs, rew, terminations, truncations, infos

    def _moves(self, actions: dict[str, int]) -> list[int]:
        """The move of every robot: its agent's action, 0 (stay) for an agent left out."""
        moves = [0] * self.core.n
        index = self._index
        for agent, a in actions.items():
            i = index.get(agent)
            if i is None:
                raise InputError(f"action for unknown agent {agent!r}; agents: {self.agents}")
            a = int(a)
            if not 0 <= a <= 8:
                raise InputError(f"action {a} of {agent}: actions are 0..8 (Discrete(9))")
            moves[i] = a
        return moves

    def _observations(self) -> dict[str, np.ndarray]:
        """A new dict of every agent's observation (the views of the buffer, or copies)."""
        core = self.core
        if core.fresh_windows:                         # new windows every step: no copy needed
            return dict(zip(self.possible_agents, core.observe()))
        views = core.observations()
        if views is not self._shown[0]:                # a new buffer, or copies
            self._shown = (views, dict(zip(self.possible_agents, views)))
        return self._shown[1].copy()

    def _infos(self, illegal: np.ndarray | None) -> dict[str, dict]:
        sim = self.core.sim
        k = sim.step_count
        agents = self.possible_agents
        if self._masks:
            masks = sim.legal_masks()
            if illegal is not None:
                return {a: {"step": k, "action_mask": m, "illegal_move": b}
                        for a, m, b in zip(agents, masks, illegal.tolist())}
            return {a: {"step": k, "action_mask": m} for a, m in zip(agents, masks)}
        if illegal is not None:
            return {a: {"step": k, "illegal_move": b} for a, b in zip(agents, illegal.tolist())}
        return {a: {"step": k} for a in agents}

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            import warnings

            warnings.warn("render() without render_mode: create the env with render_mode='rgb_array'",
                          stacklevel=2)
            return None
        return self.core.render()

    def close(self) -> None:
        pass


def parallel_env(scenario: Scenario | str | Path | None = None, config: EnvConfig | None = None,
                 render_mode: str | None = None) -> SarParallelEnv:
    """A :class:`SarParallelEnv` (the PettingZoo convention of a module-level constructor)."""
    return SarParallelEnv(scenario, config, render_mode)
