"""What a run says about its supervisor: the metrics of its calls and the summary `saropt solve` prints."""

from __future__ import annotations

import json

import pytest

from saropt.cli import main
from saropt.metrics import supervisor_summary
from saropt.summary import run_summary_lines, supervisor_lines
from saropt.world.views import SupervisorCall


def call(status="optimal", objective=2.0, warm=1.5, failed=False):
    return SupervisorCall(step=1, solver="paths", status=status, objective=objective, bound=None,
                          gap=None, time_s=0.1, failed=failed, warm_objective=warm)


def test_supervisor_summary_by_hand():
    calls = [call(objective=2.0, warm=1.5), call(status="budget", objective=1.2, warm=1.0),
             call(status="failed", objective=None, warm=2.0, failed=True)]
    s = supervisor_summary(calls)
    assert s["supervisor_optimal"] == 1
    assert s["supervisor_share_optimal"] == pytest.approx(1 / 3)
    # gains 0.5, 0.2 and 0 (a failed call keeps the warm start)
    assert s["supervisor_mean_gain"] == pytest.approx(0.7 / 3)
    assert s["supervisor_mean_relative_gain"] == pytest.approx((0.5 / 1.5 + 0.2 / 1.0 + 0.0) / 3)


def test_supervisor_summary_without_calls():
    assert supervisor_summary([]) == {"supervisor_optimal": 0, "supervisor_share_optimal": None,
                                      "supervisor_mean_gain": None,
                                      "supervisor_mean_relative_gain": None}


def _metrics(**over):
    m = {"scenario": "s", "controller": "cooperative", "solver": "paths", "seed": 1, "steps": 9,
         "final_certainty_percent": 12.34, "rise_times": {"50": None}, "victims_found": 1,
         "victims_total": 2, "victims_found_alive": 1, "victims_found_dead": 0,
         "victims_deceased_before_found": 0, "victims_deceased": 0, "conflict_steps": 4,
         "supervisor_calls": 4, "supervisor_failures": 1, "supervisor_optimal": 3,
         "supervisor_share_optimal": 0.75, "supervisor_mean_gain": 0.25,
         "supervisor_mean_relative_gain": 0.1, "mean_decision_time_s": 0.2,
         "mean_decision_cpu_s": 0.05}
    return {**m, **over}


def test_summary_lines_carry_the_supervisor_and_both_decision_times():
    lines = run_summary_lines(_metrics())
    assert lines[0] == "s: cooperative (paths), seed 1, 9 steps"
    assert lines[3] == "  conflict steps 4; supervisor calls 4 (failures 1)"
    assert lines[4] == ("  supervisor: proven optimal 3/4 (75 %), mean gain in J over the local paths "
                        "+0.250 (+10.0 %)")
    assert lines[5] == "  mean decision time 200.0 ms/step wall clock, 50.0 ms/step CPU"
    assert "warm start" in supervisor_lines(_metrics(controller="pure_mpc"))[1]
    none = supervisor_lines(_metrics(conflict_steps=0, supervisor_calls=0, supervisor_failures=0))
    assert none == ["conflict steps 0; supervisor calls 0 (failures 0): no search conflict, the "
                    "local paths ran unchanged"]
    selfish = run_summary_lines(_metrics(controller="selfish"), uses_solver=False)
    assert selfish[0] == "s: selfish, seed 1, 9 steps"
    assert selfish[3] == "  conflict steps 4 (this controller has no supervisor)"


@pytest.mark.slow
def test_the_first_run_shows_the_supervisor(tmp_path, capsys):
    """`saropt solve` on the built-in scenario calls the supervisor and says what it proved."""
    out = tmp_path / "run"
    assert main(["solve", "--out", str(out), "--no-plots"]) == 0
    text = capsys.readouterr().out
    m = json.loads((out / "metrics.json").read_text())
    assert m["supervisor_calls"] > 0 and m["conflict_steps"] > 0
    assert m["supervisor_share_optimal"] == m["supervisor_optimal"] / m["supervisor_calls"]
    assert m["supervisor_mean_gain"] >= 0.0  # a backend never returns worse than its warm start
    assert all(line in text for line in supervisor_lines(m))
    assert f"supervisor calls {m['supervisor_calls']} " in text and "proven optimal" in text


def test_one_default_backend_everywhere():
    """saropt.solve, a scenario that names no solver and `saropt solve` use the same backend."""
    import saropt
    from saropt.world.names import COMPARE_SOLVERS, DEFAULT_SOLVER
    from saropt.world.scenario import Scenario, default_scenario
    from test_milp import tiny_problem

    assert Scenario.model_fields["solver"].default == DEFAULT_SOLVER == "paths"
    assert default_scenario().solver == DEFAULT_SOLVER and DEFAULT_SOLVER in COMPARE_SOLVERS
    res = saropt.solve(tiny_problem(0))
    assert res.solver == DEFAULT_SOLVER and res.status.has_solution
    assert saropt.solve(tiny_problem(0), budget="small").budget == "small"


def test_the_python_of_getting_started_runs(capsys):
    import re
    from pathlib import Path

    doc = Path(__file__).resolve().parent.parent / "docs" / "getting-started.md"
    blocks = re.findall(r"```python\n(.*?)```", doc.read_text(encoding="utf-8"), flags=re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, str(doc), "exec"), {"__name__": "getting_started"})
    first = capsys.readouterr().out.splitlines()[0].split()
    assert int(first[0]) > 0  # the built-in scenario calls the supervisor within 60 steps
