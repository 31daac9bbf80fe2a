"""The environment's configuration: observation channels, reward terms, episode end, rendering.

Nothing here needs Gymnasium or PettingZoo.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator

__all__ = ["CHANNELS", "Channel", "EnvConfig", "RewardConfig"]

Channel = Literal["uncertainty", "victims", "health", "obstacles", "robots"]

#: Every observation channel, in the default order (see :class:`EnvConfig`).
CHANNELS: tuple[Channel, ...] = ("uncertainty", "victims", "health", "obstacles", "robots")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RewardConfig(_Strict):
    """The terms of robot i's reward for one step (all configurable, all documented).

    ``reward_i = certainty_weight * gain_i + victim_bonus * found_alive_i
    - illegal_move_penalty * illegal_i``, where

    - ``gain_i`` is the scan certainty gained in this step, summed over the cells:
      with ``certainty_scope="own"`` the gain of robot i's own map C_i (its own
      scans, eq. 1-4), with ``"team"`` the gain of the global map C (every
      robot's scans, the same number for every robot);
    - ``found_alive_i`` is the number of victims found this step for the first time
      by any robot, at robot i's cell, with health > 0 when found (two robots that
      find a victim in the same step both get the bonus);
    - ``illegal_i`` is 1 if robot i's action was illegal (off the grid or into an
      obstacle; it stayed instead), else 0.
    """

    certainty_weight: Annotated[float, Field(ge=0, description="reward per unit of certainty gained")] = 1.0
    certainty_scope: Literal["own", "team"] = "own"
    victim_bonus: Annotated[float, Field(ge=0, description="reward per victim found alive")] = 10.0
    illegal_move_penalty: Annotated[float, Field(ge=0, description="subtracted for an illegal move")] = 0.0


class EnvConfig(_Strict):
    """How the scenario becomes an environment.

    - ``channels``: the observation's channels, in this order (each ``(Lx, Ly)``,
      values in [0, 1]):

      * ``uncertainty``: ``z_i = 1 - C_i``, the robot's own scan uncertainty;
      * ``victims``: 1 at the last-seen cell of each victim in the robot's victim
        map V_i (in its perception field now, or visited by it), else 0;
      * ``health``: that victim's perceived health / 100 at the same cells, else 0;
      * ``obstacles``: 1 at the obstacles seen so far by any robot (W), else 0;
      * ``robots``: 1 at the robot's own cell, 0.5 at the other robots' cells, else 0.

    - ``obs_radius``: None (default): each robot observes the whole map,
      ``Box(0, 1, (C, Lx, Ly))``; an integer r >= 1: the egocentric window of radius r
      around the robot, ``Box(0, 1, (C, 2r + 1, 2r + 1))``, entry ``[c, r + dx, r + dy]``
      the channel at cell ``(x + dx, y + dy)``; a window cell outside the grid reads
      ``obstacles`` 1 and 0 in every other channel (:mod:`saropt.env.egocentric`).
      Egocentric observations are new arrays on every step.
    - ``max_steps``: the episode is truncated after this many steps (default: the
      scenario's ``steps``).
    - ``terminate_when_all_found``: the episode terminates once every victim has been
      found (never, for a scenario without victims).
    - ``action_mask``: each agent's info carries ``action_mask``, an int8 array of 9
      (1 = the move is legal now).
    - ``render_cell_px``: pixels per cell of ``render()``.
    - ``copy_observations`` (:class:`saropt.env.SarParallelEnv`): False (default): each
      agent's observation is a read-only view of a buffer that the next ``step``
      updates in place (each ``reset`` starts a new buffer), so copy what you keep
      (``obs.copy()``); True: new arrays on every call.  :class:`saropt.env.SarGymEnv`
      always returns a new array (Gymnasium's env checker requires it).
    - ``kernels``: ``"numpy"`` (default): every step in numpy; ``"numba"``: the
      steps (scans, the victims' walk and health, the victim maps) and the egocentric
      windows of the single and the vector environments in compiled kernels
      (:mod:`saropt.env.kernels`; needs numba, ``pip install "saropt[fast]"``), the same
      observations, rewards and world state bit for bit; the first use in a process
      compiles them (cached on disk).
    """

    reward: RewardConfig = RewardConfig()
    channels: tuple[Channel, ...] = CHANNELS
    obs_radius: Annotated[int, Field(ge=1, le=64)] | None = None
    max_steps: Annotated[int, Field(ge=1)] | None = None
    terminate_when_all_found: bool = True
    action_mask: bool = True
    render_cell_px: Annotated[int, Field(ge=1, le=64)] = 8
    copy_observations: bool = False
    kernels: Literal["numpy", "numba"] = "numpy"

    @field_validator("channels")
    @classmethod
    def _distinct(cls, ch):
        if not ch:
            raise ValueError("channels needs at least one channel")
        if len(set(ch)) != len(ch):
            raise ValueError(f"channels repeats a channel: {list(ch)}")
        return ch
