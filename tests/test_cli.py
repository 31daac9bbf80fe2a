"""The command line: outputs, exit codes, one-line errors, determinism of the files."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from conftest import small_scenario

from saropt.cli import main


def write(tmp_path, data, name="s.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return str(p)


def run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_writes_the_output_contract(tmp_path, capsys):
    f = write(tmp_path, small_scenario())
    out = tmp_path / "out"
    code, _, err = run(["solve", f, "--out", str(out), "--quiet"], capsys)
    assert code == 0, err
    for name in ("metrics.json", "timeseries.csv", "trajectories.csv", "final_state.npz",
                 "certainty.png", "paths.png", "victims.csv"):
        assert (out / name).is_file(), name
    m = json.loads((out / "metrics.json").read_text())
    for key in ("controller", "solver", "seed", "steps", "final_certainty_percent", "rise_times",
                "victims_found", "victims_deceased", "detections", "conflict_steps",
                "supervisor_calls", "supervisor_failures", "mean_decision_time_s"):
        assert key in m
    assert set(m["rise_times"]) == {"50", "70", "80", "85", "90"}
    traj = np.loadtxt(out / "trajectories.csv", delimiter=",", skiprows=1, dtype=int)
    assert traj.shape == ((m["steps"] + 1) * 2, 4)
    with np.load(out / "final_state.npz") as npz:
        assert npz["certainty"].shape == (12, 10) and npz["obstacles"].dtype == bool
    ts = (out / "timeseries.csv").read_text().splitlines()
    assert ts[0] == ("step,total_certainty,certainty_percent,victims_found,victims_deceased,"
                     "decision_time_s,conflict")
    assert len(ts) == m["steps"] + 2


def test_flags_override_the_file_and_same_seed_same_files(tmp_path, capsys):
    f = write(tmp_path, small_scenario())
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        assert run(["solve", f, "--out", str(d), "--quiet", "--steps", "7", "--seed", "11",
                    "--controller", "acs", "--no-plots"], capsys)[0] == 0
    m = json.loads((a / "metrics.json").read_text())
    assert (m["steps"], m["seed"], m["controller"]) == (7, 11, "acs")
    assert (a / "trajectories.csv").read_bytes() == (b / "trajectories.csv").read_bytes()
    assert (a / "victims.csv").read_bytes() == (b / "victims.csv").read_bytes()
    strip = lambda p: [line.rsplit(",", 2)[0] for line in p.read_text().splitlines()]
    assert strip(a / "timeseries.csv") == strip(b / "timeseries.csv")


def _bad(tmp_path, capsys, argv, needle):
    code, out, err = run(argv, capsys)
    assert code == 2, (out, err)
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert needle in lines[0], lines[0]


@pytest.mark.parametrize(
    "mutate,needle",
    [
        (lambda d: d["robots"][0].update(eta=0), "robots.0.eta"),
        (lambda d: d["robots"][0].update(eta=1.01), "robots.0.eta"),
        (lambda d: d["robots"][1].update(start=[5, 5]), "robots.1.start"),
        (lambda d: d["robots"][1].update(start=[50, 5]), "robots.1.start"),
        (lambda d: d["victims"]["placed"][0].update(position=[8, 2]), "victims.placed.0.position"),
        (lambda d: d.update(wind=3), "wind"),
        (lambda d: d.update(solver="nope"), "solver"),
        (lambda d: d.update(controller="nope"), "controller"),
        (lambda d: d["grid"].update(width=0), "grid.width"),
    ],
)
def test_malformed_scenarios_exit_2_with_one_line(tmp_path, capsys, mutate, needle):
    data = small_scenario()
    mutate(data)
    _bad(tmp_path, capsys, ["solve", write(tmp_path, data), "--quiet", "--out", str(tmp_path / "o")],
         needle)
    _bad(tmp_path, capsys, ["validate", write(tmp_path, data)], needle)


def test_broken_empty_and_missing_files(tmp_path, capsys):
    _bad(tmp_path, capsys, ["solve", write(tmp_path, "grid: {width: 3\n robots: ["), "--quiet"],
         "broken YAML")
    _bad(tmp_path, capsys, ["solve", write(tmp_path, ""), "--quiet"], "empty")
    _bad(tmp_path, capsys, ["solve", str(tmp_path / "nowhere.yaml"), "--quiet"], "no such file")
    _bad(tmp_path, capsys, ["solve", str(tmp_path), "--quiet"], "directory")


def test_bad_flags(tmp_path, capsys):
    f = write(tmp_path, small_scenario())
    _bad(tmp_path, capsys, ["solve", f, "--solver", "gurobi", "--quiet"], "solver")
    _bad(tmp_path, capsys, ["solve", f, "--controller", "greedy", "--quiet"], "controller")
    _bad(tmp_path, capsys, ["solve", f, "--steps", "-1", "--quiet"], "steps")
    _bad(tmp_path, capsys, ["solve", f, "--steps", "ten", "--quiet"], "--steps")
    _bad(tmp_path, capsys, ["frobnicate"], "invalid choice")
    (tmp_path / "afile").write_text("keep me")
    _bad(tmp_path, capsys, ["solve", f, "--quiet", "--out", str(tmp_path / "afile")], "--out")
    assert (tmp_path / "afile").read_text() == "keep me"


def test_validate_schema_solvers(tmp_path, capsys):
    code, out, _ = run(["validate", write(tmp_path, small_scenario())], capsys)
    assert code == 0 and "valid" in out
    code, out, _ = run(["schema"], capsys)
    assert code == 0 and "properties" in json.loads(out)
    code, out, _ = run(["solvers"], capsys)
    assert code == 0 and "milp" in out and "search" in out


def test_final_map_recomputed_from_the_files(tmp_path, capsys):
    """1 - z0 * prod sigma_i over trajectories.csv equals final_state.npz to 1e-9 (3 robots)."""
    from saropt.world.sensor import Sensor, sigma_field

    data = small_scenario(steps=30, controller="selfish")
    data["robots"].append({"start": [6, 2], "perception_radius": 4.2, "eta": 0.7})
    f = write(tmp_path, data)
    out = tmp_path / "o"
    assert run(["solve", f, "--out", str(out), "--quiet", "--no-plots"], capsys)[0] == 0
    traj = np.loadtxt(out / "trajectories.csv", delimiter=",", skiprows=1, dtype=int)
    with np.load(out / "final_state.npz") as npz:
        final, c0, obst = npz["certainty"], npz["initial_certainty"], npz["obstacles"]
    z = 1 - c0
    for step, robot, x, y in traj:
        r = data["robots"][robot]
        z *= sigma_field(z.shape, (x, y), Sensor(r["perception_radius"], r["eta"]))
    np.testing.assert_allclose(final, 1 - z, atol=1e-9)
    assert not obst[traj[:, 2], traj[:, 3]].any()


# --- a CLI that explains itself (issue 10, item 5) and its schema (item 6) ---------------------

REPO = __import__("pathlib").Path(__file__).resolve().parents[1]


def test_version(capsys):
    from saropt import __version__

    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"saropt {__version__}"


@pytest.mark.parametrize("command", ["solve", "validate", "schema", "solvers", "compare", "study",
                                     "report"])
def test_every_help_has_defaults_and_an_example(command, capsys):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "examples:" in text and f"saropt {command}" in text.split("examples:", 1)[1]
    if command == "compare":
        from saropt.world.names import COMPARE_SOLVERS

        assert f"(default: {','.join(COMPARE_SOLVERS)})" in text
        assert "paths" in COMPARE_SOLVERS and "scip" not in COMPARE_SOLVERS
        assert "(default: default)" in text and "--budgets" in text
    if command == "study":
        assert "(default: 1)" in text and "(default: local)" in text
    assert "(default: None)" not in text and "(default: False)" not in text


def test_help_says_each_default_once_and_solvers_fit_80_columns(capsys):
    with pytest.raises(SystemExit):
        main(["render", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "1..50 (default: 10)" in text and "(default 10)" not in text
    for command in ("schema", "solvers"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        out = capsys.readouterr().out
        assert len(out.split("\n\n")) >= 3, out  # usage, a description, options
    assert main(["solvers"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines and max(len(line) for line in lines) <= 80
    assert any(line.startswith("paths ") for line in lines)


def test_unknown_name_suggests_the_closest(tmp_path, capsys):
    f = write(tmp_path, small_scenario(steps=1))
    assert main(["solve", f, "--controller", "coop", "--out", str(tmp_path / "o")]) == 2
    assert "unknown controller 'coop'; did you mean 'cooperative'?" in capsys.readouterr().err
    assert main(["solve", f, "--solver", "mlp", "--controller", "cooperative",
                 "--out", str(tmp_path / "o")]) == 2
    assert "did you mean 'milp'?" in capsys.readouterr().err


def test_unknown_flag_is_not_prefixed_twice(capsys):
    assert main(["--frobnicate"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("saropt: error: unrecognized arguments") and "saropt: saropt" not in err


def test_summary_names_a_solver_only_for_controllers_that_use_one(tmp_path, capsys):
    f = write(tmp_path, small_scenario(steps=3))
    assert main(["solve", f, "--out", str(tmp_path / "a"), "--no-plots"]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert head == "small: selfish, seed 5, 3 steps", head
    assert main(["solve", f, "--out", str(tmp_path / "b"), "--no-plots",
                 "--controller", "cooperative"]) == 0
    assert capsys.readouterr().out.splitlines()[0] == "small: cooperative (local), seed 5, 3 steps"
    assert main(["validate", f]) == 0
    assert capsys.readouterr().out.rstrip().endswith("controller selfish)")


def test_compare_reports_statuses_bounds_counts_and_overrun(tmp_path, capsys):
    import csv

    data = small_scenario(controller="cooperative", solver="local", steps=10)
    data["supervisor"]["tau_int"] = 0
    f = write(tmp_path, data)
    assert main(["solve", f, "--out", str(tmp_path / "o"), "--quiet", "--no-plots",
                 "--dump-problems", str(tmp_path / "p")]) == 0
    n = len(list((tmp_path / "p").glob("*.npz")))
    assert n > 0
    assert main(["compare", str(tmp_path / "p"), "--solvers", "local,search", "--time-limit",
                 "0.05", "--out", str(tmp_path / "c.csv"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "opt" in out and "budget" in out and "fail" in out and "overrun" in out
    with open(tmp_path / "c_summary.csv", newline="") as fh:
        rows = {r["solver"]: r for r in csv.DictReader(fh)}
    for r in rows.values():
        parts = [int(r[c]) for c in ("optimal", "feasible", "budget_reached", "failed")]
        assert sum(parts) == int(r["problems"]) == n
        assert int(r["gap_problems"]) <= n and int(r["fraction_problems"]) <= n
        assert float(r["max_overrun_s"]) >= 0
    assert rows["local"]["share_with_bound"] == "0.0"  # neither backend gives a bound
    assert rows["local"]["gap_problems"] == "0" and rows["local"]["mean_gap_to_best_bound"] == ""


def _properties(schema: dict):
    """(where, name, property) for every property of every object in ``schema``."""
    stack = [("Scenario", schema)] + list(schema.get("$defs", {}).items())
    for where, node in stack:
        for name, prop in node.get("properties", {}).items():
            yield where, name, prop


# Options models whose fields still lack descriptions: HighsParameters lives in
# solvers/highs_engine.py, owned by other work.  This set must become empty; an entry that
# gained its description fails the test.
UNDESCRIBED: set[str] = set()


def test_every_schema_property_has_a_description(capsys):
    assert main(["schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    props = list(_properties(schema))
    assert len(props) > 50
    missing = {f"{w}.{n}" for w, n, p in props if not p.get("description")}
    assert missing - UNDESCRIBED == set(), sorted(missing - UNDESCRIBED)
    assert UNDESCRIBED - missing == set(), f"remove from UNDESCRIBED: {sorted(UNDESCRIBED - missing)}"


def test_readme_key_list_names_only_schema_keys():
    from saropt.errors import known_keys
    from saropt.world.inputs import load_yaml_text
    from saropt.world.scenario import scenario_schema

    text = (REPO / "README.md").read_text()
    block = text.split("### Scenario keys", 1)[1].split("```yaml", 1)[1].split("```", 1)[0]
    data = load_yaml_text(block, "README.md")
    schema = scenario_schema()
    named: list[str] = []

    def walk(node, loc):
        if isinstance(node, dict):
            allowed = known_keys(schema, loc)
            for key, value in node.items():
                if key == "...":  # a placeholder for "see the schema"
                    continue
                where = ".".join(str(p) for p in (*loc, key))
                assert key in allowed, f"README names {where}, which the schema does not have"
                named.append(where)
                walk(value, (*loc, key))
        elif isinstance(node, list):
            for k, item in enumerate(node):
                walk(item, (*loc, k))

    walk(data, ())
    assert set(known_keys(schema, ())) <= {n.split(".")[0] for n in named}  # every top-level key
