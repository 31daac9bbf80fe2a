"""saropt's controllers as policies on the environment (no Gymnasium / PettingZoo needed)."""

from __future__ import annotations

import numpy as np

from saropt.controllers.base import Controller, Decision, SupervisorCall
from saropt.registry import CONTROLLERS, build_controller
from saropt.simulation import MOVES, SimulationError

__all__ = ["ControllerPolicy", "paths_to_moves"]

# _MOVE_OF[dx + 1, dy + 1] is the index into MOVES of the move (dx, dy)
_MOVE_OF = np.zeros((3, 3), dtype=np.int64)
_MOVE_OF[MOVES[:, 0] + 1, MOVES[:, 1] + 1] = np.arange(len(MOVES))


def paths_to_moves(paths, positions: np.ndarray, legal: np.ndarray | None = None,
                   name: str = "controller") -> np.ndarray:
    """The move index of each robot that follows ``paths`` (a controller's Decision).

    Robot i goes to ``paths[i][1]`` (stays for a one-cell path), as in
    :meth:`saropt.simulation.Simulation.step_paths`; SimulationError for a path that
    does not start at the robot's cell, a jump, or (given ``legal``, ``(N, 9)``) an
    illegal move -- the environment would turn it into staying, a run would stop.
    """
    positions = np.asarray(positions, dtype=int)
    if len(paths) != len(positions):
        raise SimulationError(f"controller {name!r} returned {len(paths)} paths for {len(positions)} robots")
    moves = np.zeros(len(positions), dtype=np.int64)
    for i, path in enumerate(paths):
        path = np.asarray(path, dtype=int).reshape(-1, 2)
        if len(path) == 0 or tuple(path[0]) != tuple(positions[i]):
            raise SimulationError(f"controller {name!r}: path of robot {i} does not start at its cell")
        d = (path[1] if len(path) > 1 else path[0]) - positions[i]
        if np.abs(d).max() > 1:
            raise SimulationError(f"controller {name!r}: robot {i} jumps by {tuple(d)}")
        moves[i] = _MOVE_OF[d[0] + 1, d[1] + 1]
        if legal is not None and not legal[i, moves[i]]:
            raise SimulationError(f"controller {name!r}: robot {i} moves into an obstacle or off the grid")
    return moves


class ControllerPolicy:
    """A saropt controller (``"selfish"``, ``"cooperative"``, ... or a Controller class) as a policy.

    Call it with an environment of :mod:`saropt.env` (anything with a ``core``, an
    :class:`saropt.env.core.EnvCore`): it reads the simulation's MissionView, asks
    the controller for paths and returns each robot's move.  At the first call of
    every episode it builds a new controller with the episode's controller
    generator (the seed's third stream), so an episode started with
    ``reset(seed=s)`` and driven by this policy moves exactly as ``saropt solve``
    with seed ``s`` and this controller.  ``supervisor_calls`` lists the
    supervisor calls of the current episode.
    """

    def __init__(self, controller: str | type[Controller] = "selfish", solver=None) -> None:
        self.controller_class = CONTROLLERS.get_class(controller)
        self.solver = solver
        self.controller: Controller | None = None
        self.supervisor_calls: list[SupervisorCall] = []
        self._episode: tuple[int, int] | None = None

    def _ensure(self, core) -> None:
        key = (id(core), core.episode)
        if self._episode != key:
            self.controller = build_controller(core.scenario, core.sim.controller_rng,
                                               self.controller_class, self.solver)
            self.supervisor_calls = []
            self._episode = key

    def decide(self, env) -> Decision:
        """The controller's Decision for the next step of ``env``."""
        core = env.core
        self._ensure(core)
        decision = self.controller.decide(core.sim.view())
        if decision.supervisor is not None:
            self.supervisor_calls.append(decision.supervisor)
        return decision

    def moves(self, env) -> np.ndarray:
        """``(N,)``: every robot's move index for the next step of ``env``."""
        decision = self.decide(env)
        sim = env.core.sim
        return paths_to_moves(decision.paths, sim.positions, sim.legal_moves(),
                              self.controller_class.name)

    def __call__(self, env) -> dict[str, int]:
        """The action dict of a :class:`saropt.env.SarParallelEnv` step."""
        return dict(zip(env.core.agents, self.moves(env).tolist()))
