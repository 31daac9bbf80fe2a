"""Cooperative and pure-MPC controllers in closed loop: faults, statistics, move rules."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from conftest import small_scenario
from numpy.testing import assert_allclose
from saropt.registry import available_solvers

from saropt.cli import main
from saropt.errors import InputError
from saropt.world.scenario import parse_scenario
from saropt.world.sensor import Sensor, sigma_field
from saropt.simulation import simulate


def coop(**over):
    data = small_scenario(controller="cooperative", solver="search", steps=20)
    data["supervisor"] = {"tau_int": 3, "horizon": 3, "budget": "small"}
    data["robots"][1]["start"] = [3, 2]      # close to robot 0: conflicts from the start
    data.update(over)
    return data


def test_supervisor_down_all_run_equals_selfish(tmp_path):
    down = coop(faults={"supervisor_down": [[0, 1000]]})
    selfish = coop(controller="selfish")
    outs = []
    for name, data in (("down", down), ("selfish", selfish)):
        f = tmp_path / f"{name}.yaml"
        f.write_text(yaml.safe_dump(data))
        assert main(["solve", str(f), "--out", str(tmp_path / name), "--quiet", "--no-plots"]) == 0
        outs.append(tmp_path / name)
    a, b = outs
    assert (a / "trajectories.csv").read_bytes() == (b / "trajectories.csv").read_bytes()
    assert (a / "victims.csv").read_bytes() == (b / "victims.csv").read_bytes()
    drop_time = lambda p: [r.split(",")[:5] + r.split(",")[6:] for r in p.read_text().splitlines()]
    assert drop_time(a / "timeseries.csv") == drop_time(b / "timeseries.csv")
    ma, mb = (json.loads((d / "metrics.json").read_text()) for d in outs)
    assert ma["supervisor_calls"] == 0 and ma["conflict_steps"] == mb["conflict_steps"] > 0
    with np.load(a / "final_state.npz") as x, np.load(b / "final_state.npz") as y:
        assert (x["certainty"] == y["certainty"]).all()


def test_every_solver_error_leaves_the_local_paths():
    scn = parse_scenario(coop(faults={"solver_error_rate": 1.0}))
    rec = simulate(scn)
    selfish = simulate(parse_scenario(coop(controller="selfish")))
    assert len(rec.supervisor_calls) == int(rec.conflict.sum()) > 0
    assert all(c.failed and "injected" in c.message for c in rec.supervisor_calls)
    assert (rec.positions == selfish.positions).all()


def test_down_windows_only_skip_their_steps():
    rec = simulate(parse_scenario(coop(faults={"supervisor_down": [[1, 5]]})))
    steps = {c.step for c in rec.supervisor_calls}
    assert not steps & set(range(1, 6))
    assert steps == {k for k in range(6, 21) if rec.conflict[k]}


def _recompute(rec):
    z = rec.layout.z0.copy()
    for k in range(rec.positions.shape[0]):
        for i, r in enumerate(rec.scenario.robots):
            z *= sigma_field(z.shape, tuple(rec.positions[k, i]), Sensor(r.perception_radius, r.eta))
    return 1 - z


def _closed_loop_solvers():
    fast = ["search", "local", "pattern", "milp", "hybrid", "scip", "relax", "nlp"]
    return [s for s in fast if s in available_solvers()]


@pytest.mark.solver
@pytest.mark.parametrize("solver", _closed_loop_solvers())
def test_cooperative_closed_loop_with_each_backend(solver):
    data = coop(solver=solver, steps=8)
    data["victims"]["placed"] = [{"position": [2, 3], "health": 15}, {"position": [4, 1], "health": 40}]
    rec = simulate(parse_scenario(data))
    assert_allclose(1 - rec.final_z, _recompute(rec), atol=1e-9)
    p = rec.positions
    assert (np.abs(np.diff(p, axis=0)).max(axis=2) <= 1).all()
    assert not rec.layout.obstacles[p[..., 0], p[..., 1]].any()
    assert len(rec.supervisor_calls) == int(rec.conflict.sum()) > 0
    for c in rec.supervisor_calls:
        assert c.solver == solver and c.time_s >= 0 and c.status
        assert not c.failed, c.message
        assert c.objective is not None and c.objective >= c.warm_objective - 1e-9


def test_pure_mpc_calls_every_step():
    rec = simulate(parse_scenario(coop(controller="pure_mpc", steps=6)))
    assert [c.step for c in rec.supervisor_calls] == list(range(1, 7))
    assert (np.abs(np.diff(rec.positions, axis=0)).max(axis=2) <= 1).all()
    assert not any(c.failed for c in rec.supervisor_calls)


def test_dump_problems_and_compare(tmp_path, capsys):
    f = tmp_path / "c.yaml"
    f.write_text(yaml.safe_dump(coop(steps=4)))
    dump = tmp_path / "dump"
    assert main(["solve", str(f), "--out", str(tmp_path / "o"), "--quiet", "--no-plots",
                 "--dump-problems", str(dump)]) == 0
    files = sorted(dump.glob("*.npz"))
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert len(files) == m["supervisor_calls"] > 0
    assert main(["compare", str(dump), "--solvers", "local,search", "--budgets", "small,default",
                 "--quiet"]) == 0
    table = (dump / "compare.csv").read_text().splitlines()
    assert len(table) == 1 + 2 * 2 * len(files)
    header = table[0].split(",")
    rows = [dict(zip(header, line.split(","))) for line in table[1:]]
    assert {(r["solver"], r["budget"]) for r in rows} == {
        (s, b) for s in ("local", "search") for b in ("small", "default")}
    assert all(r["time_limit_s"] == "" and r["status"] for r in rows)
    assert {r["work"] for r in rows if r["solver"] == "search" and r["budget"] == "small"} == {"10"}
    assert main(["compare", str(dump), "--solvers", "search", "--time-limit", "0.05,0.1",
                 "--quiet", "--out", str(tmp_path / "timed.csv")]) == 0
    timed = (tmp_path / "timed.csv").read_text().splitlines()
    assert len(timed) == 1 + 2 * len(files)
    assert main(["compare", str(dump), "--budgets", "huge"]) == 2
    assert "--budgets" in capsys.readouterr().err
    assert main(["compare", str(dump), "--solvers", "local,gurobi"]) == 2
    assert "gurobi" in capsys.readouterr().err


def test_cooperative_is_reproducible_with_an_iteration_budget():
    """An explicit iteration budget (solver_options) repeats exactly, like the presets."""
    data = coop(steps=10)
    data["supervisor"].update(solver_options={"max_iterations": 30})
    a, b = (simulate(parse_scenario(data)) for _ in range(2))
    assert len(a.supervisor_calls) > 0
    assert all(c.work == 30 for c in a.supervisor_calls)
    assert (a.positions == b.positions).all()
    assert [c.objective for c in a.supervisor_calls] == [c.objective for c in b.supervisor_calls]


def test_time_limit_is_passed_to_the_solver_and_solver_options_win():
    from saropt.registry import build_controller

    data = coop()
    data["supervisor"].update(time_limit_s=0.5)
    ctrl = build_controller(parse_scenario(data), np.random.default_rng(0))
    assert ctrl.supervisor.solver.options.time_limit_s == 0.5
    assert ctrl.supervisor.solver.budget == "small"
    data["supervisor"].update(solver_options={"time_limit_s": 2.0, "max_iterations": 7})
    ctrl = build_controller(parse_scenario(data), np.random.default_rng(0))
    assert ctrl.supervisor.solver.options.time_limit_s == 2.0
    assert ctrl.supervisor.solver.options.max_iterations == 7
    data["supervisor"].update(solver_options={"max_iteration": 7})
    with pytest.raises(InputError, match=r"supervisor\.solver_options\.max_iteration"):
        build_controller(parse_scenario(data), np.random.default_rng(0))


def _outputs_without_timing(out):
    """trajectories.csv, timeseries.csv without decision_time_s, metrics.json without timing."""
    traj = (out / "trajectories.csv").read_bytes()
    lines = (out / "timeseries.csv").read_text().splitlines()
    col = lines[0].split(",").index("decision_time_s")
    series = [",".join(v for k, v in enumerate(line.split(",")) if k != col) for line in lines]
    metrics = json.loads((out / "metrics.json").read_text())
    metrics.pop("mean_decision_time_s")
    metrics.pop("mean_decision_cpu_s")
    for call in metrics["solver_stats"]:
        call.pop("time_s")
    return traj, series, metrics


class _Load:
    """A CPU-bound child process for the duration of a ``with`` block (killed by its pid)."""

    def __enter__(self):
        import subprocess
        import sys

        self.proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        return self

    def __exit__(self, *exc):
        self.proc.kill()
        self.proc.wait()


@pytest.mark.solver
@pytest.mark.parametrize("controller,solver",
                         [("cooperative", s) for s in _closed_loop_solvers()]
                         + [("pure_mpc", "search"), ("selfish", "search")])
@pytest.mark.slow
def test_default_settings_repeat_byte_for_byte_under_load(tmp_path, controller, solver):
    """Default budget, no wall clock: the same output files, the second run next to a busy process."""
    data = coop(controller=controller, solver=solver, steps=8)
    data["supervisor"].pop("budget")  # the default budget
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(data))
    args = ["solve", str(f), "--quiet", "--no-plots"]
    assert main(args + ["--out", str(tmp_path / "a")]) == 0
    with _Load():
        assert main(args + ["--out", str(tmp_path / "b")]) == 0
    a, b = _outputs_without_timing(tmp_path / "a"), _outputs_without_timing(tmp_path / "b")
    assert a[0] == b[0] and a[1] == b[1] and a[2] == b[2]
    if controller != "selfish":
        assert a[2]["supervisor_calls"] > 0
        assert all(c["solver"] == solver for c in a[2]["solver_stats"])
