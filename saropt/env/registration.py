"""Registers :class:`saropt.env.SarGymEnv` with Gymnasium as ``saropt/SearchAndRescue-v0``.

Importing this module registers the id (and nothing else does: ``import saropt.env``
has no side effect).  Gymnasium >= 1.0 imports it for you when the id names it::

    import gymnasium
    env = gymnasium.make("saropt.env.registration:saropt/SearchAndRescue-v0")

or, after ``import saropt.env.registration``, ``gymnasium.make("saropt/SearchAndRescue-v0")``.
"""

from __future__ import annotations

import gymnasium

__all__ = ["GYM_ID", "register"]

GYM_ID = "saropt/SearchAndRescue-v0"


def register() -> None:
    """Register ``saropt/SearchAndRescue-v0`` (once; a second call does nothing)."""
    if GYM_ID not in gymnasium.registry:
        gymnasium.register(id=GYM_ID, entry_point="saropt.env.single:SarGymEnv")


register()
