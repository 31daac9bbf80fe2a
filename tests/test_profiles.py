"""Scenario profiles: ``paper`` and ``saropt`` are defaults that the file's own keys override."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from saropt.world.scenario import Scenario

DEFAULT_SOLVER = Scenario.model_fields["solver"].default

from saropt.errors import InputError
from saropt.world.profiles import PAPER_E_V, PAPER_MAX_EVALUATIONS, PAPER_PATTERN_OPTIONS, PROFILES
from saropt.world.scenario import DEFAULT_SCENARIO_PATH, parse_scenario, read_yaml
from saropt.simulation import simulate
from saropt.studies.spec import load_study, plan_runs

from conftest import small_scenario

REPO = Path(__file__).resolve().parents[1]
DEFAULT = dict(read_yaml(DEFAULT_SCENARIO_PATH))


def test_saropt_is_the_default_profile_and_the_schema_defaults():
    scn = parse_scenario(DEFAULT)
    assert scn.profile == "saropt" and PROFILES["saropt"] == {}
    assert scn == parse_scenario(dict(DEFAULT, profile="saropt"))
    assert (scn.solver, scn.planner.method, scn.supervisor.solver_options) == (DEFAULT_SOLVER, "bnb", {})
    assert scn.fuzzy.e_v["high"][0] < 0.01  # the compressed e_v scale


def test_paper_profile_sets_the_papers_choices():
    scn = parse_scenario(dict(DEFAULT, profile="paper"))
    assert scn.solver == "pattern" and scn.planner.method == "yen"
    assert scn.supervisor.solver_options == dict(PAPER_PATTERN_OPTIONS,
                                                 max_evaluations=PAPER_MAX_EVALUATIONS)
    assert scn.supervisor.solver_options["restarts"] is False
    assert {k: list(v) for k, v in scn.fuzzy.e_v.items()} == PAPER_E_V
    # what the profile does not touch is the file's (Table 1) or the schema's
    assert (scn.planner.lam, scn.planner.c1, scn.planner.c2) == (0.6, 2.0, 5.0)
    assert scn.supervisor.tau_int == 30 and scn.obstacles.random_count == 100


@pytest.mark.parametrize("over, check", [
    ({"planner": {"method": "bnb"}}, lambda s: s.planner.method == "bnb" and s.solver == "pattern"),
    ({"solver": "milp"}, lambda s: s.solver == "milp" and s.supervisor.solver_options == {}),
    ({"supervisor": {"solver_options": {"max_evaluations": 77}}},
     lambda s: s.supervisor.solver_options == dict(PAPER_PATTERN_OPTIONS, max_evaluations=77)),
    ({"supervisor": {"time_limit_s": 2.0}},
     lambda s: s.supervisor.time_limit_s == 2.0 and s.supervisor.solver_options["restarts"] is False),
    ({"fuzzy": {"e_v": {"low": [0, 0, 0.001, 0.003], "medium": [0.001, 0.003, 0.006, 0.015],
                        "high": [0.006, 0.015, 1, 1]}}},
     lambda s: s.fuzzy.e_v["high"] == (0.006, 0.015, 1.0, 1.0) and s.planner.method == "yen"),
])
def test_explicit_keys_override_the_paper_profile(over, check):
    data = dict(DEFAULT, profile="paper")
    data.update(over)
    assert check(parse_scenario(data))


def test_unknown_profile_is_an_input_error_naming_the_key():
    with pytest.raises(InputError, match="profile"):
        parse_scenario(dict(DEFAULT, profile="matlab"))


def test_a_study_variant_can_switch_the_profile(tmp_path):
    study = load_study(REPO / "studies" / "paper_random.yaml")
    tasks = {(t.scenario, t.controller): t for t in plan_runs(study, n_seeds=1, steps=5)}
    paper = parse_scenario(tasks[("general-case-paper", "pure_mpc")].scenario_data)
    assert paper.solver == "pattern" and paper.planner.method == "yen"
    plain = parse_scenario(tasks[("general-case", "pure_mpc")].scenario_data)
    assert plain.solver == DEFAULT_SOLVER and plain.planner.method == "bnb"


def test_sensitivity_pattern_variant_uses_the_paper_profiles_budget():
    study = load_study(REPO / "studies" / "sensitivity.yaml")
    scn = {name: s for name, s, _ in study.scenarios}["supervisor-pattern"]
    assert scn.supervisor.solver_options == dict(PAPER_PATTERN_OPTIONS,
                                                 max_evaluations=PAPER_MAX_EVALUATIONS)


def test_paper_profile_runs_are_deterministic_with_the_evaluation_budget():
    data = small_scenario(profile="paper", controller="pure_mpc", steps=8, solver="pattern",
                          supervisor={"tau_int": 5, "horizon": 3,
                                      "solver_options": {"max_evaluations": 120}})
    scn = parse_scenario(data)
    assert scn.supervisor.time_limit_s is None  # the evaluation budget alone ends every call
    first, second = simulate(scn), simulate(scn)
    assert np.array_equal(first.positions, second.positions)
    assert [c.objective for c in first.supervisor_calls] == [c.objective for c in second.supervisor_calls]
    evals = [int(re.match(r"(\d+) evaluations", c.message).group(1)) for c in first.supervisor_calls]
    assert len(evals) == 8 and max(evals) <= 120


def test_switching_the_solver_of_a_paper_scenario_drops_the_pattern_options():
    from saropt.api import with_overrides

    scn = parse_scenario(dict(DEFAULT, profile="paper"))
    milp = with_overrides(scn, solver="milp", steps=3)
    assert milp.solver == "milp" and milp.supervisor.solver_options == {}
    assert milp.planner.method == "yen" and milp.profile == "paper"
    same = with_overrides(scn, steps=3)
    assert same.supervisor.solver_options == scn.supervisor.solver_options
