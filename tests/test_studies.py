"""Study files, the study runner (parallel, dask, resume) and the report, on tiny studies."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from saropt import cli
from saropt.errors import InputError
from saropt.registry import solver_names
from saropt.world.scenario import parse_scenario, read_yaml
from saropt.studies.cli import register_report, register_study
from saropt.studies.results import TIMING_COLUMNS, read_results
from saropt.studies.runner import run_study
from saropt.studies.spec import load_study, plan_runs

REPO = Path(__file__).resolve().parents[1]


def tiny_study(**over) -> dict:
    """A small study: 10 x 10 grid, 2 seeds, 10 steps, three fast controllers + cooperative."""
    data = {
        "name": "tiny",
        "base": {
            "name": "tiny",
            "grid": {"width": 10, "height": 10},
            "obstacles": {"random_count": 4},
            "initial_certainty": {"default": 0.1},
            "victims": {"random_count": 3, "placed": [{"position": [5, 5], "health": 25}]},
            "robots": [{"start": [1, 1], "perception_radius": 3, "eta": 0.1},
                       {"start": [3, 2], "perception_radius": 2.5, "eta": 0.3}],
            "solver": "local",
            "supervisor": {"tau_int": 5, "horizon": 3, "budget": "small"},
        },
        "seeds": {"start": 1, "count": 2},
        "steps": 10,
        "controllers": ["selfish", "acs", "exhaustive", "cooperative"],
    }
    data.update(over)
    return data


def write_study(folder: Path, data: dict, name: str = "study.yaml") -> Path:
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture
def saropt_main(monkeypatch):
    """saropt.cli.main with the study and report subcommands (registered here if the CLI lacks them)."""
    names = {getattr(f, "__name__", "") for f in cli._EXTRA_COMMANDS}
    if "register_study" not in names:
        monkeypatch.setattr(cli, "_EXTRA_COMMANDS", [*cli._EXTRA_COMMANDS, register_study, register_report])
    return cli.main


def table(out: Path, timing: bool = False) -> list[tuple]:
    """results.csv rows as tuples, without the timing columns unless asked."""
    rows = read_results(out)
    cols = [c for c in rows[0] if timing or c not in TIMING_COLUMNS] if rows else []
    return [tuple(r[c] for c in cols) for r in rows]


# --- validation --------------------------------------------------------------------------------


@pytest.mark.parametrize("change, needle", [
    ({"colour": "red"}, "colour"),
    ({"seeds": {"start": 0, "count": 0}}, "seeds"),
    ({"seeds": [1, 1]}, "seeds"),
    ({"seeds": "many"}, "seeds"),
    ({"controllers": ["selfish", "greedy"]}, "controllers"),
    ({"solvers": ["milp", "gurobi"]}, "solvers"),
    ({"steps": 0}, "steps"),
    ({"time_limit_s": -1}, "time_limit_s"),
    ({"offline": {"solvers": ["milp"], "time_limits_s": [1.0], "extra": 1}}, "offline.extra"),
    ({"offline": {"solvers": ["local"], "budgets": ["huge"]}}, "offline.budgets"),
    ({"offline": {"solvers": ["local"], "budgets": ["small", "small"]}}, "offline.budgets"),
    ({"offline": {"solvers": ["local"], "max_per_run": 0}}, "offline.max_per_run"),
    ({"offline": {"solvers": ["local"], "from_solver": "search"}}, "offline.from_solver"),
    ({"solvers": ["local"], "scenarios": [{"name": "x", "solvers": ["search"]}]}, "scenarios.0.solvers"),
    ({"scenarios": [{"name": "x", "solvers": ["local"]}]}, "scenarios.0.solvers"),
    ({"base": "no_such_scenario.yaml"}, "base"),
    ({"scenarios": [{"name": "x", "overrides": {"robots": [{"start": [20, 1], "perception_radius": 3,
                                                            "eta": 0.1}]}}]}, "robots.0.start"),
    ({"scenarios": [{"name": "bad name/"}]}, "scenarios.0.name"),
])
def test_invalid_study_names_the_key(tmp_path, capsys, saropt_main, change, needle):
    path = write_study(tmp_path, tiny_study(**change))
    assert saropt_main(["study", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists()


def test_shipped_study_files_are_valid():
    files = sorted(f for f in (REPO / "studies").rglob("*.yaml") if "scenarios" not in f.parts)
    assert {f.name for f in files} >= {"paper_random.yaml", "solvers.yaml", "sensitivity.yaml",
                                       *(f"case{k}.yaml" for k in range(1, 6)),
                                       *(f"case{k}_seeds.yaml" for k in range(1, 6))}
    for f in files:
        if f.name == "solvers.yaml" and not HAVE_PATHS:
            continue  # it runs the `paths` backend (test_solver_study_crosses_backends_and_budgets)
        tasks = plan_runs(load_study(f))
        assert len({t.name for t in tasks}) == len(tasks)
    for f in sorted((REPO / "studies" / "cases" / "scenarios").glob("*.yaml")):
        parse_scenario(read_yaml(f), str(f))  # the cases' scenario files are scenarios
    paper = plan_runs(load_study(REPO / "studies" / "paper_random.yaml"))
    assert {t.steps for t in paper} == {300} and {t.seed for t in paper} == set(range(1, 21))
    full = {"general-case", "general-case-paper"}
    assert len([t for t in paper if t.scenario in full]) == 2 * 20 * 5
    faults = [t for t in paper if t.scenario not in full]
    assert {t.controller for t in faults} == {"cooperative"} and len(faults) == 2 * 20
    assert {t.scenario_data.get("profile", "saropt") for t in paper} == {"saropt", "paper"}


BACKENDS = {"paths", "milp", "hybrid", "scip", "relax", "nlp", "pattern", "search", "local"}
HAVE_PATHS = "paths" in solver_names()


@pytest.mark.skipif(not HAVE_PATHS, reason="studies/solvers.yaml runs the `paths` backend, "
                    "which is not registered in this tree")
def test_solver_study_crosses_backends_and_budgets():
    study = load_study(REPO / "studies" / "solvers.yaml")
    tasks = plan_runs(study)
    assert len(study.seeds) >= 10 and {t.controller for t in tasks} == {"cooperative"}
    budgets = {t.scenario: parse_scenario(t.scenario_data).supervisor.budget for t in tasks}
    assert budgets == {"small": "small", "default": "default", "large": "large"}
    for scn in budgets:
        ran = {t.solver for t in tasks if t.scenario == scn}
        assert ran == (BACKENDS if scn == "default" else BACKENDS - {"local"}), scn
    assert all("time_limit_s" not in (t.scenario_data.get("supervisor") or {}) for t in tasks)
    assert {t.name.rsplit("/", 1)[0] for t in tasks if t.dump_dir} == {"default/cooperative-local"}
    off = study.offline
    assert set(off.solvers) == BACKENDS and off.budgets == ["small", "default", "large"]
    assert off.time_limits_s is None


def test_sensitivity_study_varies_one_thing_at_a_time():
    study = load_study(REPO / "studies" / "sensitivity.yaml")
    names = [n for n, _, _ in study.scenarios]
    assert names[0] == "baseline" and len(study.seeds) == 20 and study.steps == 300
    assert {"ev-linear", "rho-unit", "planner-yen", "supervisor-pattern", "budget-small",
            "tau-int-15", "obstacles-50", "horizon-4"} <= set(names)
    base = {n: d for n, _, d in study.scenarios}["baseline"]
    for name, scn, data in study.scenarios[1:]:
        changed = {k for k in set(data) | set(base) if data.get(k) != base.get(k) and k != "name"}
        assert len(changed) == 1 or changed == {"solver", "supervisor"}, (name, changed)
        assert study.borrow.get(name, "baseline") == "baseline"
    tasks = plan_runs(study)
    assert {t.controller for t in tasks if t.scenario == "tau-int-15"} == {"cooperative"}
    assert len({t.scenario for t in tasks}) == len(names)


def test_case_seed_studies_run_the_papers_walk_over_20_seeds():
    for k in range(1, 6):
        study = load_study(REPO / "studies" / "cases" / f"case{k}_seeds.yaml")
        assert len(study.seeds) == 20
        for _, scn, _ in study.scenarios:
            assert scn.victims.stay_probability == 0.6
        assert {s.profile for _, s, _ in study.scenarios} == {"saropt", "paper"}
        one = load_study(REPO / "studies" / "cases" / f"case{k}.yaml")
        assert [s.name for _, s, _ in one.scenarios] == [f"case{k}", f"case{k}-paper"]


@pytest.mark.parametrize("change, needle", [
    ({"scenarios": [{"name": "a"}, {"name": "b", "controllers": ["pure_mpc"]}]}, "scenarios.1.controllers"),
    ({"scenarios": [{"name": "a", "borrow": "b"}, {"name": "b"}]}, "scenarios.0.borrow"),
])
def test_invalid_variants_name_the_key(tmp_path, change, needle):
    with pytest.raises(InputError, match=needle.replace(".", r"\.")):
        load_study(write_study(tmp_path, tiny_study(**change)))


def test_variant_controllers_and_borrow_reach_the_plan(tmp_path):
    data = tiny_study(scenarios=[{"name": "a"},
                                 {"name": "b", "controllers": ["selfish"], "borrow": "a",
                                  "overrides": {"supervisor": {"tau_int": 3}}}])
    study = load_study(write_study(tmp_path, data))
    tasks = plan_runs(study)
    assert {t.controller for t in tasks if t.scenario == "b"} == {"selfish"}
    assert len([t for t in tasks if t.scenario == "a"]) == 4 * 2
    out = tmp_path / "out"
    assert run_study(study, out, progress=False, n_seeds=1, steps=3).ok
    plan = json.loads((out / "study.json").read_text())
    assert plan["borrow"] == {"b": "a"} and plan["scenario_controllers"] == {"b": ["selfish"]}


def test_plan_crosses_solvers_only_where_used(tmp_path):
    study = load_study(write_study(tmp_path, tiny_study(solvers=["local", "search"],
                                                        seeds=[4, 7, 9])))
    tasks = plan_runs(study, n_seeds=2, steps=5)
    names = [t.name for t in tasks]
    assert len(names) == len(set(names)) == (3 + 2) * 2
    assert {t.seed for t in tasks} == {4, 7} and {t.steps for t in tasks} == {5}
    assert {t.solver for t in tasks if t.controller != "cooperative"} == {"-"}
    assert "tiny/cooperative-search/seed007" in names and "tiny/acs/seed004" in names
    assert all(t.scenario_data["supervisor"]["budget"] == "small" for t in tasks)


# --- running -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny study run once in this process (jobs 1): its folder and results table."""
    folder = tmp_path_factory.mktemp("ref")
    data = tiny_study(scenarios=[{"name": "plain"},
                                 {"name": "crowded", "overrides": {"victims": {"random_count": 6}}}])
    study = load_study(write_study(folder, data))
    out = folder / "out"
    res = run_study(study, out, jobs=1, progress=False)
    assert res.ok, res.failures
    return study, out


