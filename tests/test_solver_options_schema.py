"""``supervisor.solver_options`` is typed per backend: in `saropt validate` and in `saropt schema`."""

from __future__ import annotations

import json

import jsonschema
import pytest
import yaml
from conftest import small_scenario

from saropt.checks import runnable_problems
from saropt.cli import main
from saropt.registry import SOLVERS
from saropt.scenario_schema import typed_scenario_schema
from saropt.world.scenario import parse_scenario


def scenario(solver: str | None, options: dict, **over) -> dict:
    data = small_scenario(**over)
    if solver is None:
        data.pop("solver", None)
    else:
        data["solver"] = solver
    data.setdefault("supervisor", {})["solver_options"] = options
    return data


def problems(data: dict) -> list[tuple[str, str]]:
    return runnable_problems(parse_scenario(data))


def test_a_wrong_key_is_named_with_the_key_meant():
    found = problems(scenario("milp", {"node_limt": 5}))
    assert found == [("supervisor.solver_options.node_limt",
                      "unknown option of solver 'milp'; did you mean `node_limit`?")]


def test_a_wrong_type_is_named_with_the_value_given():
    (key, reason), = problems(scenario("search", {"max_iterations": "many"}))
    assert key == "supervisor.solver_options.max_iterations"
    assert "'many'" in reason and "solver 'search'" in reason


def test_every_wrong_option_is_listed_also_for_a_controller_without_solver():
    found = problems(scenario("pattern", {"expand": 0.5, "contract": 2.0, "nope": 1},
                              controller="selfish"))
    assert sorted(k for k, _ in found) == ["supervisor.solver_options.contract",
                                           "supervisor.solver_options.expand",
                                           "supervisor.solver_options.nope"]


def test_the_options_of_the_backend_the_scenario_names_are_used():
    assert problems(scenario("pattern", {"max_evaluations": 100})) == []
    (key, reason), = problems(scenario("milp", {"max_evaluations": 100}))
    assert key == "supervisor.solver_options.max_evaluations" and "'milp'" in reason


def test_lists_and_nested_mappings_reach_the_backend():
    assert problems(scenario("relax", {"roundings": ["argmax", "greedy"]})) == []
    (key, _), = problems(scenario("relax", {"roundings": ["argmax", "nope"]}))
    assert key == "supervisor.solver_options.roundings.1"
    assert parse_scenario(scenario("milp", {"backend_options": {"mip_rel_gap": 0.0}}))


def test_validate_prints_every_problem_and_exits_2(tmp_path, capsys):
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(scenario("milp", {"node_limt": 5, "flow": "maybe"})))
    assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err
    assert "supervisor.solver_options.node_limt: unknown option of solver 'milp'; did you mean " \
           "`node_limit`?" in err
    assert "supervisor.solver_options.flow:" in err and "2 problems" in err


@pytest.fixture(scope="module")
def schema() -> dict:
    return typed_scenario_schema()


def errors(schema: dict, data: dict) -> list[str]:
    validator = jsonschema.Draft202012Validator(schema)
    return [".".join(str(p) for p in e.absolute_path) + f": {e.message}"
            for e in validator.iter_errors(data)]


def test_the_schema_types_the_options_of_each_backend(schema):
    jsonschema.Draft202012Validator.check_schema(schema)
    assert errors(schema, scenario("milp", {"node_limit": 5})) == []
    assert errors(schema, scenario("pattern", {"max_evaluations": 100})) == []
    assert any(e.startswith("supervisor.solver_options") and "node_limt" in e
               for e in errors(schema, scenario("milp", {"node_limt": 5})))
    assert any("max_evaluations" in e for e in errors(schema, scenario("milp",
                                                                       {"max_evaluations": 1})))
    assert any("solver_options.flow" in e for e in errors(schema, scenario("milp",
                                                                           {"flow": "maybe"})))


def test_the_schema_uses_the_default_and_the_profiles_solver(schema):
    default = SOLVERS.get_class("paths").Options.model_fields
    key = sorted(k for k in set(default) - set(SOLVERS.get_class("pattern").Options.model_fields)
                 if not default[k].is_required() and default[k].default_factory is None)[0]
    assert errors(schema, scenario(None, {key: default[key].default})) == []
    assert errors(schema, scenario(None, {"max_evaluations": 10}))
    assert errors(schema, scenario(None, {"max_evaluations": 10}, profile="paper")) == []


def test_saropt_schema_prints_the_typed_schema(capsys):
    assert main(["schema"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == json.loads(json.dumps(typed_scenario_schema()))
    assert "milp.options" in printed["$defs"]


def test_a_nested_options_model_is_checked_key_by_key(schema):
    found = dict(problems(scenario("paths", {"advanced": {"pol": 3, "max_rounds": 0}})))
    assert found["supervisor.solver_options.advanced.pol"] == \
        "unknown option of solver 'paths'; did you mean `pool`?"
    assert "solver 'paths'" in found["supervisor.solver_options.advanced.max_rounds"]
    assert problems(scenario("paths", {"work": 1000, "advanced": {"pool": 4}},
                             supervisor={"budget": "small"})) == []
    assert errors(schema, scenario("paths", {"advanced": {"pool": 4}})) == []
    assert any("pol" in e for e in errors(schema, scenario("paths", {"advanced": {"pol": 4}})))
