"""Solvers and controllers from outside the package: "module:Class", registration, entry points."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

import saropt
from saropt.errors import InputError
from saropt.registry import CONTROLLERS, SOLVERS, RegistryError, allow_plugin_imports
from conftest import small_scenario

PLUGIN = textwrap.dedent('''
    """A solver and a controller defined outside saropt."""
    import numpy as np

    from saropt.controllers.base import Controller, Decision
    from saropt.solvers.base import SearchOutcome, Solver, SolverOptions


    class StayOptions(SolverOptions):
        max_rounds: int = 1


    class StaySolver(Solver):
        """Proposes that every robot stays; the template keeps the better of that and the warm start."""

        name = "stay_plugin"
        Options = StayOptions
        budgets = {"small": {}, "default": {}, "large": {}}
        work_unit = "rounds"

        def _search(self, problem, ctx):
            stay = [np.asarray(s, dtype=int).reshape(1, 2) for s in problem.starts]
            return SearchOutcome(candidates=[stay], work=1)


    class BrokenSolver(StaySolver):
        """A backend with a bug: the AttributeError must propagate, never count as a failure."""

        name = "broken_plugin"

        def _search(self, problem, ctx):
            return problem.no_such_attribute


    class StillController(Controller):
        """Every robot stays where it is."""

        name = "still_plugin"

        def decide(self, view):
            return Decision(paths=tuple(np.asarray(p, dtype=int).reshape(1, 2) for p in view.positions))
''')


@pytest.fixture
def plugin_dir(tmp_path, monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    (site / "saropt_demo_plugin.py").write_text(PLUGIN)
    dist = site / "saropt_demo_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: saropt-demo-plugin\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[saropt.solvers]\nstayer = saropt_demo_plugin:StaySolver\n\n"
        "[saropt.controllers]\nstill = saropt_demo_plugin:StillController\n")
    monkeypatch.syspath_prepend(str(site))
    yield site
    sys.modules.pop("saropt_demo_plugin", None)


def coop(**over) -> dict:
    return small_scenario(controller="cooperative", steps=12, supervisor={"tau_int": 0, "horizon": 3},
                          **over)


def test_module_class_names_are_refused_without_the_opt_in(plugin_dir, monkeypatch):
    monkeypatch.delenv("SAROPT_ALLOW_CODE_FROM_DATA", raising=False)
    with pytest.raises(InputError, match="SAROPT_ALLOW_CODE_FROM_DATA"):
        saropt.run(coop(solver="saropt_demo_plugin:StaySolver"))
    assert "saropt_demo_plugin" not in sys.modules


def test_module_class_solver_runs_in_the_closed_loop(plugin_dir):
    with allow_plugin_imports():
        r = saropt.run(coop(solver="saropt_demo_plugin:StaySolver"))
    assert r.metrics["solver"] == "saropt_demo_plugin:StaySolver"
    assert r.supervisor_calls > 0 and r.supervisor_failures == 0
    assert {s["solver"] for s in r.metrics["solver_stats"]} == {"stay_plugin"}


def test_registered_class_and_instance_run(plugin_dir):
    import saropt_demo_plugin as plug

    saropt.register_solver("stay_registered", plug.StaySolver)
    try:
        assert "stay_registered" in SOLVERS.names()
        with pytest.raises(RegistryError, match="already registered"):
            saropt.register_solver("stay_registered", plug.StaySolver)
        r = saropt.run(coop(), solver="stay_registered")
        assert r.metrics["solver"] == "stay_registered" and r.supervisor_calls > 0
    finally:
        SOLVERS.unregister("stay_registered")
    r = saropt.run(coop(), solver=plug.StaySolver())
    assert r.metrics["solver"] == "stay_plugin" and r.supervisor_calls > 0
    r = saropt.run(coop(), controller=plug.StillController)
    assert (r.positions == r.positions[0]).all()


def test_entry_points_are_discovered(plugin_dir):
    assert "stayer" in SOLVERS.names() and "still" in CONTROLLERS.names()
    assert SOLVERS.get_class("stayer").name == "stay_plugin"
    r = saropt.run(coop(), controller="still")
    assert (r.positions == r.positions[0]).all()


def test_a_class_of_the_wrong_kind_is_refused(plugin_dir):
    with pytest.raises(InputError, match="not a subclass"):
        saropt.register_solver("wrong", "saropt_demo_plugin:StillController")
        SOLVERS.get_class("wrong")
    SOLVERS.unregister("wrong")
    with allow_plugin_imports(), pytest.raises(InputError, match="cannot be loaded"):
        saropt.run(coop(), solver="saropt_demo_plugin:NoSuchClass")


def test_a_bug_in_a_plugin_propagates(plugin_dir):
    import saropt_demo_plugin as plug

    with pytest.raises(AttributeError, match="no_such_attribute"):
        saropt.run(coop(), solver=plug.BrokenSolver)


def _cli(args, site: Path, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]),
           "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-m", "saropt.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=300)


@pytest.mark.slow
def test_plugins_run_in_saropt_solve_and_compare(plugin_dir, tmp_path):
    for solver in ("saropt_demo_plugin:StaySolver", "stayer"):
        f = tmp_path / f"s-{solver.replace(':', '-')}.yaml"
        f.write_text(yaml.safe_dump(coop(solver=solver)))
        out = tmp_path / f"out-{solver.replace(':', '-')}"
        dump = tmp_path / f"dump-{solver.replace(':', '-')}"
        p = _cli(["solve", str(f), "--quiet", "--no-plots", "--out", str(out),
                  "--dump-problems", str(dump), "--allow-plugin-imports"], plugin_dir, tmp_path)
        assert p.returncode == 0, p.stderr
        m = json.loads((out / "metrics.json").read_text())
        assert m["solver"] == solver and m["supervisor_calls"] > 0
        assert {s["solver"] for s in m["solver_stats"]} == {"stay_plugin"}
    p = _cli(["compare", str(dump), "--solvers", "stayer,local", "--out", str(tmp_path / "cmp")],
             plugin_dir, tmp_path)
    assert p.returncode == 0, p.stderr
    assert "stayer" in p.stdout
