"""The logic of the vector environments, numpy only: ``B`` worlds' moves in, observations,
rewards and episode ends out, with next-step autoreset.

:class:`VectorCore` is to :class:`saropt.env.batch.BatchWorld` what
:class:`saropt.env.core.EnvCore` is to one :class:`saropt.simulation.Simulation`:
world ``b`` of a ``VectorCore`` gives, step for step, the observations, rewards,
terminations and truncations of an :class:`saropt.env.SarParallelEnv` of the same
scenario and :class:`saropt.env.config.EnvConfig` that is reset with the same seeds.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from saropt.env.batch import BatchWorld
from saropt.env.config import EnvConfig
from saropt.env.core import EpisodeSeeds, agent_names, as_scenario
from saropt.env.egocentric import EgoWindow
from saropt.errors import InputError
from saropt.world.scenario import Scenario

__all__ = ["VectorCore"]


class VectorCore:
    """``n_worlds`` worlds of ``scenario`` as one environment (see the module docstring).

    - :meth:`reset` ``(seed)``: every world at step 0; world b from seed ``seed + b``
      (an int), ``seed[b]`` (a sequence), or, for None, the next seed of its own
      :class:`saropt.env.core.EpisodeSeeds` (the first: the scenario's seed + b).
    - :meth:`step` ``(moves, masks=True)``: ``moves`` ``(B, N)`` ints in 0..8 (``masks``:
      the kernels also make the next :meth:`action_masks`, if configured).  Next-step autoreset: a
      world whose episode ended at the previous step is reset instead (its moves are
      ignored; its next seed from its EpisodeSeeds, as ``reset()`` of a single env),
      with rewards 0, not terminated, not truncated.  Returns ``(obs, rewards,
      terminated, truncated, illegal)``: ``(B, N, C, ...)`` float32, ``(B, N)`` float,
      ``(B,)``, ``(B,)``, ``(B, N)`` bool.
    - ``ended`` ``(B,)``: the worlds whose episode ended at the last step (reset at the
      next); ``world`` the :class:`saropt.env.batch.BatchWorld`.
    """

    def __init__(self, scenario: Scenario | str | Path | None, n_worlds: int,
                 config: EnvConfig | None = None) -> None:
        self.scenario = as_scenario(scenario)
        self.config = config if config is not None else EnvConfig()
        self.max_steps = self.config.max_steps or self.scenario.steps
        if self.max_steps < 1:
            raise InputError("the environment needs at least one step: the scenario has steps: 0 "
                             "and EnvConfig.max_steps is not set")
        self._kernels = None
        if self.config.kernels == "numba":
            from saropt.env.compiled import load_kernels
            self._kernels = load_kernels()
        self.world = BatchWorld(self.scenario, n_worlds,
                                track_global=self.config.reward.certainty_scope == "team",
                                kernels=self._kernels)
        self.b, self.n = self.world.b, self.world.n
        self.agents = agent_names(self.n)
        lx, ly = self.world.shape
        ch = self.config.channels
        self.ego = None if self.config.obs_radius is None else EgoWindow((lx, ly), self.config.obs_radius, ch)
        self.obs_shape = (len(ch), lx, ly) if self.ego is None else self.ego.obs_shape
        self._chan = {c: k for k, c in enumerate(ch)}
        self._chan_index = np.array([self._chan.get(c, -1) for c in
                                     ("uncertainty", "victims", "health", "obstacles", "robots")],
                                    dtype=np.int64)
        self._seeds = [EpisodeSeeds(self.scenario.seed + w) for w in range(self.b)]
        self.ended = np.zeros(self.b, dtype=bool)
        self._team = np.zeros(self.b)
        r = self.config.reward
        self._reward = r
        self._own_scope = r.certainty_scope == "own"
        self._ends = (float(r.certainty_weight), float(r.victim_bonus),
                      float(r.illegal_move_penalty), self._own_scope,
                      bool(self.config.terminate_when_all_found), int(self.max_steps))
        self._ended = 0                   # how many worlds' episodes ended at the last step
        self._masks_now: np.ndarray | None = None    # the legal moves the kernels' step made

    # ------------------------------------------------------------------ episodes
    def reset(self, seed: int | list[int] | None = None) -> np.ndarray:
        """Every world at step 0 (seeds as in the class docstring); the observations."""
        if seed is None:
            seeds = [s.next(None) for s in self._seeds]
        elif isinstance(seed, (int, np.integer)):
            seeds = [s.next(int(seed) + w) for w, s in enumerate(self._seeds)]
        else:
            seed = list(seed)
            if len(seed) != self.b:
                raise InputError(f"reset: {len(seed)} seeds for {self.b} worlds")
            seeds = [s.next(None if x is None else int(x)) for s, x in zip(self._seeds, seed)]
        self.world.reset_worlds(np.arange(self.b), seeds)
        self.ended = np.zeros(self.b, dtype=bool)
        self._ended = 0
        self._masks_now = None
        self._team = self._certainty()
        return self.observe()

    def _certainty(self) -> np.ndarray:
        """``(B,)``: S(k), the sum over the cells of the global scan certainty C."""
        size = self.world.size
        return size - self.world.global_z[:, :size].sum(axis=1)

    def step(self, moves: np.ndarray, masks: bool = True):
        if self._kernels is not None:
            return self._step_kernels(moves, masks and self.config.action_mask)
        world = self.world
        again = self.ended.copy()
        out = world.step_all(moves)
        rewards = self._rewards(out)
        terminated = self._terminated()
        truncated = (world.step >= self.max_steps) & ~terminated
        illegal = out.illegal
        if again.any():
            self._autoreset(np.flatnonzero(again), rewards, terminated, truncated, illegal, None)
        self.ended = terminated | truncated
        return self.observe(), rewards, terminated, truncated, illegal

    def _step_kernels(self, moves: np.ndarray, legal: bool):
        """:meth:`step` by :meth:`saropt.env.batch.BatchWorld.step_compiled`: the rewards of the
        own scope, the ends of the episodes, the windows and (``legal``) the next
        :meth:`action_masks` come with the step."""
        world = self.world
        before = self.ended
        obs = (np.empty((self.b, self.n, *self.obs_shape), dtype=np.float32)
               if self.ego is not None else world._no_windows)
        masks = np.empty((self.b, self.n, 9), dtype=np.int8) if legal else None
        out, rewards, flags, count = world.step_compiled(moves, self._ends, self._chan_index, obs,
                                                         masks)
        terminated, truncated, ended = flags
        if not self._own_scope:
            rewards = self._rewards(out)
        if self._ended:
            worlds = np.flatnonzero(before)
            self._autoreset(worlds, rewards, terminated, truncated, out.illegal,
                            obs if self.ego is not None else None)
            ended[worlds] = False
            count = int(np.count_nonzero(ended))
            if masks is not None:
                masks[worlds] = world.legal_moves()[worlds]
        self.ended, self._ended = ended, count
        self._masks_now = masks
        return (obs if self.ego is not None else self.observe()), rewards, terminated, truncated, \
            out.illegal

    def _rewards(self, out) -> np.ndarray:
        """``(B, N)``: the rewards of the step just done
        (:class:`saropt.env.config.RewardConfig`)."""
        r = self._reward
        if self._own_scope:
            gain = out.gain
        else:
            team = self._certainty()
            gain = np.repeat((team - self._team)[:, None], self.n, axis=1)
            self._team = team
        rewards = gain if r.certainty_weight == 1.0 else r.certainty_weight * gain
        if r.victim_bonus and out.bonus.any():
            rewards = rewards + r.victim_bonus * out.bonus
        if r.illegal_move_penalty:
            rewards = rewards - r.illegal_move_penalty * out.illegal
        return rewards

    def _autoreset(self, worlds: np.ndarray, rewards: np.ndarray, terminated: np.ndarray,
                   truncated: np.ndarray, illegal: np.ndarray, windows: np.ndarray | None) -> None:
        """The worlds ``worlds`` (whose episode ended at the step before) at step 0 again,
        with rewards 0, not terminated, not truncated, no illegal move; their windows
        into ``windows`` (None: none)."""
        world = self.world
        world.reset_worlds(worlds, [self._seeds[w].next(None) for w in worlds.tolist()])
        if not self._own_scope:
            self._team[worlds] = self._certainty()[worlds]
        rewards[worlds] = 0.0
        terminated[worlds] = truncated[worlds] = False
        illegal[worlds] = False
        if windows is not None:
            self._cut(windows, worlds)

    def _terminated(self) -> np.ndarray:
        world = self.world
        if not (self.config.terminate_when_all_found and world.v):
            return np.zeros(self.b, dtype=bool)
        return world.found.all(axis=1)

    # ------------------------------------------------------------------ observations
    def action_masks(self) -> np.ndarray:
        """``(B, N, 9)`` int8: 1 where a move is legal now (a new array; the kernels' step
        makes the first of them after a step)."""
        masks, self._masks_now = self._masks_now, None
        if masks is not None:
            return masks
        return self.world.legal_moves().view(np.int8)

    def observe(self) -> np.ndarray:
        """``(B, N, C, ...)`` float32: every robot's observation (a new array)."""
        w = self.world
        if self.ego is not None and self._kernels is not None:
            out = np.empty((self.b, self.n, *self.obs_shape), dtype=np.float32)
            self._cut(out, None)
            return out
        if self.ego is not None:
            return self.ego.observe(w.cells, w.local_z, w.occupancy, w.known, w.seen_cell,
                                    w.seen_health, padded=True)
        return self._full_maps()

    def _cut(self, out: np.ndarray, worlds: np.ndarray | None) -> None:
        """The kernels' windows of the worlds ``worlds`` (None: all) into ``out``
        ``(B, N, C, W, W)``."""
        w = self.world
        lx, ly = w.shape
        worlds = np.arange(self.b) if worlds is None else np.asarray(worlds, dtype=np.int64)
        w.kernels.batch_windows(w.cells, w._xs, w._ys, w.local_z, w.occupancy, w.known,
                                w.seen_cell, w.seen_health, self._chan_index, lx, ly, worlds, out)

    def _full_maps(self) -> np.ndarray:
        """The full-map observation ``(B, N, C, Lx, Ly)`` of :meth:`saropt.env.core.EnvCore.observe`."""
        w, ch, size = self.world, self._chan, self.world.size
        b, n = self.b, self.n
        c = len(ch)
        out = np.zeros((b, n, c, size), dtype=np.float32)
        if "uncertainty" in ch:
            out[:, :, ch["uncertainty"]] = w.local_z[:, :, :size]
        if "obstacles" in ch:
            out[:, :, ch["obstacles"]] = w.occupancy[:, None, :size]
        flat = out.reshape(-1)
        base = (np.arange(b * n) * (c * size)).reshape(b, n)
        if ("victims" in ch or "health" in ch) and w.v:
            at = (base[:, :, None] + w.seen_cell)[w.known]
            if "victims" in ch:
                flat[at + ch["victims"] * size] = 1.0
            if "health" in ch:
                flat[at + ch["health"] * size] = (w.seen_health[w.known] / 100.0).astype(np.float32)
        if "robots" in ch:
            k = ch["robots"] * size
            flat[(base[:, :, None] + k + w.cells[:, None, :]).reshape(-1)] = 0.5
            flat[(base + k + w.cells).reshape(-1)] = 1.0
        return out.reshape(b, n, c, *w.shape)
