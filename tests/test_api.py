"""The public Python API: load_scenario, run, RunResult, solve, registration, error types."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import saropt
from saropt.errors import InputError
from conftest import small_scenario


def test_public_names_are_exported():
    for name in ("load_scenario", "run", "solve", "RunResult", "register_solver",
                 "register_controller", "SupervisorProblem", "Solver", "InputError", "SolverError"):
        assert name in saropt.__all__ and getattr(saropt, name) is not None
    with pytest.raises(AttributeError):
        saropt.no_such_name  # noqa: B018


def test_load_scenario_from_dict_path_and_default(tmp_path):
    import yaml

    data = small_scenario()
    from_dict = saropt.load_scenario(data)
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(data))
    assert saropt.load_scenario(f) == from_dict
    assert saropt.load_scenario(None).grid.width == 40


def test_bad_scenario_raises_input_error_naming_the_key():
    data = small_scenario()
    data["robots"][0]["eta"] = 3.0
    with pytest.raises(InputError, match=r"robots\.0\.eta"):
        saropt.load_scenario(data)
    with pytest.raises(InputError, match="scenario"):
        saropt.load_scenario(42)


def test_run_returns_a_frozen_typed_result(tmp_path):
    r = saropt.run(small_scenario(), controller="selfish", steps=12, seed=4)
    assert isinstance(r, saropt.RunResult)
    assert r.scenario.steps == 12 and r.scenario.seed == 4 and r.metrics["controller"] == "selfish"
    assert r.certainty.shape == (13,) and r.positions.shape[0] == 13
    assert r.final_certainty_percent == pytest.approx(r.certainty_percent[-1])
    assert r.victims_found == r.metrics["victims_found"] == r.victims_found_series[-1]
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.scenario = None
    with pytest.raises(ValueError):
        r.certainty[0] = 1.0  # read-only arrays
    out = r.save(tmp_path / "run")
    stored = json.loads((out / "metrics.json").read_text())
    assert stored["final_certainty_percent"] == pytest.approx(r.final_certainty_percent)
    assert stored["steps"] == 12


def test_run_is_deterministic_and_matches_overrides():
    a = saropt.run(small_scenario(), controller="selfish", steps=10, seed=2)
    b = saropt.run(small_scenario(), controller="selfish", steps=10, seed=2)
    assert np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.certainty, b.certainty)


def test_unknown_names_are_input_errors_naming_the_key():
    with pytest.raises(InputError, match="controller: unknown controller 'greedy'"):
        saropt.run(small_scenario(), controller="greedy", steps=2)
    with pytest.raises(InputError, match="solver: .*nosuchmodule"):
        saropt.run(small_scenario(), controller="cooperative", solver="nosuchmodule:X", steps=2)


def test_save_into_a_file_is_an_input_error(tmp_path):
    r = saropt.run(small_scenario(), controller="selfish", steps=2)
    f = tmp_path / "afile"
    f.write_text("x")
    with pytest.raises(InputError, match="afile"):
        r.save(f)


def test_solve_defaults_to_the_scenarios_default_backend():
    from test_solver_conformance import make_problem

    from saropt.world.scenario import Scenario

    problem = make_problem("small", "hard", 0, True)
    result = saropt.solve(problem)
    assert result.solver == Scenario.model_fields["solver"].default == "paths"
    assert result.status.has_solution
