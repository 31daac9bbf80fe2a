"""Work bounded before it starts, and native solvers that answer SIGTERM / Ctrl-C.

No test here measures time: the bounds are formulas of the input (asserted exactly),
and the interrupt tests use problems no solver finishes (market-split instances), so
the only way the child can print "interrupted" is by answering the signal.  Timeouts
only guard against hangs.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml
from conftest import small_scenario

from saropt.checks import size_problems
from saropt.cli import main
from saropt.errors import InputError
from saropt.limits import LIMITS, check_run_size, run_estimates, supervisor_parts
from saropt.world.scenario import load_scenario, parse_scenario

HANG_S = 600
REPO = Path(__file__).resolve().parent.parent


def write(tmp: Path, data, name: str = "s.yaml") -> str:
    p = tmp / name
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(p)


def wide(radius: float, horizon: int, size=(40, 25), robots: int = 1, steps: int = 10) -> dict:
    return {"name": "wide", "grid": {"width": size[0], "height": size[1]}, "steps": steps,
            "robots": [{"start": [i, 0], "perception_radius": radius, "eta": 0.2}
                       for i in range(robots)],
            "supervisor": {"horizon": horizon}, "controller": "cooperative", "solver": "milp"}


def test_the_supervisor_size_is_the_documented_formula():
    h, cells = 10, 150 * 150
    (part,) = supervisor_parts(h, cells, [8.0])
    assert part == (h + 1) * 21 ** 2 * math.pi * 64
    (clipped,) = supervisor_parts(30, 40 * 25, [50.0])
    assert clipped == 31 * 1000 * 1000  # both the reach and the scan clip to the grid


@pytest.mark.parametrize("command", ["validate", "solve"])
def test_a_runaway_supervisor_call_is_refused_up_front(tmp_path, capsys, command):
    f = write(tmp_path, wide(50.0, 30))
    args = [command, f] + (["--out", str(tmp_path / "o"), "--quiet"] if command == "solve" else [])
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "supervisor" in err and LIMITS["robot_size"].variable in err
    assert not (tmp_path / "o").exists()


def test_the_limit_is_overridable(tmp_path, capsys, monkeypatch):
    f = write(tmp_path, wide(50.0, 30))
    monkeypatch.setenv(LIMITS["robot_size"].variable, str(10 ** 9))
    assert main(["validate", f]) == 0, capsys.readouterr().err
    monkeypatch.setenv(LIMITS["robot_size"].variable, "lots")
    assert main(["validate", f]) == 2
    assert LIMITS["robot_size"].variable in capsys.readouterr().err


def test_a_controller_without_supervisor_has_no_supervisor_bound(tmp_path, capsys):
    d = wide(50.0, 30)
    d["controller"] = "selfish"
    assert main(["validate", write(tmp_path, d)]) == 0, capsys.readouterr().err


def test_a_huge_run_is_refused(tmp_path, capsys):
    d = wide(3.0, 3, size=(1000, 1000), robots=50, steps=100000)
    d["controller"] = "selfish"
    assert main(["validate", write(tmp_path, d)]) == 2
    assert LIMITS["run_work"].variable in capsys.readouterr().err


def test_legitimate_scenarios_are_accepted():
    files = sorted((REPO / "benchmarks" / "scenarios").glob("*.yaml"))
    files += sorted((REPO / "studies" / "cases" / "scenarios").glob("*.yaml"))
    assert files
    for f in files:
        scn = load_scenario(f)
        assert size_problems(scn) == [], f
    big = wide(8.0, 10, size=(150, 150), robots=20, steps=1000)
    assert size_problems(parse_scenario(big)) == []
    est = run_estimates(parse_scenario(big))
    assert est["robot_size"] * 10 <= LIMITS["robot_size"].default
    assert est["supervisor_size"] * 10 <= LIMITS["supervisor_size"].default


def test_every_study_of_the_repository_parses_within_the_bounds():
    from saropt.studies.spec import load_study

    files = sorted(p for p in (REPO / "studies").rglob("*.yaml") if "scenarios" not in p.parts)
    assert files
    for f in files:
        study = load_study(f)
        for name, scn, _ in study.scenarios:
            check_run_size(scn, name, study.steps)


def test_a_study_planning_millions_of_runs_is_refused_before_planning(tmp_path, capsys):
    variants = [{"name": f"v{k}", "overrides": {"seed": k}} for k in range(100)]
    study = {"name": "huge", "base": small_scenario(), "seeds": {"start": 0, "count": 100000},
             "controllers": ["selfish", "acs", "exhaustive"], "scenarios": variants}
    f = write(tmp_path, study)
    assert Path(f).stat().st_size < 20_000
    assert main(["study", f, "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert LIMITS["study_runs"].variable in err and "3e+07" in err
    assert not (tmp_path / "o").exists()


@pytest.fixture(scope="module")
def stored_run(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("hostile-render")
    f = write(root, small_scenario(steps=4))
    assert main(["solve", f, "--out", str(root / "run"), "--quiet", "--no-plots"]) == 0
    return root / "run"


def test_render_refuses_a_sensor_radius_beyond_the_schema(stored_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(stored_run, run)
    scn = json.loads((run / "scenario.json").read_text())
    scn["robots"][0]["perception_radius"] = 1e9
    (run / "scenario.json").write_text(json.dumps(scn))
    assert main(["render", str(run), "--quiet"]) == 2
    assert "perception_radius" in capsys.readouterr().err
    assert not (run / "animation.gif").exists()


def test_render_work_is_bounded(stored_run, tmp_path, capsys, monkeypatch):
    monkeypatch.setenv(LIMITS["render_work"].variable, "100")
    assert main(["render", str(stored_run), "--out", str(tmp_path / "a.gif"), "--quiet"]) == 2
    assert LIMITS["render_work"].variable in capsys.readouterr().err
    assert not (tmp_path / "a.gif").exists()


# --- native solvers answer signals --------------------------------------------------------

MARKET_SPLIT = textwrap.dedent('''
    import os, signal, sys
    import numpy as np

    def on_term(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    # Ctrl-C's KeyboardInterrupt even when started with SIGINT ignored (a background job)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    rng = np.random.default_rng(7)
    m, n = 6, 60  # market split: equalities no branch and bound settles in any useful time
    A = rng.integers(0, 100, size=(m, n))
    rhs = A.sum(axis=1) // 2
    KIND = sys.argv[1]
    if KIND == "highs":
        import highspy
        from saropt.solvers.interrupt import run_highs
        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("threads", 1)
        h.addVars(n, np.zeros(n), np.ones(n))
        h.changeColsIntegrality(n, np.arange(n), np.array([highspy.HighsVarType.kInteger] * n))
        for i in range(m):
            h.addRow(float(rhs[i]), float(rhs[i]), n, np.arange(n), A[i].astype(float))
        go = lambda: run_highs(h)
    else:
        from pyscipopt import Model, quicksum
        from saropt.solvers.interrupt import optimize_scip
        s = Model()
        s.hideOutput()
        x = [s.addVar(vtype="B") for _ in range(n)]
        for i in range(m):
            s.addCons(quicksum(int(A[i, j]) * x[j] for j in range(n)) == int(rhs[i]))
        go = lambda: optimize_scip(s)
    import time
    print("started", time.process_time(), flush=True)
    try:
        go()
        print("finished", flush=True)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
''')


def _cpu_seconds(pid: int) -> float:
    """User plus system CPU time of the process ``pid`` so far (from /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
@pytest.mark.parametrize("kind,module", [("highs", "highspy"), ("scip", "pyscipopt")])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_native_solvers_stop_on_a_signal(tmp_path, kind, module, sig):
    pytest.importorskip(module)
    script = tmp_path / "ms.py"
    script.write_text(MARKET_SPLIT)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, str(script), kind], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        word, cpu = proc.stdout.readline().split()
        assert word == "started"
        # wait until the child has computed one more CPU second: it is inside the native solve
        while proc.poll() is None and _cpu_seconds(proc.pid) < float(cpu) + 1.0:
            time.sleep(0.05)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=HANG_S)
    finally:
        proc.kill()
    assert out.strip() == "interrupted", (out, err)
    assert "Traceback" not in err


def test_a_5000_digit_number_in_a_run_file_is_exit_2(stored_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(stored_run, run)
    text = (run / "metrics.json").read_text()
    steps = json.loads(text)["steps"]
    (run / "metrics.json").write_text(text.replace(f'"steps": {steps}', '"steps": ' + "9" * 5000, 1))
    assert main(["render", str(run), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "metrics.json" in err and len(err.strip().splitlines()) == 1
