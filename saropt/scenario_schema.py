"""The scenario JSON Schema with ``supervisor.solver_options`` typed for each built-in backend.

:func:`saropt.world.scenario.scenario_schema` describes the keys of a scenario; the
options of a backend are its options model's (``Solver.Options``), which the world
layer does not know.  :func:`typed_scenario_schema` adds, for every built-in
backend, one ``if``/``then`` branch: when the scenario's solver is that backend
(named by ``solver``, or by default: ``paths``, or the profile's solver), its
``supervisor.solver_options`` follow the backend's options model.  ``saropt schema``
prints it; :func:`saropt.checks.runnable_problems` applies the same models.
"""

from __future__ import annotations

import copy
from typing import Any

from saropt.registry import SOLVERS
from saropt.world.profiles import DEFAULT_PROFILE, PROFILES
from saropt.world.scenario import Scenario, scenario_schema

__all__ = ["typed_scenario_schema"]


def _renamed(node: Any, names: dict[str, str]) -> Any:
    """``node`` with every ``$ref`` to ``#/$defs/<old>`` pointing at ``#/$defs/<names[old]>``."""
    if isinstance(node, dict):
        out = {k: _renamed(v, names) for k, v in node.items()}
        ref = out.get("$ref")
        if isinstance(ref, str) and ref.startswith("#/$defs/"):
            out["$ref"] = f"#/$defs/{names.get(ref[8:], ref[8:])}"
        return out
    if isinstance(node, list):
        return [_renamed(v, names) for v in node]
    return node


def _when(name: str) -> dict:
    """The condition "the scenario's solver is ``name``" (given, or the default)."""
    named = {"properties": {"solver": {"const": name}}, "required": ["solver"]}
    profiles = [p for p, sets in PROFILES.items()
                if sets.get("solver", Scenario.model_fields["solver"].default) == name]
    if not profiles:
        return named
    by_default = {"not": {"required": ["solver"]}}
    profile = {"properties": {"profile": {"enum": profiles}}, "required": ["profile"]}
    if DEFAULT_PROFILE in profiles:
        profile = {"anyOf": [profile, {"not": {"required": ["profile"]}}]}
    return {"anyOf": [named, {"allOf": [by_default, profile]}]}


def typed_scenario_schema() -> dict:
    """The scenario schema (by alias) with each built-in backend's options (see the module)."""
    schema = copy.deepcopy(scenario_schema())
    defs = schema.setdefault("$defs", {})
    branches = []
    for name in SOLVERS.builtin_names():
        options = SOLVERS.get_class(name).Options.model_json_schema()
        inner = options.pop("$defs", {})
        names = {old: f"{name}.{old}" for old in inner}
        for old, node in inner.items():
            defs[names[old]] = _renamed(node, names)
        defs[f"{name}.options"] = _renamed(options, names)
        branches.append({"if": _when(name), "then": {"properties": {"supervisor": {
            "properties": {"solver_options": {"$ref": f"#/$defs/{name}.options"}}}}}})
    schema["allOf"] = [*schema.get("allOf", []), *branches]
    return schema
