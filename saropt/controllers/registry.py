"""Controllers by name, imported lazily."""

from __future__ import annotations

import importlib

from saropt.controllers.base import Controller

__all__ = ["CONTROLLERS", "controller_names", "get_controller_class"]

CONTROLLERS: dict[str, str] = {
    "cooperative": "cooperative:CooperativeController",
    "selfish": "selfish:SelfishController",
    "pure_mpc": "pure_mpc:PureMpcController",
    "acs": "acs:AntColonyController",
    "exhaustive": "exhaustive:ExhaustiveController",
}


def controller_names() -> list[str]:
    return list(CONTROLLERS)


def get_controller_class(name: str) -> type[Controller]:
    """The controller class registered under ``name``; ValueError listing the known names."""
    try:
        target = CONTROLLERS[name]
    except KeyError:
        raise ValueError(
            f"unknown controller {name!r}; known controllers: {', '.join(CONTROLLERS)}"
        ) from None
    module, cls = target.split(":")
    return getattr(importlib.import_module(f"saropt.controllers.{module}"), cls)
