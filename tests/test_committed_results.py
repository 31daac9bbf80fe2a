"""The committed study results reproduce at this code: one run of each study, re-run, gives its row.

The run is simulated again from the study file and its results.csv row compared with
the committed one, field by field, apart from the timing fields (wall time and mean
decision time depend on the machine).
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from saropt.studies.execute import execute_run, store_run
from saropt.studies.results import cell, read_row
from saropt.studies.spec import load_study, plan_runs

REPO = Path(__file__).resolve().parent.parent
RESULTS = REPO / "studies" / "results"
TIMING = {"mean_decision_time_s", "mean_decision_cpu_s", "wall_time_s"}

# The layout studies with committed results, each with a cooperative run to re-run beside
# its cheapest selfish one.
COMMITTED_LAYOUTS = {1: "case1-L1-horizon-local/cooperative-paths/seed001",
                     2: "case2-L1-paper-restarts/cooperative-pattern/seed001",
                     3: "case3-L1-horizon-local/cooperative-paths/seed001",
                     5: "case5-L1-horizon-local/cooperative-paths/seed001"}

# (committed folder, study file, a run of it: cheap ones, one per profile where there are two)
CASES = [
    ("paper_random", "paper_random.yaml", "general-case/cooperative-paths/seed001"),
    ("paper_random", "paper_random.yaml", "general-case-paper/selfish/seed002"),
    ("solvers", "solvers.yaml", "default/cooperative-paths/seed004"),
    ("solvers", "solvers.yaml", "small/cooperative-pattern/seed008"),
    ("sensitivity", "sensitivity.yaml", "ev-linear/selfish/seed003"),
    ("sensitivity", "sensitivity.yaml", "horizon-4/cooperative-paths/seed001"),
    ("finding", "finding.yaml", "coop-every-3/cooperative-paths/seed002"),
] + [(f"cases/case{k}{kind}", f"cases/case{k}{kind}.yaml", None)
     for k in range(1, 6) for kind in ("", "_seeds")] + [
    ("cases/case4_layouts", "cases/layouts/case4_layouts.yaml", None)] + [
    (f"cases/case{k}_layouts", f"cases/layouts/case{k}_layouts.yaml", run)
    for k, coop in COMMITTED_LAYOUTS.items() for run in (None, coop)]


def committed_rows(folder: str) -> dict[str, dict[str, str]]:
    path = RESULTS / folder / "results.csv"
    if not path.is_file():
        pytest.skip(f"{path} is not committed yet")
    with open(path, newline="", encoding="utf-8") as fh:
        return {r["run_dir"]: r for r in csv.DictReader(fh)}


@pytest.mark.slow
@pytest.mark.parametrize("folder,study_file,run", CASES)
def test_a_committed_run_reproduces_its_row(tmp_path, folder, study_file, run):
    rows = committed_rows(folder)
    study = load_study(REPO / "studies" / study_file)
    tasks = {t.name: t for t in plan_runs(study)}
    if run is None:  # the cheapest run of the study: a selfish one
        run = sorted(n for n in rows if "/selfish/" in n)[0]
    assert run in tasks and run in rows
    outcome = store_run(execute_run(tasks[run], str(tmp_path)), tmp_path)
    assert outcome.ok, outcome.error
    again = {k: cell(v) for k, v in read_row(tmp_path, run).items()}
    want = rows[run]
    diff = {k: (want[k], again[k]) for k in want if k not in TIMING and want[k] != again.get(k)}
    assert not diff, f"{folder} {run}: committed vs now {diff}"
