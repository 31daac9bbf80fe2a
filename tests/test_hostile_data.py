"""Hostile data files: a scenario or study file never runs code; YAML tricks are refused;
problems of the environment are exit 2 with one short line.

Every command here runs in a child process (``python -m saropt.cli``, the way a module in
the current folder could be imported) with a generous timeout that only guards a hang.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import small_scenario

import saropt
from saropt.cli import MAX_LINE, main
from saropt.errors import InputError
from saropt.registry import CONTROLLERS, SOLVERS, RegistryError, allow_plugin_imports

HANG_S = 600

MARKER_MODULE = '''
import pathlib
pathlib.Path(__file__).with_name("IMPORTED").write_text("code ran")
from saropt.solvers.warm import WarmStartSolver as Solver
from saropt.controllers.selfish import SelfishController as Controller
'''


def cli(args, cwd: Path, env_extra: dict | None = None, **kw) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "SAROPT_ALLOW_CODE_FROM_DATA"}
    env.update({"MPLBACKEND": "Agg", "OMP_NUM_THREADS": "1", **(env_extra or {})})
    return subprocess.run([sys.executable, "-m", "saropt.cli", *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=HANG_S, **kw)


def one_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err and len(lines[0]) <= MAX_LINE + 20, err
    return lines[0]


@pytest.fixture
def planted(tmp_path):
    """A folder holding a module that leaves a file behind when it is imported."""
    (tmp_path / "planted_mod.py").write_text(MARKER_MODULE)
    return tmp_path


def write(tmp: Path, data, name: str = "s.yaml") -> Path:
    p = tmp / name
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return p


# --- 1. names from data resolve only to what is registered --------------------------------


@pytest.mark.parametrize("command", ["validate", "solve"])
@pytest.mark.parametrize("key,value", [("solver", "planted_mod:Solver"),
                                       ("controller", "planted_mod:Controller"),
                                       ("solver", "this:Solver"),
                                       ("solver", "antigravity:X")])
def test_a_module_name_in_a_scenario_imports_nothing(planted, command, key, value):
    data = small_scenario(controller="cooperative", steps=2)
    data[key] = value
    f = write(planted, data)
    args = [command, f] + (["--out", planted / "o", "--quiet"] if command == "solve" else [])
    p = cli(args, planted)
    assert p.returncode == 2 and p.stdout == "", (p.stdout, p.stderr)
    line = one_line(p.stderr)
    assert key in line and "entry point" in line and "--allow-plugin-imports" in line
    assert not (planted / "IMPORTED").exists()
    assert not (planted / "o").exists()


def test_a_module_name_in_a_study_imports_nothing(planted):
    study = {"name": "s", "base": small_scenario(), "seeds": [1], "steps": 2,
             "controllers": ["selfish", "planted_mod:Controller"]}
    p = cli(["study", write(planted, study), "--out", planted / "o", "--quiet"], planted)
    assert p.returncode == 2
    assert "controllers" in one_line(p.stderr)
    assert not (planted / "IMPORTED").exists() and not (planted / "o").exists()


def test_the_opt_in_imports_and_says_so(planted):
    data = small_scenario(controller="cooperative", steps=2, solver="planted_mod:Solver")
    f = write(planted, data)
    p = cli(["validate", f, "--allow-plugin-imports"], planted)
    assert p.returncode == 0, p.stderr
    assert (planted / "IMPORTED").exists()
    (planted / "IMPORTED").unlink()
    p = cli(["validate", f], planted, {"SAROPT_ALLOW_CODE_FROM_DATA": "1"})
    assert p.returncode == 0, p.stderr
    assert (planted / "IMPORTED").exists()


@pytest.mark.parametrize("key,value", [("controller", "saropt.controllers.base:Controller"),
                                       ("solver", "saropt.solvers.base:Solver")])
def test_abstract_classes_are_refused_by_validate_and_solve_alike(tmp_path, key, value, capsys):
    data = small_scenario(controller="cooperative", steps=2)
    data[key] = value
    f = str(write(tmp_path, data))
    with allow_plugin_imports():
        assert main(["validate", f]) == 2
        v = capsys.readouterr().err
        assert main(["solve", f, "--out", str(tmp_path / "o"), "--quiet"]) == 2
        s = capsys.readouterr().err
    assert "abstract" in v and "abstract" in s and key in v and key in s
    assert not (tmp_path / "o").exists()


def test_python_callers_keep_classes_and_registered_names(monkeypatch):
    monkeypatch.delenv("SAROPT_ALLOW_CODE_FROM_DATA", raising=False)
    from saropt.controllers.selfish import SelfishController
    from saropt.solvers.warm import WarmStartSolver

    class Mine(WarmStartSolver):
        name = "mine_hostile"

    saropt.register_solver("mine_hostile", Mine)
    try:
        r = saropt.run(small_scenario(controller="cooperative", steps=3), solver="mine_hostile")
        assert r.metrics["solver"] == "mine_hostile"
        r = saropt.run(small_scenario(steps=3), controller=SelfishController)
        assert r.metrics["steps"] == 3
    finally:
        SOLVERS.unregister("mine_hostile")
    with pytest.raises(RegistryError, match="not imported"):
        CONTROLLERS.get_class("saropt.controllers.selfish:SelfishController")


def test_a_backend_bug_in_its_constructor_is_not_an_input_error():
    from saropt.registry import make_solver
    from saropt.solvers.warm import WarmStartSolver

    class Buggy(WarmStartSolver):
        name = "buggy_hostile"

        def __init__(self, **kw):
            raise TypeError("a bug of the backend")

    with pytest.raises(TypeError, match="a bug of the backend"):
        make_solver(Buggy)
    with pytest.raises(InputError, match="supervisor.solver_options.bogus"):
        make_solver("local", {"bogus": 1})


# --- 2. YAML ---------------------------------------------------------------------------------

BASE = "grid: {width: 12, height: 10}\nrobots: [{start: [0, 0], perception_radius: 2, eta: 0.5}]\n"


@pytest.mark.parametrize("text,needle", [
    ("# note\r%YAML 1.1\r---\rsteps: 1:10\r" + BASE.replace("\n", "\r"), "%YAML 1.1"),
    ("# note\r\n%YAML 1.1\r\n---\r\nsteps: 1:10\r\n" + BASE.replace("\n", "\r\n"), "%YAML 1.1"),
    ("# note\u2028%YAML 1.1\n---\n" + BASE, "%YAML 1.1"),
    ("size: &g {width: 12, height: 10}\ngrid:\n  <<: *g\n"
     "robots: [{start: [0, 0], perception_radius: 2, eta: 0.5}]\n", "merge key"),
    (BASE + "victims: {<<: {random_count: 2}}\n", "merge key"),
    (BASE + "seed: " + "9" * 5000 + "\n", "digits"),
    (BASE + "name: " + "x" * 100_000 + "\n", "name"),
    (BASE + "steps: !!python/object/apply:os.system [true]\n", "broken YAML"),
])
def test_yaml_tricks_exit_2_with_one_line(tmp_path, capsys, text, needle):
    f = tmp_path / "s.yaml"
    f.write_bytes(text.encode())
    assert main(["validate", str(f)]) == 2
    line = one_line(capsys.readouterr().err)
    assert needle in line


def test_a_cr_only_file_without_directive_still_reads_yaml_1_2(tmp_path, capsys):
    f = tmp_path / "s.yaml"
    f.write_bytes((BASE + "name: 'off'\n").replace("\n", "\r").encode())
    assert main(["validate", str(f)]) == 0, capsys.readouterr().err


# --- 6. the environment ---------------------------------------------------------------------


def test_closed_stdout_is_exit_2(tmp_path):
    p = subprocess.run(f"'{sys.executable}' -m saropt.cli schema >&-", shell=True, cwd=tmp_path,
                       capture_output=True, text=True, timeout=HANG_S)
    assert p.returncode == 2
    assert "stdout" in one_line(p.stderr)


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_full_stdout_is_exit_2(tmp_path):
    with open("/dev/full", "w") as full:
        p = subprocess.run([sys.executable, "-m", "saropt.cli", "schema"], stdout=full,
                           stderr=subprocess.PIPE, text=True, cwd=tmp_path, timeout=HANG_S)
    assert p.returncode == 2
    assert "no space" in one_line(p.stderr)


def test_ascii_output_with_a_non_ascii_path_is_exit_2(tmp_path):
    d = tmp_path / "d\u00e9"
    d.mkdir()
    f = write(d, small_scenario())
    p = cli(["validate", f], tmp_path, {"PYTHONIOENCODING": "ascii"})
    assert p.returncode == 2
    assert "PYTHONIOENCODING" in one_line(p.stderr)


@pytest.mark.parametrize("args", [["solve", "--seed", "9" * 5000], ["solve", "--steps", "9" * 5000],
                                  ["--frobnicate" + "x" * 100_000]])
def test_huge_flag_values_give_one_short_line(tmp_path, capsys, monkeypatch, args):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    one_line(capsys.readouterr().err)
    assert not (tmp_path / "saropt-out").exists()
