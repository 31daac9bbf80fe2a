"""Figures for teams and for notebooks: the robot palette, the victim marker and health scale,
plots of a RunResult or a run folder, no backend switch at import, to_frame / repr / progress."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from conftest import small_scenario
from matplotlib.colors import to_rgb
from matplotlib.markers import MarkerStyle

import saropt
from saropt.colours import (
    CERTAINTY_CMAP_NAME,
    CERTAINTY_CMAP_TOP,
    HEALTH_CMAP,
    ROBOT_COLOURS,
    VICTIM_MARKER,
    robot_colour,
    robot_marker,
)
from saropt.errors import MissingPackage, ParameterError
from saropt.plots import HEALTH_COLOURS, certainty_figure, paths_figure, plot_paths
from saropt.render import Animator, write_animation
from saropt.stored import as_run, load_run

TEAM = 12


def lab(rgb) -> np.ndarray:
    """sRGB in [0, 1] -> CIELAB (D65), the textbook formulas."""
    rgb = np.asarray(rgb, dtype=float)
    lin = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    m = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
    xyz = lin @ m.T / np.array([0.95047, 1.0, 1.08883])
    d = 6 / 29
    f = np.where(xyz > d ** 3, np.cbrt(xyz), xyz / (3 * d * d) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]),
                     200 * (f[..., 1] - f[..., 2])], axis=-1)


# ---------------------------------------------------------------- palette and scales


def test_twenty_robot_colours_every_pair_far_apart_in_cielab():
    assert len(ROBOT_COLOURS) >= 20 and len(set(ROBOT_COLOURS)) == len(ROBOT_COLOURS)
    pts = lab([to_rgb(c) for c in ROBOT_COLOURS])
    d = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 25.0  # Delta E 1976; 2.3 is a just-noticeable difference


def test_robot_colours_stay_off_the_certainty_map():
    import matplotlib

    scale = matplotlib.colormaps[CERTAINTY_CMAP_NAME](np.linspace(0, CERTAINTY_CMAP_TOP, 50))
    d = np.linalg.norm(lab([to_rgb(c) for c in ROBOT_COLOURS])[:, None]
                       - lab(scale[:, :3])[None], axis=2)
    assert d.min() >= 20.0


def test_beyond_twenty_robots_the_marker_changes():
    pairs = {(robot_colour(i), robot_marker(i)) for i in range(100)}
    assert len(pairs) == 100
    assert {robot_marker(i) for i in range(20)} == {"o"} and robot_marker(20) != "o"
    assert robot_colour(20) == robot_colour(0)


def test_the_health_scale_is_viridis_with_rising_lightness():
    import matplotlib

    assert HEALTH_CMAP == "viridis"
    bands = np.asarray(HEALTH_COLOURS.colors)[:, :3]
    np.testing.assert_allclose(bands, matplotlib.colormaps["viridis"](
        np.linspace(0, 1, len(bands)))[:, :3])
    lightness = lab(bands)[:, 0]
    assert np.all(np.diff(lightness) > 0)  # readable without hue (red-green colour blindness)


# ---------------------------------------------------------------- a team of 12


def team_scenario(steps: int = 6) -> dict:
    starts = [[2 + 5 * (i % 6), 2 + 8 * (i // 6)] for i in range(TEAM)]
    return small_scenario(
        name="team", steps=steps, grid={"width": 32, "height": 14},
        obstacles={"cells": [[30, 12]]},
        robots=[{"start": s, "perception_radius": 1.5, "eta": 0.2} for s in starts])


@pytest.fixture(scope="module")
def team(tmp_path_factory):
    result = saropt.run(team_scenario())
    out = tmp_path_factory.mktemp("team") / "run"
    result.save(out)
    return result, out


def test_a_team_of_twelve_has_twelve_colours_in_paths_png(team):
    result, _ = team
    ax = paths_figure(result).axes[0]
    ends = {}
    for a in ax.get_lines():
        gid = a.get_gid() or ""
        if gid.startswith("end:"):
            ends[int(gid[4:])] = to_rgb(a.get_markerfacecolor())
    assert sorted(ends) == list(range(TEAM))
    assert len(set(ends.values())) == TEAM
    assert [ends[i] for i in range(TEAM)] == [to_rgb(c) for c in ROBOT_COLOURS[:TEAM]]
    paths = [c for c in ax.collections if (c.get_gid() or "").startswith("path:")]
    last = {tuple(np.round(c.get_colors()[-1][:3], 6)) for c in paths}
    assert len(last) == TEAM


def test_a_team_of_twelve_has_twelve_colours_in_the_gif(team, tmp_path):
    result, out = team
    gif = write_animation(load_run(out), tmp_path / "team.gif")
    frames = iio.imread(gif, index=None, plugin="pillow", mode="RGB")
    anim = Animator(result)
    try:
        lay = anim.layout
        first = frames[0]
        seen = []
        for i in range(TEAM):
            x, y = result.positions[0, i]
            col = anim._map_x0 + int((x + 0.5) * lay.cell)
            row = anim._map_y0 + int((result.scenario.grid.height - 1 - y + 0.5) * lay.cell)
            seen.append(tuple(int(v) for v in first[row, col]))
    finally:
        anim.close()
    want = [tuple(int(round(255 * v)) for v in to_rgb(c)) for c in ROBOT_COLOURS[:TEAM]]
    assert seen == want and len(set(seen)) == TEAM


def test_the_same_victim_star_in_every_figure(team):
    result, _ = team
    style = MarkerStyle(VICTIM_MARKER)
    star = style.get_path().transformed(style.get_transform()).vertices
    paths_ax = paths_figure(result).axes[0]
    cert_ax = certainty_figure(result).axes[0]
    victims = next(c for c in paths_ax.collections if c.get_gid() == "victims")
    detections = next(c for c in cert_ax.collections if c.get_gid() == "detections")
    anim = Animator(result)
    try:
        for coll in (victims, detections, anim.alive, anim.dead):
            np.testing.assert_allclose(coll.get_paths()[0].vertices, star)
        assert anim.det_ticks.get_marker() == VICTIM_MARKER
    finally:
        anim.close()


# ---------------------------------------------------------------- what a notebook hands in


def test_plots_take_a_run_result_a_folder_or_its_path(team):
    result, out = team
    for run in (result, out, str(out)):
        stored = as_run(run)
        np.testing.assert_array_equal(stored.positions, result.positions)
        assert plot_paths(run)[:8] == b"\x89PNG\r\n\x1a\n"
        certainty_figure(run)
    with pytest.raises(TypeError, match="RunResult"):
        paths_figure(42)
    with pytest.raises(saropt.InputError, match="no such run directory"):
        paths_figure(out.parent / "nothing-here")


def test_certainty_png_says_there_was_no_supervisor_call(team):
    result, _ = team
    assert result.supervisor_calls == 0
    ax = certainty_figure(result).axes[0]
    note = [t for t in ax.texts if t.get_gid() == "no_supervisor_calls"]
    assert len(note) == 1 and "no supervisor call" in note[0].get_text()
    assert "selfish calls no supervisor" in note[0].get_text()


def test_certainty_png_marks_every_supervisor_call():
    data = small_scenario(controller="cooperative", steps=30, faults={"solver_error_rate": 0.3},
                          robots=[{"start": [1, 1], "perception_radius": 3, "eta": 0.1},
                                  {"start": [3, 2], "perception_radius": 2.5, "eta": 0.4}])
    result = saropt.run(data)
    assert result.supervisor_calls > 0
    ax = certainty_figure(result).axes[0]
    marks = [a for a in ax.get_lines() if a.get_gid() == "supervisor_calls"]
    steps = sorted(np.concatenate([m.get_xdata() for m in marks]))
    assert steps == sorted(c.step for c in result.record.supervisor_calls)
    assert not [t for t in ax.texts if t.get_gid() == "no_supervisor_calls"]


def test_importing_saropt_leaves_the_backend_alone():
    code = """
