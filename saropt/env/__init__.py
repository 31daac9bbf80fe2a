"""Step-by-step environments on saropt's simulator: PettingZoo ``ParallelEnv``, Gymnasium ``Env``
and ``VectorEnv``.

- :class:`SarParallelEnv` (PettingZoo, needs ``pettingzoo`` and ``gymnasium``): one
  agent per robot.
- :class:`SarGymEnv` (Gymnasium, needs ``gymnasium``): one robot, the others driven
  by a saropt controller; its id ``saropt/SearchAndRescue-v0`` is registered by
  importing :mod:`saropt.env.registration`.
- :class:`SarVectorEnv` (a Gymnasium ``VectorEnv``) and :class:`SarBatchedParallelEnv`
  (the PettingZoo API with a world axis): ``B`` worlds stepped together in numpy.
- :class:`ControllerPolicy`: a saropt controller as a policy on the single envs.
- :class:`EnvConfig`, :class:`RewardConfig`: observation (full maps or the egocentric
  window), reward terms, episode end, rendering.

The single environments step one :class:`saropt.simulation.Simulation`, the simulator
of ``saropt solve``; the vector environments a :class:`saropt.env.batch.BatchWorld`,
world by world the same numbers.  Install the optional packages with
``pip install 'saropt[env]'``.  Importing this package imports nothing else and
registers nothing: each name is imported on first use.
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