@pytest.mark.slow
@pytest.mark.xdist_group("study-reference")
def test_every_run_exactly_once(reference):
    study, out = reference
    rows = read_results(out)
    planned = {t.name for t in plan_runs(study)}
    assert sorted(r["run_dir"] for r in rows) == sorted(planned)
    assert len(rows) == 2 * 4 * 2
    for r in rows:
        folder = out / r["run_dir"]
        for f in ("metrics.json", "timeseries.csv", "trajectories.csv", "final_state.npz",
                  "certainty.png", "paths.png", "run.json"):
            assert (folder / f).is_file(), (folder, f)
        m = json.loads((folder / "metrics.json").read_text())
        assert (m["controller"], m["seed"], m["steps"]) == (r["controller"], int(r["seed"]), 10)
        assert r["solver"] == ("local" if r["controller"] == "cooperative" else "-")
    crowded = [r for r in rows if r["scenario"] == "crowded"]
    assert {r["victims_total"] for r in crowded} == {"7"}


@pytest.mark.slow
@pytest.mark.xdist_group("study-reference")
def test_jobs_two_gives_the_same_table(reference, tmp_path):
    study, out = reference
    out2 = tmp_path / "jobs2"
    res = run_study(study, out2, jobs=2, progress=False)
    assert res.ok and res.ran == len(table(out))
    assert table(out2) == table(out)


