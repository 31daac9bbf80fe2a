"""The one merge of nested mappings (profiles, study overrides, option presets)."""

from __future__ import annotations

from saropt.world.merge import deep_merge


def test_mappings_merge_key_by_key_and_the_rest_is_replaced():
    base = {"a": 1, "sup": {"budget": "small", "opts": {"x": 1, "y": [1, 2]}}, "l": [1]}
    over = {"sup": {"opts": {"y": [3]}, "w1": 2.0}, "l": {"now": "a mapping"}}
    assert deep_merge(base, over) == {"a": 1, "sup": {"budget": "small", "opts": {"x": 1, "y": [3]},
                                                      "w1": 2.0}, "l": {"now": "a mapping"}}


def test_the_result_shares_nothing_with_its_arguments():
    base = {"sup": {"opts": {"y": [1, 2]}}}
    over = {"extra": {"z": [5]}}
    out = deep_merge(base, over)
    out["sup"]["opts"]["y"].append(9)
    out["extra"]["z"].append(9)
    assert base == {"sup": {"opts": {"y": [1, 2]}}} and over == {"extra": {"z": [5]}}


def test_a_nested_option_merges_with_the_preset():
    from pydantic import BaseModel, ConfigDict

    from saropt.solvers.base import SolverOptions
    from saropt.solvers.warm import WarmStartSolver

    class Advanced(BaseModel):
        model_config = ConfigDict(extra="forbid", frozen=True)
        a: int = 0
        b: int = 0

    class NestedOptions(SolverOptions):
        advanced: Advanced = Advanced()

    class Nested(WarmStartSolver):
        name = "nested"
        Options = NestedOptions
        budgets = {"small": {"advanced": {"a": 1, "b": 1}}, "default": {}, "large": {}}

    assert Nested(budget="small", advanced={"b": 5}).options.advanced == Advanced(a=1, b=5)
