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

__all__ = ["CHANNELS", "GYM_ID", "MOVES", "ControllerPolicy", "EnvConfig", "RewardConfig",
           "SarBatchedParallelEnv", "SarGymEnv", "SarParallelEnv", "SarVectorEnv", "parallel_env",
           "paths_to_moves"]

#: name -> (module, the optional packages it needs)
_LAZY = {
    "CHANNELS": ("saropt.env.config", ()),
    "EnvConfig": ("saropt.env.config", ()),
    "RewardConfig": ("saropt.env.config", ()),
    "ControllerPolicy": ("saropt.env.policy", ()),
    "paths_to_moves": ("saropt.env.policy", ()),
    "MOVES": ("saropt.simulation", ()),
    "SarParallelEnv": ("saropt.env.parallel", ("pettingzoo", "gymnasium")),
    "parallel_env": ("saropt.env.parallel", ("pettingzoo", "gymnasium")),
    "SarGymEnv": ("saropt.env.single", ("gymnasium",)),
    "SarVectorEnv": ("saropt.env.vector", ("gymnasium",)),
    "SarBatchedParallelEnv": ("saropt.env.vector", ("gymnasium",)),
}

#: The Gymnasium id of :class:`SarGymEnv`, registered by importing :mod:`saropt.env.registration`.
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


def __dir__() -> list[str]:
    return sorted(__all__)
