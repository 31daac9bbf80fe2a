"""Performance profiles, shifted geometric means and the compare measures, against hand-computed values."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
import yaml
from conftest import small_scenario

from saropt.cli import main
from saropt.compare import measures, measures_markdown, profile_figure, read_compare_csv
from saropt.errors import InputError
from saropt.perfprof import (
    charge_failures,
    performance_profile,
    performance_ratios,
    shifted_geometric_mean,
)

INF = math.inf


def test_ratios_and_profile_by_hand():
    # per problem the fastest: p0 a (1), p1 b (1), p2 b (4); c solves nothing
    times = {"a": [1.0, 2.0, INF], "b": [2.0, 1.0, 4.0], "c": [INF, INF, INF]}
    r = performance_ratios(times)
    assert list(r["a"]) == [1.0, 2.0, INF]
    assert list(r["b"]) == [2.0, 1.0, 1.0]
    assert list(r["c"]) == [INF, INF, INF]
    taus, rho = performance_profile(times)
    assert list(taus) == [1.0, 2.0]
    assert rho["a"] == pytest.approx([1 / 3, 2 / 3])
    assert rho["b"] == pytest.approx([2 / 3, 1.0])
    assert list(rho["c"]) == [0.0, 0.0]


def test_profile_of_a_problem_nobody_solves_and_of_zero_times():
    taus, rho = performance_profile({"a": [INF, 0.0], "b": [INF, 0.0]})
    assert list(taus) == [1.0]  # zero times are floored, so both tie at ratio 1
    assert list(rho["a"]) == list(rho["b"]) == [0.5]


def test_shifted_geometric_mean_by_hand():
    assert shifted_geometric_mean([0.0, 1.0, 3.0], shift=1.0) == pytest.approx(1.0)  # (1*2*4)^(1/3) - 1
    assert shifted_geometric_mean([1.0, 7.0], shift=1.0) == pytest.approx(3.0)  # sqrt(2*8) - 1
    assert shifted_geometric_mean([10.0, 10.0], shift=10.0) == pytest.approx(10.0)
    with pytest.raises(InputError):
        shifted_geometric_mean([1.0, INF])
    with pytest.raises(InputError):
        shifted_geometric_mean([1.0], shift=0.0)


def test_failures_are_charged_the_limit():
    assert list(charge_failures([1.0, 2.0, 3.0], [True, False, True], 10.0)) == [1.0, 10.0, 3.0]


def _row(problem, solver, objective, gap, cpu, verified=True, limit=None):
    return {"problem": problem, "solver": solver, "budget": "default", "time_limit_s": limit,
            "status": "optimal" if objective is not None else "failed", "objective": objective,
            "gap_to_best_bound": gap, "cpu_time_s": cpu, "time_s": cpu, "verified": verified}


HAND_ROWS = [
    _row("p1", "A", 1.0, 0.0, 0.5), _row("p1", "B", 0.995, 0.005, 1.0),
    _row("p2", "A", None, None, 3.0, verified=None), _row("p2", "B", 2.0, 0.0, 1.0),
    _row("p3", "A", 1.0, 0.0, 0.5), _row("p3", "B", 1.0, 0.0, 1.0, verified=False),
]


def test_measures_by_hand():
    m = {r["solver"]: r for r in measures(HAND_ROWS)}
    # A: p2 failed, charged the longest time at the setting (3.0); B: p3 unverified, charged 3.0
    assert m["A"]["charged_s"] == m["B"]["charged_s"] == 3.0
    assert m["A"]["sgm_cpu_time_s"] == pytest.approx((1.5 * 4.0 * 1.5) ** (1 / 3) - 1.0)
    assert m["B"]["sgm_cpu_time_s"] == pytest.approx((2.0 * 2.0 * 4.0) ** (1 / 3) - 1.0)
    assert (m["A"]["failures"], m["B"]["failures"]) == (1, 1)
    assert (m["A"]["solved_gap_1e-06"], m["A"]["solved_gap_0.01"]) == (2, 2)
    assert (m["B"]["solved_gap_1e-06"], m["B"]["solved_gap_0.01"]) == (1, 2)
    assert (m["A"]["unverified"], m["B"]["unverified"]) == (0, 1)
    md = "\n".join(measures_markdown(list(m.values()), "profile.png"))
    assert "shift 1 s" in md and "![performance profiles](profile.png)" in md


def test_a_wall_clock_limit_is_the_charge():
    rows = [_row("p1", "A", None, None, 0.2, verified=None, limit=2.0),
            _row("p1", "B", 1.0, 0.0, 0.1, limit=2.0)]
    m = {r["solver"]: r for r in measures(rows)}
    assert m["A"]["charged_s"] == 2.0
    assert m["A"]["sgm_cpu_time_s"] == pytest.approx(2.0)


def test_profile_figure_is_a_png():
    assert profile_figure(HAND_ROWS)[:4] == b"\x89PNG"


def test_compare_writes_measures_and_profile_and_rechecks_every_solution(tmp_path, capsys):
    data = small_scenario(controller="cooperative", solver="local", steps=6)
    data["supervisor"]["tau_int"] = 0
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump(data))
    assert main(["solve", str(f), "--out", str(tmp_path / "o"), "--quiet", "--no-plots",
                 "--dump-problems", str(tmp_path / "p")]) == 0
    n = len(list((tmp_path / "p").glob("*.npz")))
    assert n > 0
    assert main(["compare", str(tmp_path / "p"), "--solvers", "paths,local",
                 "--out", str(tmp_path / "c.csv"), "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "shift 1 s" in out and "within 1e-06" in out and "within 1 %" in out
    rows = read_compare_csv(tmp_path / "c.csv")
    assert len(rows) == 2 * n and all(r["verified"] is True for r in rows)
    with open(tmp_path / "c_measures.csv", newline="") as fh:
        meas = {r["solver"]: r for r in csv.DictReader(fh)}
    # paths proves every problem optimal, so it solves all of them within both gaps
    assert meas["paths"]["solved_gap_1e-06"] == meas["paths"]["solved_gap_0.01"] == str(n)
    assert meas["paths"]["unverified"] == meas["local"]["unverified"] == "0"
    assert int(meas["local"]["solved_gap_1e-06"]) <= n
    assert (tmp_path / "c_profile.png").read_bytes()[:4] == b"\x89PNG"
    assert np.isfinite(float(meas["local"]["sgm_cpu_time_s"]))
