"""Step-by-step environments on saropt's simulator: PettingZoo ``ParallelEnv`` and Gymnasium ``Env``.

- :class:`SarParallelEnv` (PettingZoo, needs ``pettingzoo`` and ``gymnasium``): one
  agent per robot.
- :class:`SarGymEnv` (Gymnasium, needs ``gymnasium``): one robot, the others driven
  by a saropt controller; registered as ``saropt/SearchAndRescue-v0``.
- :class:`ControllerPolicy`: a saropt controller as a policy on either.
- :class:`EnvConfig`, :class:`RewardConfig`: observation channels, reward terms,
  episode end, rendering.

Both environments step one :class:`saropt.simulation.Simulation`, the simulator of
``saropt solve``.  Install the optional packages with ``pip install 'saropt[env]'``;
``import saropt`` never needs them, and this package imports them only when an
environment class is first used.
"""

from __future__ import annotations

import importlib

from saropt.env.config import CHANNELS, EnvConfig, RewardConfig
from saropt.env.policy import ControllerPolicy, paths_to_moves
from saropt.simulation import MOVES

__all__ = ["CHANNELS", "MOVES", "ControllerPolicy", "EnvConfig", "RewardConfig", "SarGymEnv",
           "SarParallelEnv", "parallel_env", "paths_to_moves"]

_LAZY = {
    "SarParallelEnv": ("saropt.env.parallel", ("pettingzoo", "gymnasium")),
    "parallel_env": ("saropt.env.parallel", ("pettingzoo", "gymnasium")),
    "SarGymEnv": ("saropt.env.single", ("gymnasium",)),
}

GYM_ID = "saropt/SearchAndRescue-v0"


def _require(packages: tuple[str, ...], what: str) -> None:
    missing = []
    for name in packages:
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise ImportError(f"saropt.env.{what} needs the optional package(s) {', '.join(missing)}: "
                          "install them with pip install 'saropt[env]'")


def __getattr__(name: str):
    if name in _LAZY:
        module, packages = _LAZY[name]
        _require(packages, name)
        return getattr(importlib.import_module(module), name)
    raise AttributeError(f"module 'saropt.env' has no attribute {name!r}")


def _register() -> None:
    """Register :class:`SarGymEnv` with Gymnasium as ``saropt/SearchAndRescue-v0`` (if installed)."""
    try:
        import gymnasium
    except ImportError:
        return
    if GYM_ID not in gymnasium.registry:
        gymnasium.register(id=GYM_ID, entry_point="saropt.env.single:SarGymEnv")


_register()