@pytest.mark.slow
@pytest.mark.xdist_group("study-reference")
def test_dask_executor_gives_the_same_table(reference, tmp_path):
    pytest.importorskip("dask.distributed")
    study, out = reference
    out2 = tmp_path / "dask"
    try:
        res = run_study(study, out2, jobs=2, executor="dask", progress=False)
    except (OSError, TimeoutError) as exc:  # pragma: no cover - no local cluster possible here
        pytest.skip(f"dask LocalCluster cannot start here: {exc}")
    assert res.ok, res.failures
    assert table(out2) == table(out)


@pytest.mark.slow
@pytest.mark.xdist_group("study-reference")
def test_existing_output_needs_resume(reference, capsys, saropt_main, tmp_path):
    study, out = reference
    before = (out / "results.csv").read_bytes()
    assert saropt_main(["study", study.source, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "--resume" in err
    assert (out / "results.csv").read_bytes() == before


def test_resume_runs_only_what_is_missing(tmp_path, saropt_main, capsys):
    path = write_study(tmp_path, tiny_study(controllers=["selfish", "acs", "exhaustive"], plots=False))
    out = tmp_path / "out"
    assert saropt_main(["study", str(path), "--out", str(out), "--quiet"]) == 0
    full = table(out)
    marks = {p: p.stat().st_mtime_ns for p in out.glob("*/*/*/run.json")}
    # an interruption: one run lost, a half-written one left behind, results.csv stale
    lost = out / "tiny" / "acs" / "seed002"
    for f in lost.iterdir():
        f.unlink()
    lost.rmdir()
    stale = out / "tiny" / "selfish" / ".tmp-seed001-deadbeef"
    stale.mkdir()
    (stale / "metrics.json").write_text("{half")
    (out / "results.csv").write_text("garbage\n")
    assert saropt_main(["study", str(path), "--out", str(out), "--resume", "--quiet"]) == 0
    assert table(out) == full
    assert not stale.exists()
    assert lost.is_dir()
    for p, mtime in marks.items():
        if p.parent != lost:
            assert p.stat().st_mtime_ns == mtime, f"{p.parent} was run again"
    # resuming with other settings is refused instead of mixing runs
    assert saropt_main(["study", str(path), "--out", str(out), "--resume", "--steps", "5"]) == 2
    assert "--steps" in capsys.readouterr().err


def _stored(out: Path) -> set[Path]:
    """Run folders under their final names (a worker's temporary ``.tmp-*`` folder is not one)."""
    return {p.parent for p in out.glob("*/*/*/run.json") if not p.parent.name.startswith(".")}


@pytest.mark.slow
def test_killed_study_resumes_cleanly(tmp_path):
    """SIGKILL a study process midway: no half-written run survives, --resume completes it."""
    data = tiny_study(controllers=["selfish", "acs", "exhaustive"], seeds={"start": 0, "count": 6},
                      steps=80, plots=False)
    path = write_study(tmp_path, data)
    out = tmp_path / "out"
    harness = tmp_path / "harness.py"
    harness.write_text(
        "import sys\nfrom saropt import cli\n"
        "from saropt.studies.cli import register_report, register_study\n"
        "if 'register_study' not in {getattr(f, '__name__', '') for f in cli._EXTRA_COMMANDS}:\n"
        "    cli._EXTRA_COMMANDS.extend([register_study, register_report])\n"
        "if __name__ == '__main__':\n    sys.exit(cli.main(sys.argv[1:]))\n")
    cmd = [sys.executable, str(harness), "study", str(path), "--out", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300  # an upper bound: the loop ends when a run is stored
    while time.monotonic() < deadline and proc.poll() is None:
        if _stored(out):
            break
        time.sleep(0.01)
    assert proc.poll() is None, "the study ended before it could be interrupted"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    for folder in out.glob("*/*/seed*"):  # every run under its final name is complete
        assert (folder / "run.json").is_file(), folder
    done_before = _stored(out)
    planned = [t.name for t in plan_runs(load_study(path))]
    assert 1 <= len(done_before) < len(planned)
    assert subprocess.run([*cmd, "--resume"], check=False, timeout=120).returncode == 0
    rows = read_results(out)
    assert sorted(r["run_dir"] for r in rows) == sorted(planned)
    assert not list(out.rglob(".tmp-*"))
    assert done_before <= {out / r["run_dir"] for r in rows}


def test_offline_section_dumps_problems(tmp_path):
    data = tiny_study(controllers=["cooperative", "selfish"], seeds=[3], steps=6, plots=False,
                      offline={"solvers": ["local"], "budgets": ["small", "large"],
                               "time_limits_s": [0.1, 0.5]})
    study = load_study(write_study(tmp_path, data))
    out = tmp_path / "out"
    res = run_study(study, out, progress=False)
    assert res.ok
    plan = json.loads((out / "study.json").read_text())
    assert plan["offline"]["problem_dirs"] == ["tiny/cooperative-local/seed003/problems"]
    assert plan["offline"]["time_limits_s"] == [0.1, 0.5]
    assert plan["offline"]["budgets"] == ["small", "large"]
    calls = int(read_results(out)[0]["supervisor_calls"])
    assert calls > 0
    assert len(list((out / plan["offline"]["problem_dirs"][0]).glob("*.npz"))) == calls
    assert not (out / "tiny" / "selfish" / "seed003" / "problems").exists()
    # the opt-in wall clocks are crossed with the budgets: 2 x 2 settings per problem
    assert res.offline.computed and res.offline.problems == calls and res.offline.settings == 4
    rows = _csv_rows(out / "offline" / "compare.csv")
    assert len(rows) == 4 * calls
    assert {(r["budget"], r["time_limit_s"]) for r in rows} == {
        (b, t) for b in ("small", "large") for t in ("0.1", "0.5")}


# --- the offline step --------------------------------------------------------------------------


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _without(rows: list[dict[str, str]], columns) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if k not in columns} for r in rows]


def budget_study(**over) -> dict:
    """The tiny world, cooperative only, with search and pattern at budgets small and default
    and local (no budget) in `default` only; local's problems solved offline."""
    base = dict(tiny_study()["base"], supervisor={"tau_int": 5, "horizon": 3})
    data = tiny_study(
        name="budgets", base=base, controllers=["cooperative"], seeds=[1, 2], steps=8,
        plots=False, solvers=["search", "pattern", "local"],
        scenarios=[{"name": "small", "overrides": {"supervisor": {"budget": "small"}},
                    "solvers": ["search", "pattern"]},
                   {"name": "default", "overrides": {"supervisor": {"budget": "default"}}}],
        offline={"from_solver": "local", "solvers": ["local", "search", "pattern"],
                 "budgets": ["small", "default"], "max_per_run": 2})
    data.update(over)
    return data


@pytest.fixture(scope="module")
def budgets_run(tmp_path_factory):
    """The budget study run once (one job): its file and output folder."""
    folder = tmp_path_factory.mktemp("budgets")
    path = write_study(folder, budget_study())
    out = folder / "out"
    res = run_study(load_study(path), out, progress=False)
    assert res.ok, res.failures
    assert res.offline is not None and res.offline.computed
    return path, out


def test_select_evenly_keeps_first_and_last():
    from saropt.studies.offline import select_evenly

    items = list(range(10))
    assert select_evenly(items, None) == items and select_evenly(items, 12) == items
    assert select_evenly(items, 2) == [0, 9] and select_evenly(items, 1) == [4]
    assert select_evenly(items, 4) == [0, 3, 6, 9]
    assert select_evenly([], 3) == []


@pytest.mark.xdist_group("study-budgets")
def test_offline_step_solves_the_dumped_problems(budgets_run):
    from saropt.output import manifest_problems

    _, out = budgets_run
    plan = json.loads((out / "study.json").read_text())
    assert plan["offline"]["problem_dirs"] == [f"default/cooperative-local/seed00{k}/problems"
                                               for k in (1, 2)]
    info = json.loads((out / "offline" / "offline.json").read_text())
    problems = [p["file"] for p in info["problems"]]
    for d in plan["offline"]["problem_dirs"]:  # at most 2 of each run: its first and last
        dumped = sorted(p.name for p in (out / d).glob("problem_*.npz"))
        assert dumped, d
        mine = [p.rsplit("/", 1)[1] for p in problems if p.startswith(d + "/")]
        assert mine == ([dumped[0], dumped[-1]] if len(dumped) > 1 else dumped)
    assert manifest_problems(out / "offline") == []
    rows = _csv_rows(out / "offline" / "compare.csv")
    assert len(rows) == len(problems) * 3 * 2 and [r["problem"] for r in rows[::6]] == problems
    for p in problems:
        mine = [r for r in rows if r["problem"] == p]
        assert {(r["solver"], r["budget"]) for r in mine} == {
            (s, b) for s in ("local", "search", "pattern") for b in ("small", "default")}
        best = max(float(r["objective"]) for r in mine)
        assert all(float(r["best_objective"]) == best for r in mine)
        assert {r["status"] for r in mine if r["solver"] == "local"} == {"feasible"}
    summary = _csv_rows(out / "offline" / "compare_summary.csv")
    assert len(summary) == 6 and all(int(r["problems"]) == len(problems) for r in summary)
    local = [r for r in summary if r["solver"] == "local"]
    assert local[0]["mean_fraction_of_best_J"] == local[1]["mean_fraction_of_best_J"]


@pytest.mark.slow
@pytest.mark.xdist_group("study-budgets")
def test_offline_step_repeats_and_resume_keeps_it(budgets_run, tmp_path):
    from saropt.studies.offline import SUMMARY_TIME_COLUMNS, TIME_COLUMNS

    path, out = budgets_run
    stamp = (out / "offline" / "compare.csv").stat().st_mtime_ns
    res = run_study(load_study(path), out, resume=True, progress=False)
    assert res.ok and res.ran == 0 and res.offline.kept and not res.offline.computed
    assert (out / "offline" / "compare.csv").stat().st_mtime_ns == stamp
    out2 = tmp_path / "again"  # the same study again, now on two worker processes
    assert run_study(load_study(path), out2, jobs=2, progress=False).ok
    for name, timing in (("compare.csv", TIME_COLUMNS), ("compare_summary.csv", SUMMARY_TIME_COLUMNS)):
        a, b = _csv_rows(out / "offline" / name), _csv_rows(out2 / "offline" / name)
        assert a and set(timing) <= set(a[0]) and _without(a, timing) == _without(b, timing), name
    fp = [json.loads((d / "offline" / "offline.json").read_text())["fingerprint"] for d in (out, out2)]
    assert fp[0] == fp[1]


@pytest.mark.slow
def test_offline_step_follows_the_runs_on_resume(tmp_path, capsys, saropt_main):
    path = write_study(tmp_path, budget_study())
    out = tmp_path / "out"
    assert saropt_main(["study", str(path), "--out", str(out), "--seeds", "1", "--quiet"]) == 0
    first = json.loads((out / "offline" / "offline.json").read_text())["problems"]
    assert {p["file"].split("/")[2] for p in first} == {"seed001"}
    # more seeds: the stored comparison covers fewer problems and is computed again
    assert saropt_main(["study", str(path), "--out", str(out), "--resume"]) == 0
    captured = capsys.readouterr()
    assert "covers other problems" in captured.err and "solved now" in captured.out
    now = json.loads((out / "offline" / "offline.json").read_text())["problems"]
    assert now[:len(first)] == first and {p["file"].split("/")[2] for p in now} == {"seed001", "seed002"}
    # a damaged comparison is set aside and computed again, identical
    table_before = _csv_rows(out / "offline" / "compare.csv")
    with open(out / "offline" / "compare.csv", "a", encoding="utf-8") as fh:
        fh.write("garbage\n")
    assert saropt_main(["study", str(path), "--out", str(out), "--resume", "--quiet"]) == 0
    assert "offline comparison is damaged" in capsys.readouterr().err
    assert len(list(out.glob(".damaged-offline-*"))) == 1
    from saropt.studies.offline import TIME_COLUMNS

    assert _without(_csv_rows(out / "offline" / "compare.csv"), TIME_COLUMNS) == \
        _without(table_before, TIME_COLUMNS)
    # other offline settings: refused, nothing changed
    edited = write_study(tmp_path, budget_study(offline=dict(budget_study()["offline"],
                                                             budgets=["default"])), "edited.yaml")
    assert saropt_main(["study", str(edited), "--out", str(out), "--resume"]) == 2
    assert "other offline settings" in capsys.readouterr().err
    assert not list(out.glob(".tmp-*"))


@pytest.mark.slow
def test_offline_step_waits_for_failed_runs(tmp_path, monkeypatch):
    """A study whose runs failed stores no offline comparison; --resume then makes it."""
    from saropt.studies import execute

    real = execute._simulate_into

    def failing(task, tmp):
        if task.name.endswith("seed002"):
            raise RuntimeError("injected for the test")
        return real(task, tmp)

    path = write_study(tmp_path, budget_study())
    out = tmp_path / "out"
    monkeypatch.setattr(execute, "_simulate_into", failing)
    res = run_study(load_study(path), out, progress=False)
    assert not res.ok and not (out / "offline").exists()
    assert not res.offline.computed and "not stored" in res.offline.reason
    monkeypatch.setattr(execute, "_simulate_into", real)
    res = run_study(load_study(path), out, resume=True, progress=False)
    assert res.ok and res.offline.computed and (out / "offline" / "compare.csv").is_file()


@pytest.mark.xdist_group("study-budgets")
def test_report_joins_closed_loop_and_offline(budgets_run, saropt_main):
    import numpy as np

    _, out = budgets_run
    assert saropt_main(["report", str(out), "--quiet"]) == 0
    rep = out / "report"
    md = (rep / "report.md").read_text()
    section = md.split("## What a better supervisor buys", 1)[1].split("\n## ", 1)[0]
    assert "### Budget `small` (scenario `small`)" in section
    assert section.index("Budget `small`") < section.index("Budget `default`")
    assert (rep / "supervisor_value.png").read_bytes()[:4] == b"\x89PNG"
    summary = {(r["solver"], r["budget"]): r for r in _csv_rows(out / "offline" / "compare_summary.csv")}
    results = read_results(out)
    work = {scn: {r["solver"]: float(r["offline_median_work"])
                  for r in _csv_rows(rep / f"supervisor_value_{scn}.csv")} for scn in ("small", "default")}
    assert (work["small"]["search"], work["default"]["search"]) == (10, 100)  # each budget its own
    for scn in ("small", "default"):
        rows = {r["solver"]: r for r in _csv_rows(rep / f"supervisor_value_{scn}.csv")}
        assert set(rows) == {"search", "pattern", "local"}
        for solver, r in rows.items():
            off = summary[(solver, scn)]
            assert float(r["j_over_best_j"]) == pytest.approx(float(off["mean_fraction_of_best_J"]),
                                                              rel=1e-5)
            assert r["share_proved"] == f"{float(off['share_proved']):.6g}"
            assert float(r["offline_median_work"]) == float(off["median_work"])
            src = "default" if solver == "local" else scn
            assert r["closed_loop_from"] == src
            runs = [x for x in results if x["scenario"] == src and x["solver"] == solver]
            final = [float(x["final_certainty_percent"]) for x in runs]
            assert int(r["runs"]) == len(runs) == 2
            assert float(r["final_certainty_mean"]) == pytest.approx(np.mean(final), rel=1e-5)
            assert float(r["final_certainty_ci_low"]) <= float(r["final_certainty_mean"]) \
                <= float(r["final_certainty_ci_high"])
            assert int(r["supervisor_calls"]) == sum(int(x["supervisor_calls"]) for x in runs)
            # the markdown row shows the joined numbers of the CSV
            line = next(ln for ln in section.split("### Budget")[1 + (scn == "default")].splitlines()
                        if ln.startswith(f"| {solver}"))
            assert f"{float(off['mean_fraction_of_best_J']):.4f}" in line
            assert f"{np.mean(final):.2f} [" in line
            assert ("(runs of `default`)" in line) == (solver == "local" and scn == "small")


# --- report ------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.xdist_group("study-reference")
def test_report_writes_tables_figures_and_markdown(reference, saropt_main):
    _, out = reference
    assert saropt_main(["report", str(out), "--quiet"]) == 0
    rep = out / "report"
    for name in ("certainty_over_time", "rise_times", "victims", "detections", "detection_summary",
                 "decision_time", "conflicts", "supervisor", "claims"):
        assert (rep / f"{name}.csv").is_file(), name
    for scn in ("plain", "crowded"):
        for fig in ("certainty", "victims", "decision_time", "conflicts"):
            png = rep / f"{fig}_{scn}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
    md = (rep / "report.md").read_text()
    assert "certainty_plain.png" in md and "claims" in md.lower()
    with open(rep / "victims.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {(r["scenario"], r["label"]) for r in rows} == {
        (s, c) for s in ("plain", "crowded") for c in ("selfish", "acs", "exhaustive", "cooperative")}
    assert all(r["runs"] == "2" for r in rows)


@pytest.mark.slow
def test_report_of_a_case(tmp_path, saropt_main):
    base = tiny_study()["base"]
    base = dict(base, obstacles={"cells": [[4, 4]]},
                victims={"stay_probability": 1.0, "placed": [{"position": [3, 3], "health": 20},
                                                             {"position": [8, 8], "health": 60}]})
    data = tiny_study(name="case-tiny", base=base, seeds=[0], steps=8,
                      controllers=["selfish", "cooperative"])
    study = load_study(write_study(tmp_path, data))
    out = tmp_path / "out"
    assert run_study(study, out, progress=False).ok
    assert saropt_main(["report", str(out), "--quiet"]) == 0
    rep = out / "report"
    assert (rep / "case_paths_tiny.png").read_bytes()[:4] == b"\x89PNG"
    with open(rep / "case_detections_tiny.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {(r["label"], r["victim"]) for r in rows} == {
        (c, v) for c in ("selfish", "cooperative") for v in ("v1", "v2")}
    for r in rows:  # a detected victim was visited, an undetected one not
        assert (r["detection_step"] != "") == (int(r["visits"]) > 0), r
        assert float(r["initial_health"]) in (20.0, 60.0)
    assert "Paths and detections" in (rep / "report.md").read_text()


def test_report_of_a_missing_study_is_an_input_error(tmp_path, saropt_main, capsys):
    assert saropt_main(["report", str(tmp_path)]) == 2
    assert "results.csv" in capsys.readouterr().err


# --- hardening: damaged runs, orphans, the report's run status ---------------------------------


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (from /proc)."""
    parents: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            parents[int(d.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parents.items() if pp == p]
        out.update(kids)
        todo.extend(kids)
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


def _study_cmd(path: Path, out: Path, *flags: str) -> list[str]:
    code = "import sys; from saropt.cli import main; sys.exit(main(sys.argv[1:]))"
    return [sys.executable, "-c", code, "study", str(path), "--out", str(out), "--quiet", *flags]


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killed_main_process_leaves_no_worker(tmp_path, sig):
    """kill -9 (or SIGTERM) of a study's main process: its pool workers go (within 2 min), no
    run is stored after the kill, and --resume then gives every planned run exactly once."""
    data = tiny_study(controllers=["selfish", "acs", "exhaustive"], seeds={"start": 0, "count": 6},
                      steps=80, plots=False)
    path = write_study(tmp_path, data)
    out = tmp_path / "out"
    proc = subprocess.Popen(_study_cmd(path, out, "--jobs", "2"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300  # an upper bound: the loop ends when a run is stored
    workers: set[int] = set()
    while time.monotonic() < deadline and proc.poll() is None:
        workers |= _descendants(proc.pid)
        if _stored(out) and len(workers) >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the study ended before it could be killed"
    workers |= _descendants(proc.pid)
    assert workers
    os.kill(proc.pid, sig)
    proc.wait(timeout=60)
    stored_at_kill = _stored(out)
    deadline = time.monotonic() + 120  # an upper bound: the loop ends when they are gone
    while time.monotonic() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.2)
    assert not [w for w in workers if _alive(w)], "workers outlived the study's main process"
    assert _stored(out) == stored_at_kill  # nothing stored since
    planned = [t.name for t in plan_runs(load_study(path))]
    assert 1 <= len(stored_at_kill) < len(planned)
    assert subprocess.run(_study_cmd(path, out, "--resume", "--jobs", "2"), timeout=300).returncode == 0
    rows = read_results(out)
    assert sorted(r["run_dir"] for r in rows) == sorted(planned)
    assert not list(out.rglob(".tmp-*"))


def _damage_metrics(folder: Path, **values) -> None:
    from saropt.output import write_manifest

    m = json.loads((folder / "metrics.json").read_text())
    m.update(values)
    (folder / "metrics.json").write_text(json.dumps(m))
    write_manifest(folder)  # a consistent manifest: only the content check can tell


@pytest.mark.slow
def test_damaged_stored_runs_are_set_aside_and_run_again(tmp_path, saropt_main, capsys):
    path = write_study(tmp_path, tiny_study(controllers=["selfish", "acs"], plots=False))
    out = tmp_path / "out"
    assert saropt_main(["study", str(path), "--out", str(out), "--quiet"]) == 0
    full = table(out)
    _damage_metrics(out / "tiny" / "acs" / "seed001", final_certainty_percent=999)
    traj = out / "tiny" / "selfish" / "seed002" / "trajectories.csv"
    traj.write_text(traj.read_text()[:100])  # truncated, manifest now stale
    (out / "tiny" / "selfish" / "seed001" / "run.json").write_text("{half")
    capsys.readouterr()
    assert saropt_main(["report", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    for name in ("tiny/acs/seed001", "tiny/selfish/seed002", "tiny/selfish/seed001"):
        assert f"run {name} is damaged" in err, err
    md = (out / "report" / "report.md").read_text()
    top = md.split("## ", 1)[0]
    assert "Runs: 1 of 4 planned runs finished." in top
    assert "final_certainty_percent 999" in top and "trajectories.csv" in top
    assert "1 finished runs" in md
    assert saropt_main(["study", str(path), "--out", str(out), "--resume", "--quiet"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "damaged" in line]
    assert len(lines) == 3 and all("set aside as" in line and "runs again" in line for line in lines)
    assert table(out) == full  # every run exactly once, as before the damage
    assert len(list(out.glob("tiny/*/.damaged-seed*"))) == 3
    assert saropt_main(["report", str(out), "--quiet"]) == 0
    assert "Runs: 4 of 4 planned runs finished." in (out / "report" / "report.md").read_text()


def test_report_lists_failed_and_missing_runs_first(tmp_path, saropt_main, capsys):
    import shutil

    path = write_study(tmp_path, tiny_study(controllers=["selfish", "acs"], plots=False))
    out = tmp_path / "out"
    assert saropt_main(["study", str(path), "--out", str(out), "--quiet"]) == 0
    shutil.rmtree(out / "tiny" / "acs" / "seed002")
    shutil.rmtree(out / "tiny" / "selfish" / "seed001")
    (out / "failures.json").write_text(json.dumps(
        [{"name": "tiny/selfish/seed001", "ok": False, "error": "RuntimeError: solver exploded"}]))
    assert saropt_main(["report", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "2 of 4 planned runs are not finished (1 failed)" in err
    top = (out / "report" / "report.md").read_text().split("## ", 1)[0]
    assert "Runs: 2 of 4 planned runs finished." in top
    assert "| tiny/selfish/seed001 | failed | RuntimeError: solver exploded |" in top
    assert "| tiny/acs/seed002 | missing |" in top


def test_runs_are_stored_by_the_main_process(tmp_path):
    """A worker's outcome carries its staged folder; storing it is the runner's (locked) step."""
    from saropt.studies.execute import execute_run, store_run

    study = load_study(write_study(tmp_path, tiny_study(controllers=["selfish"], seeds=[1],
                                                        plots=False)))
    task = plan_runs(study)[0]
    out = tmp_path / "out"
    res = execute_run(task, str(out))
    assert res.ok and res.staged and Path(res.staged).is_dir()
    assert not (out / task.name).exists()
    stored = store_run(res, out)
    assert stored.ok and not stored.skipped and (out / task.name / "manifest.json").is_file()
    again = execute_run(task, str(out))
    assert again.skipped and not again.staged


def test_report_of_a_paper_case_tells_its_story(tmp_path, saropt_main):
    """Case 1's file with a fast supervisor: the story's statements, seed by seed, and no verdicts."""
    data = {"name": "case1", "base": str(REPO / "studies" / "cases" / "scenarios" / "case1.yaml"),
            "scenarios": [{"name": "case1", "overrides": {"solver": "local",
                                                          "supervisor": {"budget": "small"}}}],
            "seeds": [0], "steps": 9, "controllers": ["selfish", "cooperative"], "plots": False}
    study = load_study(write_study(tmp_path, data))
    out = tmp_path / "out"
    assert run_study(study, out, progress=False).ok
    assert saropt_main(["report", str(out), "--quiet"]) == 0
    rep = out / "report"
    with open(rep / "case_stories_case1.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["label"] for r in rows} == {"selfish", "cooperative"}
    for r in rows:
        assert set(r) >= {"v1_both_at_3", "a1_v2", "narrative"}
        assert r["narrative"].startswith("detections:")
        folder = "cooperative-local" if r["label"] == "cooperative" else "selfish"
        det = json.loads((out / "case1" / folder / "seed000" / "metrics.json").read_text())
        v2_by_a1 = any(d["victim"] == 1 and d["robot"] == 0 for d in det["detections"])
        assert r["a1_v2"] == str(int(v2_by_a1))
    with open(rep / "claims.csv", newline="") as fh:
        claims = {r["key"]: r for r in csv.DictReader(fh)}
    assert {"case1_certainty", "case1_a1_v2", "case1_v2_found"} <= set(claims)
    assert {r["verdict"] for r in claims.values()} <= {"not tested", "frequency only"}
    md = (rep / "report.md").read_text()
    assert "The paper's story, seed by seed" in md and "single seed" in md
    assert "## Deviations from the paper" in md


def test_a_fresh_case_report_equals_the_one_rejudged_without_its_run_folders(tmp_path, saropt_main):
    """The claims are judged from the tables the report writes: a copy of a case study
    without its run folders, reported again, gives the same claims, comparisons and outcomes
    byte for byte and the same report.md but for the note that the run folders are gone."""
    import shutil

    base = {"solver": "local", "supervisor": {"budget": "small"}}
    data = {"name": "case1", "base": str(REPO / "studies" / "cases" / "scenarios" / "case1.yaml"),
            "scenarios": [{"name": "case1", "overrides": base}], "seeds": [0, 1], "steps": 6,
            "controllers": ["selfish", "cooperative"], "plots": False}
    out, copy = tmp_path / "out", tmp_path / "copy"
    assert run_study(load_study(write_study(tmp_path, data)), out, progress=False).ok
    assert saropt_main(["report", str(out), "--quiet"]) == 0
    shutil.copytree(out, copy)
    shutil.rmtree(copy / "case1")
    assert saropt_main(["report", str(copy), "--quiet"]) == 0
    for name in ("claims.csv", "comparisons.csv", "outcomes.csv", "case_stories_case1.csv"):
        assert (out / "report" / name).read_bytes() == (copy / "report" / name).read_bytes(), name
    fresh, again = ((d / "report" / "report.md").read_text().split("\n\n") for d in (out, copy))
    note = [p for p in again if p.startswith("*The run folders of this study are not kept")]
    assert len(note) == 1 and [p for p in again if p not in note] == fresh
    with open(out / "report" / "outcomes.csv", newline="") as fh:
        assert {r["controller"] for r in csv.DictReader(fh) if r["gained"]} == {"selfish", "cooperative"}


def test_a_case_variant_is_judged_with_the_runs_it_borrows(tmp_path, saropt_main):
    """A cooperative-only variant of a case (as the layouts' ``-horizon-local``) gets the
    selfish runs of the scenario it borrows from: its claims compare with selfish."""
    base = {"solver": "local", "supervisor": {"budget": "small"}}
    data = {"name": "case1", "base": str(REPO / "studies" / "cases" / "scenarios" / "case1.yaml"),
            "scenarios": [{"name": "case1-L1", "overrides": base},
                          {"name": "case1-L1-horizon-local",
                           "overrides": {**base, "supervisor": {"budget": "small", "horizon": "local"}},
                           "controllers": ["cooperative"], "borrow": "case1-L1"}],
            "seeds": [0], "steps": 5, "controllers": ["selfish", "cooperative"], "plots": False}
    out = tmp_path / "out"
    assert run_study(load_study(write_study(tmp_path, data)), out, progress=False).ok
    assert not (out / "case1-L1-horizon-local" / "selfish").exists()
    assert saropt_main(["report", str(out), "--quiet"]) == 0
    rep = out / "report"
    with open(rep / "claims.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["where"] == "case 1 (case1-L1-horizon-local)"]
    story = next(r for r in rows if r["key"] == "case1_v2_found")
    assert "selfish" in story["measured"] and "cooperative" in story["measured"]
    md = (rep / "report.md").read_text()
    assert "are those of scenario `case1-L1`" in md