import importlib, pkgutil, matplotlib
matplotlib.use("svg")
import saropt
names = sorted({m.name for m in pkgutil.walk_packages(saropt.__path__, "saropt.")})
for name in names:
    importlib.import_module(name)
import saropt.plots, saropt.render
assert len(names) > 40, names
print(matplotlib.get_backend())
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().lower() == "svg"


def test_drawing_and_saving_leave_the_backend_alone(tmp_path):
    code = f"""
import matplotlib
matplotlib.use("svg")
import saropt
from conftest import small_scenario
r = saropt.run(small_scenario(steps=3))
r.save({str(tmp_path / 'out')!r})
from saropt.render import write_animation
write_animation(r, {str(tmp_path / 'a.gif')!r})
print(matplotlib.get_backend())
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=False, cwd=Path(__file__).parent)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().lower() == "svg"


def test_no_module_calls_matplotlib_use():
    root = Path(saropt.__file__).parents[1]
    hits = [str(p) for folder in ("saropt", "formulations", "solvers", "benchmarks")
            for p in (root / folder).rglob("*.py") if "matplotlib.use(" in p.read_text()]
    assert hits == []


# ---------------------------------------------------------------- RunResult in a notebook


def test_to_frame_is_the_per_step_table(team):
    pd = pytest.importorskip("pandas")
    result, out = team
    steps = result.to_frame()
    assert list(steps.columns) == ["step", "total_certainty", "certainty_percent",
                                   "victims_found", "victims_deceased", "decision_time_s",
                                   "conflict"]
    assert len(steps) == result.steps + 1 and list(steps["step"]) == list(range(len(steps)))
    on_disk = pd.read_csv(out / "timeseries.csv")
    np.testing.assert_allclose(steps["total_certainty"], on_disk["total_certainty"])
    np.testing.assert_array_equal(steps["victims_found"], on_disk["victims_found"])
    robots = result.to_frame("robots")
    pd.testing.assert_frame_equal(robots, pd.read_csv(out / "trajectories.csv"),
                                  check_dtype=False)
    victims = result.to_frame("victims")
    assert len(victims) == (result.steps + 1) * result.victims_total
    np.testing.assert_allclose(victims["health"], pd.read_csv(out / "victims.csv")["health"])
    with pytest.raises(ParameterError, match="table"):
        result.to_frame("cells")


def test_to_frame_without_pandas_says_how_to_install_it(team, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas -> ImportError
    with pytest.raises(MissingPackage, match=r"to_frame needs pandas.*pip install pandas"):
        team[0].to_frame()


def test_repr_is_one_short_line(team):
    result = team[0]
    text = repr(result)
    assert len(text) < 250 and "\n" not in text
    assert text.startswith("<RunResult team: selfish") and f"{TEAM} robots" in text
    assert f"final certainty {result.final_certainty_percent:.1f} %" in text
    html = result._repr_html_()
    assert html.count("<tr>") == 7 and "supervisor calls" in html


def test_progress_true_shows_a_bar(capsys):
    saropt.run(small_scenario(steps=7), progress=True)
    err = capsys.readouterr().err
    assert "7/7" in err and "small" in err
    saropt.run(small_scenario(steps=3), progress=False)
    assert capsys.readouterr().err == ""
    seen = []
    saropt.run(small_scenario(steps=3), progress=seen.append)
    assert seen == [1, 2, 3]


def test_png_of_a_team_is_a_readable_png(team):
    from PIL import Image

    img = Image.open(io.BytesIO(plot_paths(team[0])))
    assert img.size[0] > 600 and img.size[1] > 300


def test_the_ten_robot_example_figure_is_in_the_docs():
    root = Path(saropt.__file__).parents[1]
    scn = saropt.load_scenario(root / "docs" / "figures" / "ten_robots.yaml")
    assert len(scn.robots) == 10 and scn.steps > 60  # a long run: paths beside coverage
    png = root / "docs" / "figures" / "ten_robots_paths.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    readme = (root / "README.md").read_text(encoding="utf-8")
    assert "(docs/figures/ten_robots_paths.png)" in readme
    assert "saropt solve docs/figures/ten_robots.yaml" in readme
